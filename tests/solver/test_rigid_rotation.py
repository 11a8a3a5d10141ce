"""Rigid rotation v = omega x r of an elastic body (docs/PHYSICS.md, check 4), 2D and 3D.

- rates: zero strain rate and zero density rate to round-off with the tensorial correction; bounded without;
- Jaumann sign: with a pre-stress S0 the stress rate is exactly W S0 - S0 W (W the spin of the rotation);
- finite rotation: the pre-stress keeps its principal values and turns with the body, S(t) = R S0 R^T;
- a run: angular momentum is conserved and the stress stays at the physical centrifugal level.
"""
import numpy as np
import pytest
from solver_helpers import (MU, RHO0, angular_momentum, corrected_rows, elastic, make_sim, rates_now,
                            rotation_matrix)

DX = 1.0e-3  # m
RADIUS = {2: 8.0e-3, 3: 4.0e-3}  # 197 and 257 particles
OMEGA = {2: 125.0, 3: [40.0, -30.0, 110.0]}  # rad/s: omega R ~ 1 m/s << c_P ~ 40 m/s
PRE_STRESS = {2: np.array([[1.0, 0.5], [0.5, -1.0]]),
              3: np.array([[1.0, 0.5, 0.3], [0.5, -1.0, 0.0], [0.3, 0.0, 0.0]])}  # Pa, deviatoric


def spin(dim):
    """W = (G - G^T)/2 with G^ab = dv^a/dx^b of v = omega x r (here G = W)."""
    o = np.array([0.0, 0.0, OMEGA[2]]) if dim == 2 else np.asarray(OMEGA[3])
    w = np.array([[0.0, -o[2], o[1]], [o[2], 0.0, -o[0]], [-o[1], o[0], 0.0]])
    return w[:dim, :dim], float(np.linalg.norm(o))


def rotating_body(dim, tc, mu=MU, lattice="cubic"):
    body = {"name": "disc", "shape": "circle" if dim == 2 else "sphere", "material": "el", "spacing": DX,
            "radius": RADIUS[dim], "angular_velocity": OMEGA[dim], "lattice": lattice}
    return make_sim(dim, [body], materials={"el": elastic(mu=mu)}, effects={"tensorial_correction": tc})


@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
def test_rotation_rates_vanish_with_correction(dim):
    sim = rotating_body(dim, tc=True)
    q, k = rates_now(sim)
    w, om = spin(dim)
    ok = corrected_rows(q, sim.solver.nb, dim)
    # the safeguard must leave the correction on for the ordinary free surface of a disc/sphere
    assert ok.all()
    # continuity: rho sum_j V_j v_ij . C grad W = -rho tr(G) = 0 exactly for a linear field: round-off only
    assert np.abs(k.drho).max() < 1e-12 * RHO0 * om
    # Hooke with S = 0: dS = 2 mu dev(eps) and eps = sym(W) = 0 exactly where C = (M^T)^-1 is applied
    assert np.abs(k.dS).max() < 1e-11 * 2 * MU * om


@pytest.mark.parametrize("dim", [2, 3])
def test_rotation_rates_bounded_without_correction(dim):
    sim = rotating_body(dim, tc=False)
    _, k = rates_now(sim)
    _, om = spin(dim)
    # uncorrected: G = W M with M = sum_j V_j (x_j - x_i) (x) grad W_ij; tr(W M) = 0 (M symmetric), so the density
    # rate still vanishes; the strain rate (W M - M W)/2 is nonzero at the surface, where M ~ 0.5-1, and is
    # bounded by |omega| |M - I| < |omega| (measured 0.12-0.13 |omega|)
    assert np.abs(k.drho).max() < 1e-12 * RHO0 * om
    spurious = np.abs(k.dS).max() / (2 * MU * om)
    assert 1e-3 < spurious < 0.5


@pytest.mark.parametrize("dim", [2, 3])
def test_jaumann_rate_of_prestress_in_rotation(dim):
    sim = rotating_body(dim, tc=True)
    s0 = PRE_STRESS[dim]
    sim.p.S[:] = s0
    _, k = rates_now(sim)
    w, om = spin(dim)
    expected = w @ s0 - s0 @ w  # d/dt (R S0 R^T) at t = 0 with dR/dt = W R
    assert np.abs(expected).max() > 0.5 * om * np.abs(s0).max()  # the check is not vacuous
    assert np.abs(k.dS - expected).max() < 1e-11 * (2 * MU + np.abs(s0).max()) * om


@pytest.mark.parametrize("dim", [2, 3])
def test_prestress_turns_with_the_body(dim):
    # mu = 0 removes the Hooke term, so S changes only by the Jaumann rotation terms (a mu > 0 pre-stressed free
    # body is out of equilibrium at its surface and would relax S by O(S0) within one sound crossing).
    sim = rotating_body(dim, tc=True, mu=0.0)
    s0 = PRE_STRESS[dim]
    sim.p.S[:] = s0
    w, om = spin(dim)
    sim.run(t_end=0.3 / om)  # 0.3 rad: ~200 steps
    theta = sim.t * (OMEGA[2] if dim == 2 else np.asarray(OMEGA[3]))
    rot = rotation_matrix(theta)
    expected = rot @ s0 @ rot.T
    err = np.linalg.norm(sim.p.S - expected, axis=(1, 2)) / np.linalg.norm(s0)
    unrotated = np.linalg.norm(sim.p.S - s0, axis=(1, 2)) / np.linalg.norm(s0)
    # without the rotation terms the error would be |R S0 R^T - S0| / |S0| ~ 2 sin(theta) ~ 0.5, with the wrong
    # sign ~ 2 sin(2 theta) ~ 1.1; the body here is a fluid drop (mu = 0) whose surface particles wobble under the
    # unbalanced pre-stress, so the local spin differs from omega by up to a few percent (measured max 3.5 %,
    # median 5e-4 in 2D; 0.9 %, 5e-3 in 3D)
    assert unrotated.min() > 0.4
    assert err.max() < 0.1
    assert np.median(err) < 0.01
    # dS = Omega S - S Omega with antisymmetric Omega keeps the eigenvalues for any Omega: only the O(dt^3)
    # midpoint error remains (measured 4e-7 of |S0|)
    ev = np.linalg.eigvalsh(sim.p.S)
    assert np.abs(ev - np.linalg.eigvalsh(s0)).max() < 1e-4 * np.abs(s0).max()


@pytest.mark.parametrize("dim", [2, 3])
def test_angular_momentum_of_rotating_elastic_body(dim):
    sim = rotating_body(dim, tc=True)
    _, om = spin(dim)
    l0 = angular_momentum(sim.p)
    sim.run(t_end=0.6 / om)  # ~500 steps
    dl = np.linalg.norm(angular_momentum(sim.p) - l0) / np.linalg.norm(l0)
    # Pressure pair forces are central (torque-free); deviatoric pair forces are not, their torque ~ the
    # commutator of S with the neighbour moment matrix, which is nonzero only at the surface and small while S
    # stays at the centrifugal level; the midpoint rule adds O((omega dt)^3) per step. Measured 5e-6 (2D and
    # 3D); without the correction (or with surface particles reset to C = I) the spurious strain rate of the
    # rotation builds S up without bound and L drifts by 20-65 % in the same run.
    assert dl < 1e-4
    # elastic stress of a spinning body ~ rho omega^2 R^2 (measured max 0.24 and 0.56 of it)
    assert np.abs(sim.p.S).max() < 2.0 * RHO0 * om ** 2 * RADIUS[dim] ** 2
