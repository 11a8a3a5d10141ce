"""Pair antisymmetry of the momentum equation (docs/PHYSICS.md: Solid SPH; after SWIFT's testSymmetry).

The pair term m_i m_j (sigma_i/rho_i^2 + sigma_j/rho_j^2 - Pi_ij I + f^n (R_i/rho_i^2 + R_j/rho_j^2)) . grad W_ij
changes sign under i <-> j (grad W_ji = -grad W_ij with h_ij the pair mean, Pi_ij and alpha_ij symmetric), so
the total force vanishes and linear momentum is exact. The checks use disordered particles with random masses,
smoothing lengths, densities, velocities and deviatoric stresses, two materials, and every effect that enters the
momentum sum switched on.
"""
import numpy as np
import pytest
from solver_helpers import elastic, make_sim, rates_now

DX = 1.0e-3  # m
EFFECTS = {"viscosity": "all", "artificial_stress": True, "tensorial_correction": True, "xsph": True}
MATERIALS = {"soft": elastic(alpha=1.0, beta=2.0),
             "hard": {"eos": "murnaghan", "rho0": 2500.0, "K0": 5e7, "n": 4.0, "mu": 2e7, "alpha": 0.5}}


def random_cloud(dim, seed):
    """A jittered lattice block of two materials with random state (all rows owned, no ghosts)."""
    n_side = 7 if dim == 2 else 5
    half = 0.5 * (n_side - 1) * DX * 1.001
    shape = "rectangle" if dim == 2 else "box"
    bodies = [{"name": "a", "shape": shape, "material": "soft", "spacing": DX, "size": [2 * half] * dim},
              {"name": "b", "shape": shape, "material": "hard", "spacing": DX, "size": [2 * half] * dim,
               "center": [2 * half + DX] + [0.0] * (dim - 1)}]
    sim = make_sim(dim, bodies, materials=MATERIALS, effects=EFFECTS)
    rng = np.random.default_rng(seed)
    p = sim.p
    n = len(p)
    rho0 = np.where(p.mat == 0, 1000.0, 2500.0)
    p.x[:] += rng.uniform(-0.35, 0.35, size=p.x.shape) * DX
    p.v[:] = rng.normal(size=p.v.shape)  # m/s: many approaching pairs for the viscosity
    p.m[:] *= rng.uniform(0.7, 1.3, size=n)
    p.h[:] *= rng.uniform(0.9, 1.1, size=n)
    p.rho[:] = rho0 * rng.uniform(0.95, 1.05, size=n)  # compression and tension (artificial stress acts)
    s = rng.normal(size=(n, dim, dim)) * 1e4
    s = s + np.transpose(s, (0, 2, 1))
    s -= np.eye(dim) * (np.trace(s, axis1=1, axis2=2) / dim)[:, None, None]
    p.S[:] = s
    return sim


@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
def test_total_force_vanishes(dim):
    sim = random_cloud(dim, seed=dim)
    q, k = rates_now(sim)
    assert len(q) == q.n_local  # no ghosts: every pair is seen from both sides
    assert k.n_pairs > 10 * q.n_local  # the cloud is dense enough to be a real test (15 and 40 per particle)
    assert np.abs(k.mu_max).max() > 0  # viscosity acted
    f = sim.p.m[:, None] * k.dvdt
    scale = np.abs(f).sum(axis=0)
    # each pair term is antisymmetric to the last bit; the sum over ~10^3-10^4 terms of mixed sign leaves
    # round-off ~1e-16 of the sum of magnitudes
    assert (np.abs(f.sum(axis=0)) < 1e-13 * scale).all()


@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
def test_two_particle_forces_are_opposite(dim):
    zero = [0.0] * (dim - 2)
    single = {"shape": "rectangle" if dim == 2 else "box", "spacing": DX, "size": [1.5 * DX] * dim}
    bodies = [{**single, "name": "i", "material": "soft", "center": [0.0, 0.0] + zero,
               "velocity": [0.3, -0.1] + zero},
              {**single, "name": "j", "material": "hard", "center": [1.1 * DX, 0.4 * DX] + zero,
               "velocity": [-0.5, 0.2] + zero}]
    sim = make_sim(dim, bodies, materials=MATERIALS, effects=EFFECTS)
    p = sim.p
    assert len(p) == 2
    p.h[1] *= 1.2  # unequal smoothing lengths: the pair uses h_ij = (h_i + h_j) / 2
    p.rho[:] = [1030.0, 2480.0]  # tension in j: artificial stress on
    p.S[0] = np.diag([2e4, -2e4] + [0.0] * (dim - 2))
    p.S[1, 0, 1] = p.S[1, 1, 0] = 3e5
    _, k = rates_now(sim)
    f_i, f_j = p.m[0] * k.dvdt[0], p.m[1] * k.dvdt[1]
    assert np.abs(f_i).max() > 0
    assert np.abs(f_i + f_j).max() < 1e-15 * np.abs(f_i).max()


@pytest.mark.parametrize("dim", [2, 3])
def test_uniform_translation_has_no_rates(dim):
    sim = random_cloud(dim, seed=10 + dim)
    sim.p.v[:] = np.arange(1, dim + 1) * 0.7  # one velocity for all: v_ij = 0 in every pair
    _, k = rates_now(sim)
    # continuity and the velocity gradient only see v_ij: exactly zero, corrected or not
    assert np.abs(k.drho).max() == 0.0
    # dS = 2 mu dev(eps) + Omega S - S Omega with G = 0 exactly
    assert np.abs(k.dS).max() == 0.0
