"""Tension and fragmentation (issue 7, case 2): the seed 5.1.2 set-up in 2D, phi0 = 0.35 at 8.4 m/s onto a rigid
wall, with Y = |T| (the seed's fragmenting shear model).

Curve: the calibrated dynamic Sigma (phi1 0.12, phi2 0.58, pm 1.3 kPa). The seed's fragmenting variant uses the
shifted *unidirectional* curve (phi2 = 0.33 below phi0 = 0.35: no compaction at all, jobs/fragmentation_shifted.toml);
this case keeps the calibrated curve, so the compacting branch is exercised too (see docs/stability.md). Disc R = 0.5 mm, 305 particles, 600 steps (6.7e-8 s each once compacted).
"""
import numpy as np
import pytest
from stability_helpers import DX, RHO_S, all_finite, dust_sim, kinetic, min_pair_distance

R = 0.5e-3  # m
V0 = 8.4  # m/s
PHI0 = 0.35
STEPS = 600


@pytest.fixture(scope="module")
def fragmenting():
    sim = dust_sim([{"name": "agg", "shape": "circle", "radius": R, "center": [0.0, R + DX], "velocity": [0.0, -V0]}],
                   dust={"phi0": PHI0, "shear_model": "tensile"}, walls=[{"axis": "y", "position": 0.0}])
    e0 = kinetic(sim.p)
    rec = {"ek": [], "ratio": [], "finite": True}
    while sim.step < STEPS:
        sim.advance()
        q = sim.p
        rec["ek"].append(kinetic(q) / e0)
        rec["finite"] &= all_finite(q)
        if sim.step % 10 == 0:
            # closest pair against the spacing that compaction explains: uniaxial compaction from phi0 to phi
            # shrinks the lattice spacing along the compaction axis to DX phi0 / phi
            phi_max = q.rho.max() / RHO_S
            rec["ratio"].append(min_pair_distance(q.x) / (DX * PHI0 / phi_max))
    rec["sim"] = sim
    rec["e0"] = e0
    return rec


def test_fragmenting_impact_is_finite_and_dissipative(fragmenting):
    sim = fragmenting["sim"]
    assert fragmenting["finite"]
    # no external work; plastic flow dissipates: kinetic <= E0 + time-discretisation error (2 %, as in
    # tests/solver/test_collision_conservation.py). Measured max 1.004 (elastic rebound waves in the contact layer)
    assert max(fragmenting["ek"]) <= 1.02
    # the disc is being stopped (measured centre-of-mass speed -4.2 m/s after 600 steps, from -8.4)
    v_cm = np.average(sim.p.v[:, 1], weights=sim.p.m)
    assert -0.7 * V0 < v_cm < 0
    # tension is active (tensile flow at the free surfaces and behind the compaction front) and the density
    # floor (1 % of rho_s) never has to act (measured: tensile flow counts > 3e4, floor clamps 0, phi_min 0.06)
    assert sim.count("sirono_tensile_flow") > 0 and sim.count("density_floor_clamps") == 0
    assert (sim.p.rho / RHO_S).max() > 0.5  # contact layer compacted


@pytest.mark.xfail(strict=True, reason="finding: particles approach to 0.005-0.05 DX (0.1-1.4 % of the spacing "
                   "compaction explains), on the symmetry axis and in the contact layer; artificial stress "
                   "(eps 0.3, n 4) does not prevent it (worst 0.0005) and adds 5 % kinetic energy; also with Y = sqrt(Sigma |T|) "
                   "(0.014), the Wendland C2 kernel (0.0019) or h following the density (0.023 against 0.015 with fixed h). "
                   "Decided: a known limit of the model at 8.4 m/s compaction, kept strict so a cure shows; the "
                   "energy bound and the outcome above hold (docs/stability.md)")
def test_no_clumping_beyond_compaction(fragmenting):
    # a factor 0.5 below the compaction spacing allows for lattice shear and the rest of the kernel support
    assert min(fragmenting["ratio"]) > 0.5
