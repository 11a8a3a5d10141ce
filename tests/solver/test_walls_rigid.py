"""Rigid boundaries: an elastic ball bouncing on a mirror wall (docs/PHYSICS.md, check 6) and a rigid body hitting an elastic
block (rigid materials, `mpisph.solver.rigid`)."""
import numpy as np
import pytest
from solver_helpers import K0, MU, RHO0, elastic, make_sim, momentum

DX = 1.0e-3  # m
SUPPORT = 2.6 * DX  # 2 h at h = 1.3 DX


@pytest.mark.slow
@pytest.mark.parametrize("integrator", ["predictor_corrector", "leapfrog"])
def test_elastic_ball_bounces_on_mirror_wall(integrator):
    # Radius 3.9 DX (251 particles): the lowest lattice layer is a flat disc of 21 particles. (At an integer radius
    # the lattice sphere has a lone pole particle; its own pressure pushes it ahead of the body into the wall, where
    # the mirror repulsion vanishes with the kernel gradient: measured e = 0.73 for R = 5 DX.)
    v = 0.25  # m/s, v / c_P = 0.006
    ball = {"name": "ball", "shape": "sphere", "material": "el", "spacing": DX, "radius": 3.9 * DX,
            "center": [0.0, 0.0, 4.4 * DX], "velocity": [0.0, 0.0, -v]}
    sim = make_sim(3, [ball], walls=[{"axis": "z", "position": 0.0}], numerics={"integrator": integrator})
    assert abs(sim.p.x[:, 2].min() - 1.4 * DX) < 1e-12  # starts just outside the mirrors' reach (1.3 DX)
    touched = False
    lowest = np.inf
    while sim.step < 2000:
        sim.advance()
        z = sim.p.x[:, 2].min()
        lowest = min(lowest, z)
        touched |= z < 0.5 * SUPPORT
        if touched and z > 0.5 * SUPPORT:  # no particle interacts with a mirror any more (~530 steps)
            break
    assert touched and sim.p.x[:, 2].min() > 0.5 * SUPPORT
    e = np.average(sim.p.v[:, 2], weights=sim.p.m) / v
    # Restitution: the elastic energy left in the ball's vibrations after contact is all that is lost (no
    # viscosity); measured e = 0.96 with both integrators. docs/PHYSICS.md, check 6 asks for near 1; > 0.8 at 251 particles.
    assert 0.8 < e < 1.0 + 1e-3
    # no particle crosses the wall: the bottom layer stops at ~0.7 DX (measured 0.68 DX)
    assert lowest > 0.3 * DX
    # a normal impact on a free-slip wall leaves the tangential momentum zero
    assert np.abs(momentum(sim.p)[:2]).max() < 1e-12 * np.sum(sim.p.m) * v


def pair_distances(x):
    d = np.sqrt(np.einsum("ijk,ijk->ij", x[:, None] - x[None], x[:, None] - x[None]))
    return d[np.triu_indices(len(x), 1)]


def rigid_on_block(dim, integrator):
    steel = elastic(rho0=3000.0, K=1e8, mu=5e7, rigid=True)  # 3x the block's density
    if dim == 2:
        block = {"name": "block", "shape": "rectangle", "size": [20 * DX, 8 * DX], "center": [0.0, 0.0]}
        disc = {"name": "disc", "shape": "circle", "radius": 4 * DX, "center": [4 * DX, 9.4 * DX],
                "velocity": [0.15, -0.5], "angular_velocity": 50.0}
    else:
        block = {"name": "block", "shape": "box", "size": [10 * DX, 10 * DX, 4 * DX], "center": [0.0, 0.0, 0.0]}
        disc = {"name": "disc", "shape": "sphere", "radius": 2.5 * DX, "center": [1.5 * DX, 0.5 * DX, 5.4 * DX],
                "velocity": [0.15, 0.0, -0.5], "angular_velocity": [0.0, 150.0, 100.0]}
    bodies = [{**block, "material": "el", "spacing": DX}, {**disc, "material": "steel", "spacing": DX}]
    return make_sim(dim, bodies, materials={"el": elastic(), "steel": steel}, numerics={"integrator": integrator})


