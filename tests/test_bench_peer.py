"""`python -m mpisph bench peer` without running either code: the mpisph scene of PySPH's rings example, and the
message when PySPH is not installed. No timing is run or asserted."""
import math

import numpy as np
from mpi_helpers import run_mpisph

from mpisph.app.bench import peer
from mpisph.scene.geometry import build_bodies


def pysph_rings() -> np.ndarray:
    """Positions (n, 2) of PySPH 1.0b2's solid_mech/rings.py, built the way its create_particles does."""
    ro, ri, dx, spacing = 0.04, 0.03, 0.0005, 0.041
    x, y = np.mgrid[-ro:ro:dx, -ro:ro:dx]
    x, y = x.ravel(), y.ravel()
    d = x * x + y * y
    keep = np.flatnonzero((ri * ri <= d) * (d < ro * ro))
    x, y = x[keep], y[keep]
    x = np.concatenate([x - spacing, x + spacing])
    return np.column_stack([x + spacing, np.concatenate([y, y])])


def test_scene_matches_pysph_rings():
    scene = peer.rings_scene()
    assert scene["scene"]["dim"] == 2
    assert scene["numerics"]["h_over_dx"] == 1.5 and scene["numerics"]["dt_max"] == 1e-8
    assert scene["numerics"]["integrator"] == "predictor_corrector" and scene["numerics"]["kernel"] == "cubic"
    eff = scene["effects"]
    assert eff["solid_stress"] and eff["artificial_stress"] and eff["xsph"] and eff["viscosity"] == "all"
    assert scene["artificial_stress"]["epsilon"] == 0.3 and scene["artificial_stress"]["exponent"] == 4.0
    assert scene["xsph"]["epsilon"] == 0.5
    mat = scene["materials"]["rings"]
    E, nu = 1e7, 0.3975
    K, G = E / (3 * (1 - 2 * nu)), E / (2 * (1 + nu))
    assert math.isclose(mat["mu"], G) and math.isclose(mat["K0"], K + G / 3)  # plane strain (documented)
    assert math.isclose(mat["alpha"] * math.sqrt(mat["K0"] + mat["mu"]), math.sqrt(K))  # alpha c_P = PySPH's c0
    assert mat["beta"] == 1.0 and mat["rho0"] == 1.0

    p = build_bodies(scene)
    n = len(p["x"])
    xp = pysph_rings()
    n_pysph = len(xp)
    assert n_pysph == 17592
    # documented difference: PySPH keeps 4 of each ring's 12 outer-circle lattice points by round-off
    assert n == n_pysph - 8
    v0 = 0.059 * math.sqrt(K / 1.0)
    left = p["x"][:, 0] < 0
    assert left.sum() == n // 2
    assert np.allclose(p["v"][left, 0], v0) and np.allclose(p["v"][~left, 0], -v0)
    assert np.allclose(p["m"], 0.0005 ** 2) and np.allclose(p["h"], 1.5 * 0.0005)
    # the rings' facing lattice points are as far apart as in PySPH (6 dx; its rings are centred at 0, 0.082 m)
    gap = p["x"][~left, 0].min() - p["x"][left, 0].max()
    left_p = xp[:, 0] < 0.041
    gap_p = xp[~left_p, 0].min() - xp[left_p, 0].max()
    assert math.isclose(gap, gap_p, rel_tol=1e-9) and math.isclose(gap, 6 * 0.0005, rel_tol=1e-9)


def test_peer_absent_one_line_and_exit_2(tmp_path):
    res = run_mpisph("bench", "peer", "--pysph-python", tmp_path / "no" / "python", "--out", tmp_path / "b.json",
                     cwd=tmp_path, timeout=300)
    assert res.returncode == 2, res.stdout + res.stderr
    lines = [ln for ln in (res.stdout + res.stderr).splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    assert "pip install pysph==1.0b2" in lines[0] and 'numpy<2.4' in lines[0]
    assert not (tmp_path / "b.json").exists()
