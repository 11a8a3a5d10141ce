"""Parallel correctness as a physics fact: a run on 1, 2, 3 or 4 ranks gives the same numbers to the last bit
(positions, velocities, densities, stresses, Sirono state) with slab and with ORB decomposition.

Each case runs at least 200 steps. 4 ranks oversubscribe the 2-core machine, which only costs time.
"""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = Path(__file__).parent / "mpi_scripts" / "run_scene_dump.py"
MPIEXEC = str(Path(sys.executable).parent / "mpiexec") if (Path(sys.executable).parent / "mpiexec").exists() \
    else shutil.which("mpiexec")
ENV = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}

CASES = {
    # 3D porous-porous collision: Sirono state machine, plasticity, tensorial correction
    "porous3d": ("jobs/porous_collision.toml", 200,
                 ["bodies.left.radius=0.2e-3", "bodies.right.radius=0.2e-3", "bodies.right.center=[0.21e-3, 0.03e-3, 0]",
                  "bodies.left.center=[-0.21e-3, 0, 0]"]),
    # 2D bead drop: rigid bead (ordered rigid-body sums), contact viscosity (alpha halo), boundary particles, gravity
    "bead2d_rigid": ("jobs/bead_drop_2d.toml", 200,
                     ["bodies.dust.spacing=1.6e-4", "bodies.bead.spacing=1.6e-4", "bodies.dust.size=[3.2e-3, 1.6e-3]",
                      "bodies.dust.center=[0, -0.8e-3]", "materials.glass.rigid=true", "output.every_time=0"]),
    # 3D aggregate on a mirror wall (wall ghosts of halo particles)
    "wall3d": ("jobs/default.toml", 200, ["bodies.aggregate.radius=0.25e-3", "bodies.aggregate.center=[0, 0, 0.28e-3]",
                                         "output.every_time=0"]),
}


def run_case(name, ranks, method, tmp_path):
    path, steps, sets = CASES[name]
    out = tmp_path / f"{name}_{method}_{ranks}.npz"
    cmd = [MPIEXEC, "-n", str(ranks), sys.executable, str(SCRIPT), str(ROOT / path), str(steps), str(out),
           *sets, f"decomposition.method={method}"]
    r = subprocess.run(cmd, cwd=ROOT, env=ENV, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return dict(np.load(out))


@pytest.mark.parametrize("name", list(CASES))
def test_bitwise_identical_on_1_to_4_ranks(name, tmp_path):
    ref = run_case(name, 1, "orb", tmp_path)
    assert ref["step"] >= 200
    moved = np.abs(ref["v"]).max() > 0 and np.isfinite(ref["x"]).all()
    assert moved
    for ranks, method in ((2, "slab"), (2, "orb"), (3, "orb"), (3, "slab"), (4, "orb")):
        got = run_case(name, ranks, method, tmp_path)
        for k in set(ref) - {"fewest_owned"}:  # the per-rank particle counts differ by design
            assert np.array_equal(ref[k], got[k]), f"{name}: field {k} differs on {ranks} ranks ({method})"