def block_energy(sim, rigid):
    p = sim.p
    el = ~rigid
    pr = K0 * (p.rho[el] / RHO0 - 1.0)
    ss = np.einsum("iab,iab->i", p.S[el], p.S[el])
    elastic_e = np.sum(p.m[el] / p.rho[el] * (pr * pr / (2 * K0) + ss / (4 * MU)))
    return 0.5 * np.sum(p.m * np.einsum("ij,ij->i", p.v, p.v)) + elastic_e


@pytest.mark.parametrize("dim, integrator", [(2, "predictor_corrector"), (2, "leapfrog"), (3, "predictor_corrector")])
def test_rigid_body_keeps_its_shape_and_momentum(dim, integrator):
    sim = rigid_on_block(dim, integrator)
    rigid = sim.p.mat == 1
    up = dim - 1
    d0 = pair_distances(sim.p.x[rigid])
    p0 = momentum(sim.p)
    scale = np.sum(sim.p.m * np.linalg.norm(sim.p.v, axis=1))
    e0 = block_energy(sim, rigid)
    worst_d = worst_p = worst_e = 0.0
    touched = False
    while sim.step < (400 if dim == 2 else 300):  # contact from step ~60; rebound by step 200 (2D) / 150 (3D)
        sim.advance()
        worst_p = max(worst_p, np.abs(momentum(sim.p) - p0).max() / scale)
        worst_e = max(worst_e, abs(block_energy(sim, rigid) - e0) / e0)
        if sim.step % 10 == 0:
            worst_d = max(worst_d, np.abs(pair_distances(sim.p.x[rigid]) / d0 - 1.0).max())
            touched |= sim.p.x[rigid, up].min() - sim.p.x[~rigid, up].max() < SUPPORT
    # each step ends with an exact isometry of the body (mpisph.solver.rigid.rigidify): round-off only, measured 5e-14
    assert worst_d < 1e-9
    # pair terms antisymmetric, the rigid projection keeps the body's momentum: measured 4e-15 - 7e-15
    assert worst_p < 1e-13
    # the disc hit the block and moves back up relative to it (measured +0.27 m/s in 2D, +0.35 m/s in 3D, from
    # -0.5 m/s: the free block carries vibrations and rotation away)
    v_rel = (np.average(sim.p.v[rigid, up], weights=sim.p.m[rigid])
             - np.average(sim.p.v[~rigid, up], weights=sim.p.m[~rigid]))
    assert touched and v_rel > 0
    # Energy (kinetic + the block's elastic energy) with a 3:1 density contrast at the contact: kept by the
    # energy-conjugate momentum form (with sigma/rho^2 the disc gained 20x its energy and sank into the block);
    # measured peak deviations 0.2-0.5 % over the impact and rebound
    assert worst_e < 0.02


def test_fast_particle_cannot_pass_a_wall():
    """A lone particle thrown at a wall at 50 m/s (its mirror force is negligible: no pressure, and the kernel
    gradient vanishes as it nears the plane): `Walls.keep_inside` reflects it specularly, so it ends on the fluid
    side moving away with its speed unchanged, and the reflection is counted."""
    v = 50.0
    dot = {"name": "dot", "shape": "box", "material": "el", "spacing": DX, "size": [1.5 * DX, 1.5 * DX, 1.5 * DX],
           "center": [0.0, 0.0, 2.0 * DX], "velocity": [3.0, 0.0, -v]}
    sim = make_sim(3, [dot], walls=[{"axis": "z", "position": 0.0}], numerics={"dt_max": 2.0e-6})
    assert sim.p.n_local == 1
    while sim.t < 2.0 * (2.0 * DX / v) and sim.step < 10_000:
        sim.advance()
        assert sim.p.x[0, 2] >= 0.0
    assert sim.n_reflected == 1
    assert sim.p.v[0, 2] > 0.99 * v  # moving away, speed kept (only the tiny mirror force acted)
    assert sim.p.v[0, 0] == pytest.approx(3.0, rel=1e-6)  # free slip: tangential velocity unchanged
