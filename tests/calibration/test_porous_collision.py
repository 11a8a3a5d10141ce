"""Head-on collision of two porous aggregates (jobs/porous_collision.toml, 0.5 m/s each) with the full solver.

Run at a coarser spacing (3 lattice spacings per radius, 93 particles per sphere) and with the spheres moved
apart so that their surfaces start 3.4 spacings apart (just outside the kernel support), until the collision has completed: the relative velocity of the two bodies' centres of mass has
reversed (rebound) or fallen below 2 % of the impact speed (the aggregates stick; measured 1.3 % at 0.65 ms).
Checks at every step: total mass exact, linear momentum to round-off, filling factor within
[density floor, phi2], all fields finite (the simulation itself raises on non-finite values).
"""
import pytest
import numpy as np

from mpisph import jobs
from mpisph.scene import reader as scene
from mpisph.solver.simulation import Simulation

DX = 0.25e-3 / 3  # m: 3 spacings per radius
OVERRIDES = [f"bodies.left.spacing={DX}", f"bodies.right.spacing={DX}",
             "bodies.left.center=[-3.1e-4, 0.0, 0.0]", "bodies.right.center=[3.1e-4, 0.03e-3, 0.0]",
             "scene.t_end=1.0e-3"]
REST = 0.02  # |v_rel| / impact speed below which the bodies are at rest relative to each other


@pytest.mark.slow
def test_porous_collision_conserves_and_completes():
    sc = scene.load(jobs.path("porous_collision"), OVERRIDES)
    sim = Simulation(sc)
    mat = sc["materials"]["dust"]
    rho_s, phi2, floor = mat["rho_s"], mat["phi2"], mat["density_floor"]
    p = sim.p
    left_gids = np.sort(p.gid[p.x[:, 0] < 0])
    inside = sum(1 for i in range(-3, 4) for j in range(-3, 4) for k in range(-3, 4) if i * i + j * j + k * k < 9)
    assert len(left_gids) == len(p) // 2 == inside  # lattice points strictly inside 3 spacings: 93

    def relative_velocity(q):
        left = np.isin(q.gid, left_gids)
        return (np.average(q.v[~left, 0], weights=q.m[~left]) - np.average(q.v[left, 0], weights=q.m[left]))

    m0 = p.m.sum()
    mom0 = (p.m[:, None] * p.v).sum(axis=0)
    scale = float(np.sum(p.m * np.linalg.norm(p.v, axis=1)))  # sum m |v|, kg m/s
    v0 = relative_velocity(p)
    assert v0 == -1.0  # approaching at 2 x 0.5 m/s
    worst_mom = 0.0
    phi_hi, phi_lo = 0.0, 1.0
    v_rel = v0
    while sim.t < sc["scene"]["t_end"]:
        sim.advance()
        q = sim.p
        assert len(q) == len(p) and q.m.sum() == m0  # no particle lost or duplicated; masses never change
        worst_mom = max(worst_mom, float(np.abs((q.m[:, None] * q.v).sum(axis=0) - mom0).max()) / scale)
        phi = q.rho / rho_s
        phi_hi, phi_lo = max(phi_hi, phi.max()), min(phi_lo, phi.min())
        v_rel = relative_velocity(q)
        if v_rel > 0 or abs(v_rel) < REST * abs(v0):
            break
    # the collision completed before t_end (measured: sticks, |v_rel| < 2 % after ~3200 steps, t = 0.65 ms)
    assert v_rel > 0 or abs(v_rel) < REST * abs(v0), f"collision not complete at t = {sim.t:.3e} s: v_rel = {v_rel}"
    # momentum: pair forces are antisymmetric; round-off ~1e-17 per step (measured < 1e-15 after 3200 steps)
    assert worst_mom < 1e-13
    # filling factor bounds (measured: 0.1499 .. 0.499 at the first contact particles)
    assert phi_hi <= phi2
    assert phi_lo >= floor * (1.0 - 1e-12)
    assert sim.count("density_floor_clamps") == 0  # the density floor never had to clamp
    assert phi_hi > 0.2  # the contact compacted (the test ran a real collision)
    for name in ("x", "v", "rho", "S", "rho0p", "K"):
        assert np.isfinite(sim.p.arrays[name]).all(), name
