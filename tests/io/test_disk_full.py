"""A full disk (`mpisph.io.atomic`): a snapshot or run state that does not fit raises one NoSpaceError that says
what it needed and what was free (MB), leaves no temporary and no h5py clean-up noise, and every earlier snapshot
still reads; a run stops with one error line and, once moved, resumes to the same bits. The disk is a quota on a
folder (tests/io/mpi_scripts/tiny_disk.py): no root, no mount."""
import importlib.util
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from mpi_helpers import run_python
from test_snapshot import META, make_particles

from mpisph.io import list_snapshots, read_snapshot, write_snapshot
from mpisph.io.atomic import NoSpaceError
from mpisph.io.snapshot import write_run_state

SCRIPTS = Path(__file__).parent / "mpi_scripts"
_spec = importlib.util.spec_from_file_location("tiny_disk", SCRIPTS / "tiny_disk.py")
tiny_disk = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(tiny_disk)
pytestmark = pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="the quota finds a file by /proc/self/fd")
NOISE = ("Exception ignored", "Traceback", "h5py", "HDF5")


@pytest.fixture
def quota():
    undo = []
    yield lambda *a, **k: undo.append(tiny_disk.install(*a, **k))
    for u in undo:
        u()


def first_snapshot(out: Path):
    p = make_particles(3, 400)
    write_snapshot(out, 0, p, META)
    return p, (out / "snap_000000.h5").stat().st_size


def assert_earlier_reads(out: Path, p) -> None:
    assert [q.name for q in list_snapshots(out)] == ["snap_000000.h5"]
    arrays, meta = read_snapshot(out / "snap_000000.h5")
    assert meta["step"] == 42 and np.array_equal(arrays["x"], p.x[:p.n_local])
    assert sorted(q.name for q in out.iterdir()) == ["snap_000000.h5"]  # no temporary left


