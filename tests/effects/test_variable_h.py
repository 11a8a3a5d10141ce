"""Variable smoothing length (mpisph/effects/variable_h.py): h follows the density where the dust is compacted,
never grows past its start, keeps momentum exact and gives the same bits on any rank count."""
import numpy as np
import pytest

from mpisph.scene import reader as scene_mod
from mpisph.effects.variable_h import smoothing_length
from mpisph.solver.simulation import Simulation

DX = 5.0e-5  # m
R = 0.3e-3  # m
V0 = 3.0  # m/s: each disc, head-on (a compacting collision, Mach ~0.08 against the dust's 38.7 m/s)


def discs(variable_h: bool) -> dict:
    """Two porous dust discs head-on, no wall, no gravity (2D, calibrated Sirono dust, contact effect on)."""
    return scene_mod.resolve({
        "scene": {"name": "vh", "dim": 2, "t_end": 1.0},
        "effects": {"solid_stress": True, "porosity": True, "plasticity": True, "tensorial_correction": True,
                    "contact": True, "variable_h": variable_h},
        "materials": {"dust": {"eos": "sirono", "K0": 1.0e4}},
        "bodies": [{"name": "a", "shape": "circle", "material": "dust", "radius": R, "spacing": DX,
                    "center": [-R - 0.8 * DX, 0.0], "velocity": [V0, 0.0]},
                   {"name": "b", "shape": "circle", "material": "dust", "radius": R, "spacing": DX,
                    "center": [R + 0.8 * DX, 0.0], "velocity": [-V0, 0.0]}]})


def momentum(p):
    n = p.n_local
    return (p.m[:n, None] * p.v[:n]).sum(axis=0)


@pytest.fixture(scope="module")
def collision():
    sim = Simulation(discs(True))
    h_start = sim.p.h.copy()
    p0 = momentum(sim.p)
    scale = float(np.sum(sim.p.m * np.linalg.norm(sim.p.v, axis=1)))
    for _ in range(150):
        sim.advance()
    return sim, h_start, p0, scale


def test_h_follows_the_density_where_compacted_and_never_grows(collision):
    sim, h_start, _, _ = collision
    p = sim.p
    order = np.argsort(p.gid)
    h, h0, rho, rho0 = p.h[order], p.h0[order], p.rho[order], p.rho_h0[order]
    assert np.array_equal(h0, h_start)  # the start values are kept
    np.testing.assert_array_equal(h, smoothing_length(h0, rho0, rho, 2))
    assert np.all(h <= h0)
    compacted = rho > 1.05 * rho0
    assert compacted.sum() > 10  # the contact compacted dust
    # rho h^2 is the start's where compacted (2D): the neighbour count is kept
    np.testing.assert_allclose(rho[compacted] * h[compacted] ** 2, rho0[compacted] * h0[compacted] ** 2, rtol=1e-13)
    assert np.all(h[~(rho > rho0)] == h0[~(rho > rho0)])


def test_momentum_stays_exact(collision):
    """h_ij = (h_i + h_j)/2 keeps every pair term antisymmetric: momentum to rounding (1e-13 of sum m |v|)."""
    sim, _, p0, scale = collision
    assert np.abs(momentum(sim.p) - p0).max() < 1e-13 * scale


def test_off_leaves_h_fixed():
    sim = Simulation(discs(False))
    h = sim.p.h.copy()
    for _ in range(20):
        sim.advance()
    assert np.array_equal(sim.p.h[np.argsort(sim.p.gid)], h[np.argsort(sim.p.gid)]) and "h0" not in sim.p


@pytest.mark.slow
def test_two_ranks_with_a_wall_equal_one_rank(mpi, tmp_path):
    """The reduced bead drop (wall mirrors, the contact effect, gravity) with variable h: 40 steps on 1 and on 2
    ranks give the same bits."""
    from mpisph.jobs import path as job_path
    sets = ["effects.variable_h=true", "output.every_time=0"]
    runs = [mpi.dump_run(job_path("bead_drop_2d_reduced"), 40, tmp_path / f"r{n}.npz", n, sets) for n in (1, 2)]
    mpi.scene_dumps([runs], tmp_path, ranks=2, timeout=600)
    a, b = (np.load(tmp_path / f"r{n}.npz") for n in (1, 2))
    for k in ("x", "v", "rho", "h", "S"):
        assert np.array_equal(a[k], b[k]), k
    assert (a["h"] < a["h0"]).any()  # h did change
