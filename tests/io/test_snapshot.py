"""Snapshots: exact round trips (serial, 2 and 3 ranks, MPI-IO when available), the per-rank master layout,
resume on another rank count, crash safety under SIGKILL/SIGTERM, and one-line errors for bad files."""
import math
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import h5py
import mpi_helpers
import numpy as np
import pytest

from mpisph.io import (SnapshotError, latest_snapshot, list_snapshots, read_snapshot, read_snapshot_rows,
                       write_snapshot)
from mpisph.solver.particles import CORE_FIELDS, FIELDS, Particles

SCRIPTS = Path(__file__).parent / "mpi_scripts"
META = dict(time=1.25e-3, step=42, dt=1.0e-7, n_ranks=1, decomposition="serial",
            scene_toml='[scene]\nname = "t"\n\n[[materials]]\neos = "sirono"\n', code_version="0.1.0",
            solid_density_by_material=[2000.0, math.nan], note={"a": 1, "b": None}, rigid=True)


def make_particles(dim: int, n: int, seed: int = 0, ghosts: int = 3) -> Particles:
    """n owned random particles plus `ghosts` junk rows that must never reach a file."""
    names = CORE_FIELDS + ("S", "p", "rho0p", "boundary", "body")
    rng = np.random.default_rng(seed)
    p = Particles.empty(dim, n + ghosts, names)
    for k in names:
        a = p.arrays[k]
        a[...] = rng.integers(-9, 9, a.shape) if a.dtype.kind == "i" else rng.normal(size=a.shape)
    p.gid[:] = rng.permutation(n + ghosts)
    p.rho[n:] = np.nan
    p.n_local = n
    return p


def mpirun(n: int, script: str, *args, timeout: float = 180.0) -> str:
    return mpi_helpers.checked(mpi_helpers.run_python(SCRIPTS / script, *args, ranks=n, timeout=timeout)).stdout


def by_gid(arrays: dict) -> dict:
    order = np.argsort(arrays["gid"], kind="stable")
    return {k: np.asarray(a)[order] for k, a in arrays.items()}


def inputs(out: Path) -> dict:
    parts = [dict(np.load(f)) for f in sorted(out.glob("input_rank_*.npz"))]
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def assert_one_line_error(path: Path, match: str) -> None:
    with pytest.raises(SnapshotError, match=match) as e:
        read_snapshot(path)
    msg = str(e.value)
    assert "\n" not in msg and str(path) in msg, msg


# ---- serial -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("dim", [2, 3])
def test_serial_round_trip_is_exact(tmp_path, dim):
    p = make_particles(dim, 50, seed=dim)
    path = write_snapshot(tmp_path, 42, p, META)
    assert path == tmp_path / "snap_000042.h5"
    assert sorted(e.name for e in tmp_path.iterdir()) == ["snap_000042.h5"]  # no temporaries left
    arrays, meta = read_snapshot(path)
    assert list(arrays) == list(p.names)
    for k in p.names:  # owned rows only, bit for bit, dtype kept; tensors (N, d, d)
        assert arrays[k].dtype == p.arrays[k].dtype
        np.testing.assert_array_equal(arrays[k], p.arrays[k][:50])
    assert arrays["S"].shape == (50, dim, dim)
    for k in ("time", "step", "dt", "n_ranks", "decomposition", "scene_toml", "code_version", "rigid", "note"):
        assert meta[k] == META[k], k
    assert meta["solid_density_by_material"][0] == 2000.0 and math.isnan(meta["solid_density_by_material"][1])
    assert (meta["layout"], meta["dim"], meta["n_total"], meta["rank_counts"]) == ("single", dim, 50, [50])
    with h5py.File(path) as f:
        for k in p.names:
            assert f[k].attrs["unit"] == FIELDS[k].unit and f[k].attrs["description"] == FIELDS[k].description
        assert f.attrs["complete"] == 1


def test_rewriting_an_index_replaces_it_and_zero_rows_work(tmp_path):
    write_snapshot(tmp_path, 5, make_particles(3, 20, seed=1), META)
    p = make_particles(3, 0, seed=2)
    write_snapshot(tmp_path, 5, p, META)
    arrays, meta = read_snapshot(tmp_path / "snap_000005.h5")
    assert meta["n_total"] == 0 and arrays["x"].shape == (0, 3) and arrays["S"].shape == (0, 3, 3)


