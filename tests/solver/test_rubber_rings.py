"""Colliding elastic rubber rings (Gray, Monaghan & Swift 2001; docs/PHYSICS.md, check 7), 2D, scaled to SI.

Rings of inner radius 3 cm and outer radius 4 cm, E = 1e7 Pa, nu = 0.3975 (K = E / (3 (1 - 2 nu)) = 16.3 MPa,
mu = E / (2 (1 + nu)) = 3.58 MPa), rho = 1000 kg/m^3, each moving at 0.059 c0 (c0 = sqrt(K/rho) = 128 m/s) towards
the other, Monaghan-Gingold viscosity alpha = beta = 1 as in the paper. Spacing 2.5 mm: 360 particles per ring
(Gray et al. used 1 mm). With artificial stress (epsilon 0.3, n 4) the rings bounce apart and stay whole with a
regular particle spacing; without it the tensile regions of the rings clump (pairs collapse far below the spacing).
"""
import pytest
import numpy as np
from solver_helpers import elastic, make_sim, min_pair_distance

from mpisph.physics.artificial_stress import artificial_stress_tensor

DX = 2.5e-3  # m
E_MOD, NU, RHO = 1.0e7, 0.3975, 1000.0
K = E_MOD / (3 * (1 - 2 * NU))
MU = E_MOD / (2 * (1 + NU))
V = 0.059 * np.sqrt(K / RHO)  # m/s, each ring
CHECK_EVERY = 25  # steps between the O(N^2) distance checks
# The first impact of the two lattices (1.5 DX apart at 2 x 7.5 m/s) squeezes the contact pairs to ~0.47 DX with
# or without artificial stress (the runs agree to step ~125); the clumping criterion is taken after it.
AFTER_IMPACT = 150


def rings(artificial_stress):
    xc = 4e-2 + 0.75 * DX  # the outermost lattice points of the two rings start 1.5 DX apart
    bodies = [{"name": name, "shape": "ring", "material": "rubber", "spacing": DX, "radius": 4e-2,
               "inner_radius": 3e-2, "center": [s * xc, 0.0], "velocity": [-s * V, 0.0]}
              for name, s in (("left", -1.0), ("right", 1.0))]
    return make_sim(2, bodies, materials={"rubber": elastic(rho0=RHO, K=K, mu=MU, alpha=1.0, beta=1.0)},
                    effects={"artificial_stress": artificial_stress, "viscosity": "all"},
                    artificial_stress={"epsilon": 0.3, "exponent": 4.0})


def connected_parts(x, link):
    """Number of clusters of points joined by links shorter than `link` (m)."""
    d2 = np.einsum("ijk,ijk->ij", x[:, None] - x[None], x[:, None] - x[None])
    adj = d2 < link * link
    label = -np.ones(len(x), dtype=int)
    parts = 0
    for s in range(len(x)):
        if label[s] >= 0:
            continue
        front = [s]
        label[s] = parts
        while front:
            nxt = np.nonzero(adj[front].any(axis=0) & (label < 0))[0]
            label[nxt] = parts
            front = list(nxt)
        parts += 1
    return parts


@pytest.mark.slow
def test_rings_bounce_with_artificial_stress():
    sim = rings(True)
    left = sim.p.x[:, 0] < 0
    assert 300 <= left.sum() <= 600
    worst = np.inf
    while sim.step < 1600:
        sim.advance()
        if sim.step % CHECK_EVERY == 0:
            if sim.step >= AFTER_IMPACT:
                worst = min(worst, min_pair_distance(sim.p.x) / DX)
            if np.mean(sim.p.v[left, 0]) < -0.05 * V:  # the left ring moves back: it bounced (~900 steps)
                break
    assert np.mean(sim.p.v[left, 0]) < -0.05 * V
    # no clumping: the closest pair stays above half the spacing (measured min 0.61 DX)
    assert worst > 0.5
    # no fracture: each ring is one cluster of lattice-neighbour links (sqrt(2) DX on the initial lattice)
    for ring in (left, ~left):
        assert connected_parts(sim.p.x[ring], 1.6 * DX) == 1


@pytest.mark.slow
def test_rings_clump_without_artificial_stress():
    sim = rings(False)
    worst = np.inf
    while sim.step < 900 and worst > 0.2:  # stop as soon as the instability shows (measured at ~600 steps)
        sim.advance()
        if sim.step % CHECK_EVERY == 0 and sim.step >= AFTER_IMPACT:
            worst = min(worst, min_pair_distance(sim.p.x) / DX)
    # the tensile instability pulls pairs together far below the spacing (measured 0.19 DX at step 600 and
    # 0.015 DX at 675), which never happens with the artificial stress (>= 0.61 DX over the whole bounce)
    assert worst < 0.2


def test_artificial_stress_tensor_is_minus_eps_times_tensile_part():
    rng = np.random.default_rng(7)
    out3, out2 = np.empty((3, 3)), np.empty((2, 2))
    for trial in range(200):
        a = rng.normal(size=(3, 3)) * 1e5
        a = a + a.T
        if trial % 4 == 0:
            a[0, 1] = a[1, 0] = 0.0  # degenerate and already diagonal blocks
            a[1, 1] = a[0, 0]
        for dim, out in ((3, out3), (2, out2)):
            s = np.ascontiguousarray(a[:dim, :dim])
            artificial_stress_tensor(s, 0.3, dim, out)
            w, q = np.linalg.eigh(s)
            expected = -0.3 * (q * np.maximum(w, 0.0)) @ q.T
            assert np.abs(out - expected).max() < 1e-9 * np.abs(a).max()  # round-off of the Jacobi rotations
