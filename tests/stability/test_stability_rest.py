"""A porous block resting under gravity on a rigid wall stays at rest (issue 7, case 4), 2D.

Block 1.0 x 0.5 mm (H = 0.5 mm, phi0 = 0.15, 231 particles), bottom row half a spacing above a mirror wall (the
mirror lattice continues the block's), g = 9.81 m/s^2, started at rest with zero stress: gravity is switched on
suddenly. 1000 steps = 0.5 ms = 39 sound-crossing times H / c_P (c_P = 38.7 m/s).

Bounds: under its own weight an elastic column of bulk modulus K settles statically by the strain
rho g (H - y) / K: its centre of mass drops by rho g H^2 / (3 K) = 0.82 nm, its top by rho g H^2 / (2 K)
= 1.23 nm (K = 0.3 MPa; the stress, 1.5 Pa at the bottom, is far below Sigma = 37 Pa: elastic). A suddenly loaded
undamped elastic system overshoots to at most twice its static deflection, and K is a lower bound of the
column's stiffness (the 2D Young modulus with mu = K/2 is 4/3 K): drift <= 2 x static settling.
"""
import pytest
import numpy as np
from stability_helpers import DX, all_finite, dust_sim

H = 0.5e-3  # m
RHO = 300.0  # kg/m^3: phi0 rho_s
K = 3.0e5  # Pa: K(rho_i) of seed eq. 15
G = 9.81  # m/s^2
STEPS = 1000


@pytest.mark.slow
def test_block_on_wall_stays_at_rest():
    sim = dust_sim([{"name": "block", "shape": "rectangle", "size": [1.0e-3, H], "center": [0.0, H / 2 + DX / 2]}],
                   effects={"gravity": True}, walls=[{"axis": "y", "position": 0.0}])
    x0 = sim.p.x.copy()
    ycm0 = np.average(x0[:, 1], weights=sim.p.m)
    drop_cm, move, vmax = 0.0, 0.0, 0.0
    while sim.step < STEPS:
        sim.advance()
        q = sim.p
        assert all_finite(q)
        drop_cm = max(drop_cm, abs(np.average(q.x[:, 1], weights=q.m) - ycm0))
        move = max(move, float(np.abs(q.x - x0).max()))
        vmax = max(vmax, float(np.abs(q.v).max()))
    assert sim.t > 30 * H / 38.7  # many sound-crossing times
    static_cm = RHO * G * H ** 2 / (3 * K)
    static_top = RHO * G * H ** 2 / (2 * K)
    # measured: centre of mass 1.45e-9 m (0.88 of the bound), largest particle displacement 2.4e-9 m
    assert drop_cm <= 2 * static_cm
    # no particle wanders: a tenth of the spacing is far above any elastic settling (measured 4.8e-5 DX)
    assert move < 0.1 * DX
    # speed from energy: no particle can gain more than the potential energy of twice the top settling,
    # v <= sqrt(2 g 2 static_top) = 2.2e-4 m/s (measured 1.5e-4 m/s)
    assert vmax <= np.sqrt(4 * G * static_top)
