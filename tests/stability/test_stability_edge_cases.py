"""Edge cases (issue 7, case 5), 2D: particles flying away from everything, a rank whose domain empties (MPI,
3 ranks), a very low impact speed (0.01 m/s), a grazing impact, and two spinning aggregates colliding."""
from pathlib import Path

import numpy as np
import pytest
from stability_helpers import DX, RHO_S, all_finite, angular_momentum, dust_sim, kinetic, momentum

from mpisph.physics.strength import shear_strength

HERE = Path(__file__).parent


@pytest.mark.slow
def test_clusters_fly_away_and_a_rank_empties(mpi, tmp_path):
    runs = [mpi.dump_run(HERE / "scenes" / "fly_apart.toml", 200, tmp_path / f"fly_{n}.npz", n) for n in (1, 3)]
    mpi.scene_dumps([runs[:1], runs[1:]], tmp_path, ranks=3, timeout=600)  # serial first: it compiles
    one, three = (dict(np.load(r["out"])) for r in runs)
    # the middle slab of 3 starts with 6 of the 18 particles and ends empty (found a bug: check_finite reshaped
    # an empty rank's fields with -1 and crashed; fixed in mpisph/solver/simulation.py)
    assert three["fewest_owned"][1] == 0 and one["fewest_owned"][0] == 18
    for k in one:
        if k != "fewest_owned":
            assert np.array_equal(one[k], three[k]), f"field {k} differs on 3 ranks"
    # nothing acts on clusters beyond each other's support: velocities exact, x = x0 + v t to round-off
    # (|x| ~ 1e-3 m: 1e-15 m per step), the clusters keep their shape
    assert np.all(np.abs(one["v"][:, 0]) == 10.0) and np.all(one["v"][:, 1] == 0.0)
    assert np.all(np.isfinite(one["S"])) and np.abs(one["S"]).max() == 0.0
    left = one["v"][:, 0] < 0
    for side in (left, ~left):
        assert abs(np.ptp(one["x"][side, 0]) - 2 * DX) < 1e-12 and abs(np.ptp(one["x"][side, 1]) - 2 * DX) < 1e-12
    assert abs(one["x"][:, 0].max() - (1.5e-4 + DX + 10.0 * one["t"])) < 1e-12
    assert one["rho"].min() == one["rho"].max() == 0.15 * RHO_S  # no compression, no expansion


@pytest.mark.slow
def test_very_slow_impact_is_gentle():
    # 0.01 m/s onto a wall, disc R = 0.3 mm (109 particles), bottom row DX/2 above the wall (in contact): 1000 steps
    v0 = 0.01
    r = 0.3e-3
    sim = dust_sim([{"name": "a", "shape": "circle", "radius": r, "center": [0.0, r - DX / 2], "velocity": [0.0, -v0]}],
                   walls=[{"axis": "y", "position": 0.0}])
    e0 = kinetic(sim.p)
    ek_max = vmax = 0.0
    ymin = np.inf
    while sim.step < 1000:
        sim.advance()
        assert all_finite(sim.p)
        ek_max = max(ek_max, kinetic(sim.p) / e0)
        vmax = max(vmax, float(np.linalg.norm(sim.p.v, axis=1).max()))
        ymin = min(ymin, float(sim.p.x[:, 1].min()))
    # the elastic contact response: particle speeds at most 2 v0 (reflection doubling; measured 1.49 v0), kinetic
    # energy not above E0 + 2 % (measured max 0.993), no particle moves towards the wall by more than the
    # distance travelled at v0 (measured lowest y 0.496 DX from 0.5 DX), the dust barely compacts (measured 0.1506:
    # the contact stress ~ rho v0 c = 116 Pa is only 3x Sigma(phi0) = 37 Pa)
    assert vmax < 2 * v0
    assert ek_max <= 1.02
    assert ymin > 0.5 * DX - v0 * sim.t
    assert (sim.p.rho / RHO_S).max() < 0.16


@pytest.mark.slow
def test_grazing_impact_conserves_momentum():
    # two discs (R = 0.3 mm, 109 particles each), 1 m/s each, overlapping by 0.2 R across the direction of motion
    v0, r = 1.0, 0.3e-3
    sim = dust_sim([{"name": "a", "shape": "circle", "radius": r, "center": [-r - 2 * DX, -0.9 * r], "velocity": [v0, 0.0]},
                    {"name": "b", "shape": "circle", "radius": r, "center": [r + 2 * DX, 0.9 * r], "velocity": [-v0, 0.0]}])
    a = sim.p.x[:, 0] < 0
    p0 = momentum(sim.p)
    scale = float(np.sum(sim.p.m * np.linalg.norm(sim.p.v, axis=1)))
    e0 = kinetic(sim.p)
    worst_p = ek_max = vmax = 0.0
    while sim.step < 1500:  # the contact passes within ~1100 steps (5.3e-4 s)
        sim.advance()
        assert all_finite(sim.p)
        worst_p = max(worst_p, float(np.abs(momentum(sim.p) - p0).max()) / scale)
        ek_max = max(ek_max, kinetic(sim.p) / e0)
        vmax = max(vmax, float(np.linalg.norm(sim.p.v, axis=1).max()))
    assert worst_p < 1e-13  # antisymmetric pair terms: round-off (measured 7.5e-16)
    assert ek_max <= 1.02  # dissipative contact (measured max 1.0)
    # in the centre-of-mass frame no particle can be faster than the relative speed 2 v0 (measured 1.46 v0)
    assert vmax < 2 * v0
    # the grazing contact slows body a down along x (friction-like shear and plastic work at the contact)
    assert np.average(sim.p.v[a, 0], weights=sim.p.m[a]) < v0


@pytest.mark.slow
def test_spinning_aggregates_keep_angular_momentum():
    # two discs (R = 0.3 mm) spinning at 1667 rad/s (rim speed 0.5 m/s; centrifugal stress rho omega^2 R^2 / 2
    # = 38 Pa < |T| = 1052 Pa: they stay whole), colliding off-centre at 0.5 m/s each, 900 steps
    r, om, v0 = 0.3e-3, 1667.0, 0.5
    sim = dust_sim([{"name": "a", "shape": "circle", "radius": r, "center": [-r - 1.1 * DX, 0.0], "velocity": [v0, 0.0],
                     "angular_velocity": om},
                    {"name": "b", "shape": "circle", "radius": r, "center": [r + 1.1 * DX, 0.5 * r], "velocity": [-v0, 0.0],
                     "angular_velocity": om}])
    l0 = angular_momentum(sim.p)[0]
    worst = 0.0
    phi_max = 0.15
    while sim.step < 900:
        sim.advance()
        assert all_finite(sim.p)
        worst = max(worst, abs(angular_momentum(sim.p)[0] - l0))
        phi_max = max(phi_max, float((sim.p.rho / RHO_S).max()))
    # L is not exact in this SPH (the deviatoric pair forces are not central; tests/solver measured 14 % in an
    # oblique elastic impact). Their torque is bounded by the shear strength: |S| <= Y (von Mises), acting on the
    # contact band of length <= 2 R and width ~ h with lever arm ~ h: |dL/dt| <~ Y(phi_max) 2 R h, so
    # |Delta L| <= Y 2 R h t. Measured |Delta L| = 2.6e-11 kg m/s per m = 1.4e-3 |L0|; the bound is 1.4e-8 (Y at the largest
    # filling factor reached): loose, but it fails for an L error of the size of L itself
    y = shear_strength(phi_max, sim.pl.table[0])
    h = sim.p.h[0]
    assert worst <= y * 2 * r * h * sim.t