def test_bad_input_is_a_one_line_value_error(tmp_path):
    p = make_particles(3, 4)
    with pytest.raises(ValueError, match="'time'"):
        write_snapshot(tmp_path, 0, p, {k: v for k, v in META.items() if k != "time"})
    with pytest.raises(ValueError, match="reserved"):
        write_snapshot(tmp_path, 0, p, {**META, "complete": 1})
    with pytest.raises(ValueError, match="'bogus'"):
        write_snapshot(tmp_path, 0, Particles(3, {"gid": np.arange(3), "bogus": np.zeros(3)}), META)
    with pytest.raises(ValueError, match="index"):
        write_snapshot(tmp_path, -1, p, META)
    with pytest.raises(ValueError, match="needs a communicator"):
        write_snapshot(tmp_path, 0, p, META, layout="virtual")
    assert list_snapshots(tmp_path) == []


def test_io_layer_leaves_mpi_and_the_solver_out():
    # of the core, only the particle container (with the field declaration; its package's __init__ is a
    # docstring) and the error formatter; the effects' field declarations are looked up when a field is first
    # asked for, not on import
    code = ("import sys, mpisph.io, mpisph.io.vtu, mpisph.io.render; "
            "bad = [m for m in sys.modules if m == 'mpi4py' or m == 'pyvista' or (m.startswith('mpisph.') and not "
            "m.startswith('mpisph.io') and m not in ('mpisph.solver', 'mpisph.solver.particles', 'mpisph.fieldspec', "
            "'mpisph.errors'))]; "
            "print(bad)")
    r = mpi_helpers.run_python("-c", code, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr


# ---- bad files ----------------------------------------------------------------------------------------
def test_truncated_foreign_and_incomplete_files_are_refused(tmp_path):
    good = write_snapshot(tmp_path, 1, make_particles(3, 2000), META)
    blob = good.read_bytes()
    trunc = tmp_path / "snap_000002.h5"
    trunc.write_bytes(blob[: len(blob) // 2])
    assert_one_line_error(trunc, "truncated or corrupt")
    foreign = tmp_path / "snap_000003.h5"
    with h5py.File(foreign, "w") as f:
        f["x"] = np.zeros(3)
    assert_one_line_error(foreign, "not an mpisph snapshot")
    lacking = tmp_path / "snap_000004.h5"
    shutil.copy(good, lacking)
    with h5py.File(lacking, "a") as f:
        del f.attrs["scene_toml"]
    assert_one_line_error(lacking, "missing attributes scene_toml")
    unfinished = tmp_path / "snap_000005.h5"
    shutil.copy(good, unfinished)
    with h5py.File(unfinished, "a") as f:
        f.attrs["complete"] = 0
    assert_one_line_error(unfinished, "incomplete")
    text = tmp_path / "snap_000006.h5"
    text.write_text("hello\n")
    assert_one_line_error(text, "not a readable HDF5 file")
    # a complete master left under its temporary name is not a snapshot either
    shutil.copy(good, tmp_path / ".snap_000007.h5.tmp-0123abcd")
    assert list_snapshots(tmp_path) == [good]
    assert latest_snapshot(tmp_path) == good
    assert latest_snapshot(tmp_path / "nowhere") is None


# ---- parallel -----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def two_rank_snapshot(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("two_ranks")
    mpirun(2, "write_ranks.py", out, 7, "virtual")
    return out / "snap_000007.h5"


def test_two_rank_round_trip_is_exact(two_rank_snapshot):
    arrays, meta = read_snapshot(two_rank_snapshot)
    want = by_gid(inputs(two_rank_snapshot.parent))
    got = by_gid(arrays)
    assert meta["n_total"] == 5 + 8 and meta["rank_counts"] == [5, 8] and meta["n_ranks"] == 2
    assert set(got) == set(want)
    for k in want:
        np.testing.assert_array_equal(got[k], want[k], err_msg=k)
    assert not (arrays["gid"] == -7).any()  # ghost rows stayed out


def test_three_ranks_with_an_empty_rank(tmp_path):
    mpirun(3, "write_ranks.py", tmp_path, 0, "default")
    arrays, meta = read_snapshot(tmp_path / "snap_000000.h5")
    assert meta["rank_counts"] == [5, 0, 11]
    want, got = by_gid(inputs(tmp_path)), by_gid(arrays)
    for k in want:
        np.testing.assert_array_equal(got[k], want[k], err_msg=k)
    np.testing.assert_array_equal(arrays["rank"], [0] * 5 + [2] * 11)  # rows in rank order


def test_master_is_virtual_relative_and_checked(two_rank_snapshot, tmp_path):
    moved = tmp_path / "moved"
    shutil.copytree(two_rank_snapshot.parent, moved)
    master = moved / two_rank_snapshot.name
    with h5py.File(master) as f:
        assert f.attrs["layout"] == "virtual"
        for k in ("x", "S", "gid"):
            assert f[k].is_virtual
            files = {s.file_name for s in f[k].virtual_sources()}
            assert files == {"snap_000007.d/rank_0000.h5", "snap_000007.d/rank_0001.h5"}  # relative
    # the moved copy reads the same data, with the original folder gone from view
    a0, _ = read_snapshot(two_rank_snapshot)
    a1, _ = read_snapshot(master)
    for k in a0:
        np.testing.assert_array_equal(a0[k], a1[k])
    assert latest_snapshot(moved) == master
    (moved / "snap_000007.d" / "rank_0001.h5").unlink()  # HDF5 alone would read fill values here
    assert_one_line_error(master, "rank file snap_000007.d/rank_0001.h5 is missing")
    assert latest_snapshot(moved) is None


def test_resume_on_three_ranks_reads_contiguous_shares(two_rank_snapshot, tmp_path):
    mpirun(3, "read_rows.py", two_rank_snapshot, tmp_path)
    whole, _ = read_snapshot(two_rank_snapshot)
    shares = [dict(np.load(tmp_path / f"rows_rank_{r:04d}.npz")) for r in range(3)]
    bounds = [(int(s["row_start"]), int(s["row_stop"])) for s in shares]
    assert bounds == [(0, 4), (4, 8), (8, 13)]  # contiguous, covering, sizes differ by at most one
    for k in whole:
        np.testing.assert_array_equal(np.concatenate([s[k] for s in shares]), whole[k], err_msg=k)
    arrays, meta = read_snapshot_rows(two_rank_snapshot, None)  # serial: everything
    assert (meta["row_start"], meta["row_stop"]) == (0, 13)


@pytest.mark.skipif(not h5py.get_config().mpi, reason="h5py built without MPI (PyPI wheels are serial)")
def test_mpio_single_file_round_trip(tmp_path):
    mpirun(3, "write_ranks.py", tmp_path, 1, "mpio")
    master = tmp_path / "snap_000001.h5"
    arrays, meta = read_snapshot(master)
    assert meta["layout"] == "mpio" and meta["rank_counts"] == [5, 0, 11]
    assert not (tmp_path / "snap_000001.d").exists()
    want, got = by_gid(inputs(tmp_path)), by_gid(arrays)
    for k in want:
        np.testing.assert_array_equal(got[k], want[k], err_msg=k)


# ---- crash safety -------------------------------------------------------------------------------------
def _descendants(pid: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(d.name))
    out, stack = [], [pid]
    while stack:
        for c in children.get(stack.pop(), []):
            out.append(c)
            stack.append(c)
    return out


def _temporaries(out: Path) -> list[Path]:
    return list(out.glob(".snap_*.tmp-*")) + list(out.glob("snap_*.d/.rank_*.tmp-*"))


def _tmp_index(t: Path) -> int:
    """Snapshot index of a temporary: .snap_000002.h5.tmp-* or snap_000002.d/.rank_0000.h5.tmp-*."""
    name = t.name if t.name.startswith(".snap_") else "." + t.parent.name
    return int(name[len(".snap_"):].split(".")[0])


def _writers(pids: list[int]) -> list[int]:
    """The Python processes running the writer script (the first pid is mpiexec or the serial writer)."""
    found = []
    for pid in pids:
        try:
            argv = (Path("/proc") / str(pid) / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if "python" in Path(argv[0].decode()).name and any(a.endswith(b"write_loop.py") for a in argv):
            found.append(pid)
    return found or pids[:1]


def _signal_all(pids, sig) -> None:
    for pid in pids:
        try:
            os.kill(pid, sig)
        except ProcessLookupError:
            pass


def _interrupt_mid_write(out: Path, cmd: list[str], sig: int, min_index: int = 2) -> tuple[int, subprocess.Popen]:
    """Start the writer loop, freeze every process while snapshot >= min_index exists only as a temporary,
    deliver `sig`, and return that index. Freezing first makes "mid-write" certain, not a matter of luck."""
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            env=mpi_helpers.ENV, text=True)
    try:
        deadline = time.monotonic() + 60.0
        pids = None
        while time.monotonic() < deadline and proc.poll() is None:
            tmps = [t for t in _temporaries(out) if _tmp_index(t) >= min_index]
            if not tmps:
                time.sleep(0.0005)
                continue
            pids = pids or [proc.pid] + _descendants(proc.pid)
            _signal_all(pids, signal.SIGSTOP)
            live = [t for t in tmps if t.exists()]
            if live:
                t = live[0]
                index = _tmp_index(t)
                _signal_all(_writers(pids), sig)  # the ranks (not mpiexec or its proxy), or the serial writer
                _signal_all(pids, signal.SIGCONT)
                try:  # mpiexec sees its ranks die and exits by itself, cleaning up after itself
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    _signal_all(pids, signal.SIGKILL)
                    proc.wait(timeout=30)
                return index, proc
            _signal_all(pids, signal.SIGCONT)
        done = proc.stdout.read() if proc.poll() is not None else ""
        pytest.fail(f"the writer never showed a temporary file: {done}")
    finally:
        if proc.poll() is None:
            _signal_all([proc.pid] + _descendants(proc.pid), signal.SIGKILL)
            proc.wait(timeout=30)


def _check_snapshots(out: Path, last: int, n_total: int) -> None:
    """Snapshots 0 .. last are listed; the last two hold exactly what the writer put in them."""
    latest = latest_snapshot(out)
    assert latest == out / f"snap_{last:06d}.h5", (latest, last)
    assert [p.name for p in list_snapshots(out)] == [f"snap_{k:06d}.h5" for k in range(last + 1)]
    for k in (last - 1, last):
        arrays, meta = read_snapshot(out / f"snap_{k:06d}.h5")
        assert meta["step"] == k and meta["n_total"] == n_total
        gid = arrays["gid"]
        np.testing.assert_array_equal(np.sort(gid), np.arange(n_total))
        np.testing.assert_array_equal(arrays["rho"], 1000.0 + k + 1e-3 * gid)
        np.testing.assert_array_equal(arrays["x"][:, 0], 1e-6 * gid)


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to find the MPI ranks")
def test_sigkill_during_parallel_write_keeps_previous_snapshot(tmp_path):
    n = 60_000  # per rank: ~9 MB per rank file
    cmd = mpi_helpers.command(SCRIPTS / "write_loop.py", tmp_path, n, ranks=2)
    index, _ = _interrupt_mid_write(tmp_path, cmd, signal.SIGKILL)
    _check_snapshots(tmp_path, index - 1, 2 * n)
    assert_one_line_error(tmp_path / f"snap_{index:06d}.h5", "no such snapshot file")


def test_sigterm_during_serial_write_finishes_it_then_exits(tmp_path):
    n = 120_000
    cmd = mpi_helpers.command(SCRIPTS / "write_loop.py", tmp_path, n)
    index, proc = _interrupt_mid_write(tmp_path, cmd, signal.SIGTERM)
    out = proc.stdout.read()
    # the signal was held until snapshot `index` was published, then the script's handler exited with 143
    assert proc.returncode == 143, out
    assert f"WROTE {index}" not in out  # ... from inside write_snapshot, before it returned
    assert _temporaries(tmp_path) == []
    _check_snapshots(tmp_path, index, n)
