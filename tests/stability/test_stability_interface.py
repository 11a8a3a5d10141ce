"""Glass-dust interface with a bulk-modulus contrast of 1e4 (issue 7, case 3), 2D.

Glass (Murnaghan, seed eq. 14) with K0 = 3 GPa, mu = 1.5 GPa against dust of K(phi0 = 0.15) = 0.3 MPa (seed
eq. 15): K ratio 1e4, sound speeds 1331 vs 38.7 m/s (ratio 34, the time step is the glass's). A glass disc
(R = 0.25 mm, 76 particles) starts one spacing above a dust block (1.5 x 0.6 mm, 396 particles) at 0.5 m/s, in
contact from the first step; the seed's viscosity rule (alpha = 1 on the glass and its dust neighbours).
600 steps = 8.8 us: the contact transient, in which a stiff/soft interface would blow up if it were unstable.
"""
import pytest
import numpy as np
from stability_helpers import DX, RHO_S, all_finite, dust_sim, kinetic, momentum

V0 = 0.5  # m/s
STEPS = 600


@pytest.mark.slow
def test_stiff_glass_on_soft_dust_stays_finite_and_conserves_momentum():
    glass = {"eos": "murnaghan", "K0": 3.0e9, "mu": 1.5e9, "alpha": 1.0}
    sim = dust_sim([{"name": "dust", "shape": "rectangle", "size": [1.5e-3, 0.6e-3], "center": [0.0, -0.3e-3]},
                    {"name": "bead", "shape": "circle", "material": "glass", "radius": 0.25e-3,
                     "center": [0.0, 0.25e-3 + DX], "velocity": [0.0, -V0]}],
                   effects={"viscosity": "contact"}, extra_materials={"glass": glass})
    assert abs(sim.pl.table[1, 2] / sim.p.K[sim.p.mat == 0].max() - 1.0e4) < 1e-6  # the contrast is 1e4
    dust = sim.p.mat == 0
    p0 = momentum(sim.p)
    scale = float(np.sum(sim.p.m * np.linalg.norm(sim.p.v, axis=1)))
    e0 = kinetic(sim.p)
    worst_p = v_dust = 0.0
    ek_max = 0.0
    while sim.step < STEPS:
        sim.advance()
        q = sim.p
        assert all_finite(q)
        worst_p = max(worst_p, float(np.abs(momentum(q) - p0).max()) / scale)
        v_dust = max(v_dust, float(np.linalg.norm(q.v[dust], axis=1).max()))
        ek_max = max(ek_max, kinetic(q) / e0)
    # pair terms antisymmetric (also glass-dust pairs and their viscosity): round-off only, measured 1.7e-15
    assert worst_p < 1e-13
    # not blown apart: a piston pushing a medium at V0 gives it particle velocity V0; a reflection at a free
    # surface at most doubles it, so no dust particle may exceed 2 V0 (measured 0.60 m/s = 1.2 V0)
    assert v_dust < 2.0 * V0
    # no energy from the interface: kinetic <= E0 + 2 % time-discretisation error (measured max 1.0)
    assert ek_max <= 1.02
    # the bead is being stopped, not bounced hard or accelerated (measured -0.487 m/s after 600 steps)
    v_bead = np.average(sim.p.v[~dust, 1], weights=sim.p.m[~dust])
    assert -V0 < v_bead < 0
    # the dust under the bead compacts only moderately at 0.5 m/s (measured max phi 0.159)
    assert 0.15 < (sim.p.rho[dust] / RHO_S).max() < 0.3
