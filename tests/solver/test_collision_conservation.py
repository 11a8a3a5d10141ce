"""Conservation in an oblique collision of two elastic bodies, for both integrators.

Linear momentum: every pair term of the momentum equation is antisymmetric to the last bit (grad W_ji =
-grad W_ij, symmetric pair means), so sum m v changes by round-off only. Energy: kinetic + elastic energy
E = sum m v^2/2 + sum V (p^2/(2K) + S:S/(4 mu)) is conserved up to the time discretisation (see the test).
Angular momentum is not checked here: deviatoric pair forces are not central, and at the sliding contact of an
oblique impact their torque is large (measured: L of this 2D collision changes by ~14 %).
"""
import numpy as np
import pytest
from solver_helpers import energies, make_sim, momentum

DX = 1.0e-3  # m
V = 0.25  # m/s: impact speed of body a; body b comes at -1.5 V (v/c_P ~ 0.01)
GAP = 2.7  # closest initial distance between particles of the two bodies, in DX (just beyond the support 2.6 DX)


def colliding_pair(dim, integrator):
    if dim == 2:
        ra, rb, off = 8, 6, 3.0  # radii and lateral offset (DX): 197 + 113 particles
        shape = "circle"
    else:
        ra, rb, off = 4, 3, 1.5  # 257 + 123 particles
        shape = "sphere"
    zero = [0.0] * (dim - 2)
    bodies = [{"name": "a", "shape": shape, "material": "el", "spacing": DX, "radius": ra * DX,
               "center": [-(ra + GAP) * DX, 0.0] + zero, "velocity": [V, 0.1 * V] + zero},
              {"name": "b", "shape": shape, "material": "el", "spacing": DX, "radius": rb * DX,
               "center": [(rb + GAP) * DX, off * DX] + zero, "velocity": [-1.5 * V, 0.0] + zero}]
    sim = make_sim(dim, bodies, numerics={"integrator": integrator})
    in_a = np.linalg.norm(sim.p.x - np.asarray(bodies[0]["center"]), axis=1) <= ra * DX * (1 + 1e-9)
    # move b along x until the closest pair is GAP apart: the lattice surface lies up to DX inside the radius
    xa, xb = sim.p.x[in_a], sim.p.x[~in_a]
    ex = np.eye(dim)[0]
    lo, hi = 0.0, 4 * GAP * DX
    for _ in range(60):  # bisection on the shift
        mid = 0.5 * (lo + hi)
        d = np.sqrt(np.min(np.sum((xa[:, None] - xb[None] + mid * ex) ** 2, axis=-1)))
        lo, hi = (mid, hi) if d > GAP * DX else (lo, mid)
    sim.p.x[~in_a, 0] -= lo
    return sim, in_a


def min_distance(x, in_a):
    a, b = x[in_a], x[~in_a]
    return float(np.sqrt(np.min(np.sum((a[:, None] - b[None]) ** 2, axis=-1))))


@pytest.mark.parametrize("dim, integrator", [(2, "predictor_corrector"), (2, "leapfrog"), (3, "predictor_corrector"),
                                             (3, "leapfrog")])
@pytest.mark.slow
def test_collision_conserves_momentum_and_energy(dim, integrator):
    sim, in_a = colliding_pair(dim, integrator)
    p0 = momentum(sim.p)
    scale = np.sum(sim.p.m * np.linalg.norm(sim.p.v, axis=1))  # |p| scale of the bodies
    e0 = sum(energies(sim))
    worst_p, worst_e = 0.0, 0.0
    touched = separated = False
    while sim.step < 1500:
        sim.advance()
        worst_p = max(worst_p, np.abs(momentum(sim.p) - p0).max() / scale)
        worst_e = max(worst_e, abs(sum(energies(sim)) - e0) / e0)
        if sim.step % 10 == 0:
            apart = min_distance(sim.p.x, in_a) > 2.6 * DX  # no pair across the bodies within the support
            touched |= not apart
            if touched and apart:
                separated = True
                break
    assert separated  # the bodies met and came apart again (~580 steps in 2D, ~690 in 3D)
    va = np.average(sim.p.v[in_a, 0], weights=sim.p.m[in_a])
    assert va < 0  # body a bounced back
    # round-off: ~1e-16 per step relative to sum m |v| (measured 8e-16 in 2D, 3e-15 in 3D after 570-690 steps)
    assert worst_p < 1e-13
    # The momentum form (sigma_i + sigma_j)/(rho_i rho_j) is the energy conjugate of the continuity and velocity
    # gradient sums, so the semi-discrete SPH conserves this E up to its quadratic (small-strain) form; what is
    # left is time discretisation, largest at the impact transient: measured peak deviations 0.9 % (2D) and
    # 0.4 % (3D) with the predictor-corrector, halved at courant 0.15. The leapfrog's rho and S are half a step
    # ahead of v (staggered), which offsets E by O(dt) dE_el/dt: 1.8 % and 2.2 %, also halved at courant 0.15.
    # (With the sigma/rho^2 form the seed's volume continuity is not conjugate and the peak reached 2.1 %.)
    limit = 0.02 if integrator == "predictor_corrector" else 0.04
    assert worst_e < limit