def test_a_snapshot_that_does_not_fit_says_so_before_writing(tmp_path, quota, capfd):
    p, size = first_snapshot(tmp_path)
    block = os.statvfs(tmp_path).f_frsize
    quota(tmp_path, capacity=size + size // 2)
    with pytest.raises(NoSpaceError) as e:
        write_snapshot(tmp_path, 1, p, META)
    free = size // 2 // block * block  # whole blocks
    assert e.value.need == size and e.value.free == free  # the same rows and meta: the same bytes
    msg = str(e.value)
    assert msg == (f"{tmp_path / 'snap_000001.h5'}: No space left on device: snapshot 1 needs "
                   f"{size / 1e6:.2f} MB, {free / 1e6:.2f} MB free in {tmp_path}"), msg
    assert_earlier_reads(tmp_path, p)
    out, err = capfd.readouterr()
    assert not any(w in out + err for w in NOISE), out + err


def test_a_disk_that_fills_meanwhile_raises_the_same_one_error(tmp_path, quota, capfd):
    """statvfs shows room, the write then meets the quota halfway: the temporary goes, one NoSpaceError."""
    p, size = first_snapshot(tmp_path)
    quota(tmp_path, capacity=size + size // 2, report=10 * size)
    with pytest.raises(NoSpaceError, match=r"snapshot 1 needs \d+\.\d\d MB, \d+\.\d\d MB free") as e:
        write_snapshot(tmp_path, 1, p, META)
    assert e.value.need == size and e.value.errno == 28 and "\n" not in str(e.value)
    assert_earlier_reads(tmp_path, p)
    out, err = capfd.readouterr()
    assert not any(w in out + err for w in NOISE), out + err


def test_the_run_state_that_does_not_fit_leaves_nothing(tmp_path, quota):
    quota(tmp_path, capacity=100)
    with pytest.raises(NoSpaceError, match=r"snap_000000.state.json: No space left on device: the run state needs "
                                           r"0\.00 MB, 0\.00 MB free"):
        write_run_state(tmp_path / "snap_000000.h5", {"step": 0, "time": 0.0, "history": [1.0] * 100})
    assert list(tmp_path.iterdir()) == []


def test_an_mpio_size_estimate_bounds_the_file():
    """The mpio layout's pre-check (`size_estimate`) is at least the size of the file a layout writes."""
    from mpisph.io.snapshot_format import size_estimate
    p = make_particles(3, 400)
    attrs = {k: str(v) for k, v in META.items()}
    assert size_estimate(p, 400, attrs) >= sum(p.arrays[k][:400].nbytes for k in p.names)
    assert size_estimate(p, 0, attrs) < size_estimate(p, 400, attrs)


SCENE = ["jobs/porous_collision.toml", "--set", "bodies.left.radius=0.2e-3", "--set", "bodies.right.radius=0.2e-3",
         "--set", "output.every_steps=20", "--quiet", "--max-steps", "80"]


def run_on_tiny_disk(root: Path, capacity: int, *args, ranks=None):
    return run_python(SCRIPTS / "tiny_disk.py", root, capacity, "-m", "mpisph", *args, ranks=ranks, timeout=600)


@pytest.mark.slow
@pytest.mark.parametrize("ranks", [None, 2])
def test_a_run_on_a_full_disk_stops_with_one_line_and_resumes_to_the_same_bits(tmp_path, ranks, mpi):
    """Serial (one file per snapshot) and on 2 ranks (rank files and a master): the snapshot that does not fit
    ends the run with one line that says what it needed; moved to a roomy disk, the run resumes to the bits of a
    run that never stopped."""
    straight = tmp_path / "straight"
    r = mpi.run_mpisph("run", *SCENE, "--out", straight, ranks=ranks, timeout=600)
    assert r.returncode == 0, r.stderr
    files = {q.relative_to(straight).as_posix(): q.stat().st_size for q in straight.rglob("*") if q.is_file()}
    snap = sorted(r for r in files if re.fullmatch(r"snap_\d+\.h5", r))
    assert snap == [f"snap_{k:06d}.h5" for k in range(5)]
    # room for what the run writes up to snapshot 3's run state (scene, snapshots 0-2 with their rank files and run
    # states), and half of snapshot 3 (its master and rank files)
    before = sum(s for r, s in files.items() if r == "scene.toml" or r.startswith(tuple(n[:12] for n in snap[:3]))
                 or r == "snap_000003.state.json")
    third = sum(s for r, s in files.items() if r.startswith(("snap_000003.h5", "snap_000003.d/")))
    full = tmp_path / "full"
    r = run_on_tiny_disk(full, before + third // 2, "run", *SCENE, "--out", full, ranks=ranks)
    lines = r.stderr.strip().splitlines()
    if ranks:  # every rank raises it together: rank 0 prints it, then MPI says it aborts the ranks
        lines = [ln for ln in lines if not ln.startswith("Abort(1) on node 0")]
    assert r.returncode != 0 and len(lines) == 1, r.stderr
    assert re.fullmatch(r"mpisph: error: .*snap_000003\.h5: No space left on device: snapshot 3 "
                        r".*needs \d+\.\d\d MB, \d+\.\d\d MB free in .*", lines[0]), lines[0]
    assert not any(w in r.stdout + r.stderr for w in NOISE[:2])
    assert [q.name for q in list_snapshots(full)] == snap[:3]
    for n in snap[:3]:
        a, _ = read_snapshot(full / n)
        b, _ = read_snapshot(straight / n)
        assert all(np.array_equal(a[k], b[k]) for k in b)
    moved = tmp_path / "moved"
    shutil.move(full, moved)
    r = mpi.run_mpisph("run", "--resume", moved, "--max-steps", "80", "--quiet", ranks=ranks, timeout=600)
    assert r.returncode == 0, r.stderr
    a, ma = read_snapshot(moved / snap[-1])
    b, mb = read_snapshot(straight / snap[-1])
    order_a, order_b = np.argsort(a["gid"]), np.argsort(b["gid"])
    assert ma["step"] == mb["step"] == 80 and ma["time"] == mb["time"]
    for k in b:
        assert np.array_equal(a[k][order_a], b[k][order_b]), k

