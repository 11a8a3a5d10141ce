"""Restart: a run interrupted and resumed with `--resume DIR` (on another rank count) reproduces the
uninterrupted run to the last bit; a folder without a usable snapshot gives a one-line error."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from mpisph.io.snapshot import latest_snapshot, read_snapshot

ROOT = Path(__file__).resolve().parents[2]
MPIEXEC = str(Path(sys.executable).parent / "mpiexec") if (Path(sys.executable).parent / "mpiexec").exists() \
    else shutil.which("mpiexec")
ENV = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
SETS = ["--set", "bodies.left.radius=0.2e-3", "--set", "bodies.right.radius=0.2e-3", "--set", "output.every_steps=20",
        "--quiet"]


def mpisph(ranks, *args):
    cmd = [MPIEXEC, "-n", str(ranks), sys.executable, "-m", "mpisph", *args]
    r = subprocess.run(cmd, cwd=ROOT, env=ENV, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=400)
    return r


def by_gid(path):
    a, meta = read_snapshot(path)
    o = np.argsort(a["gid"])
    return {k: v[o] for k, v in a.items()}, meta


def test_resume_on_other_rank_count_is_bitwise(tmp_path):
    a, b = tmp_path / "straight", tmp_path / "resumed"
    r = mpisph(2, "run", "jobs/porous_collision.toml", *SETS, "--max-steps", "60", "--out", str(a))
    assert r.returncode == 0, r.stderr
    r = mpisph(2, "run", "jobs/porous_collision.toml", *SETS, "--max-steps", "30", "--out", str(b))
    assert r.returncode == 0, r.stderr
    r = mpisph(3, "run", "--resume", str(b), "--max-steps", "60", "--quiet")
    assert r.returncode == 0, r.stderr
    xa, ma = by_gid(latest_snapshot(a))
    xb, mb = by_gid(latest_snapshot(b))
    assert ma["step"] == mb["step"] == 60 and ma["time"] == mb["time"]
    assert mb["n_ranks"] == 3
    for k in xa:
        assert np.array_equal(xa[k], xb[k]), k


def test_resume_without_snapshot_is_one_line(tmp_path):
    (tmp_path / "snap_000000.h5").write_bytes(b"not hdf5 at all")
    r = subprocess.run([sys.executable, "-m", "mpisph", "run", "--resume", str(tmp_path)], cwd=ROOT, env=ENV,
                       stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=120)
    assert r.returncode == 1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "no complete mpisph snapshot" in lines[0], r.stderr
