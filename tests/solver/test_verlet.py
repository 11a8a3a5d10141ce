"""Verlet lists (mpisph.solver.simulation): the halo, the wall mirrors and the padded neighbour lists live for many
steps, and every pair closer than 2 h_ij is in the lists at every evaluation (both stages of every step)."""
import numpy as np
import pytest

from mpisph import jobs
from mpisph.scene import reader as scene
from mpisph.physics.kernels import SUPPORT
from mpisph.solver.simulation import Simulation

from solver_helpers import elastic, make_sim


def pairs_within(x, h, i):
    """Rows j (any row, ghosts and mirrors included) with |x_i - x_j| < 2 h_ij, by brute force."""
    d = np.sqrt(np.einsum("ij,ij->i", x - x[i], x - x[i]))
    return np.flatnonzero(d < SUPPORT * 0.5 * (h + h[i]))


@pytest.mark.slow
@pytest.mark.parametrize("integrator", ["predictor_corrector", "leapfrog"])
def test_lists_hold_every_pair_and_live_for_many_steps(integrator):
    sc = scene.load(jobs.path("bouncing_aggregate"), ["bodies.aggregate.spacing=1.25e-4",
                                                      "bodies.aggregate.center=[0,0,0.55e-3]",
                                                      f"numerics.integrator={integrator!r}"])
    sim = Simulation(sc)
    evaluate = sim.evaluate
    checked = {"n": 0, "missing": 0}

    def checked_evaluate(q):
        off, idx = sim.solver.nb[:2]
        n = q.n_local
        for i in range(n):
            have = set(idx[off[i]:off[i + 1]].tolist())
            need = set(pairs_within(q.x, q.h, i).tolist()) - {i}
            checked["missing"] += len(need - have)
        checked["n"] += 1
        return evaluate(q)

    sim.evaluate = checked_evaluate
    while sim.step < 400:  # contact from step ~40, compaction and rebound under way by step 400
        sim.advance()
    evaluations = 2 * 400 if integrator == "predictor_corrector" else 400 + 1  # leapfrog: + its first step's
    assert checked["n"] == evaluations and checked["missing"] == 0
    # the aggregate moves ~4e-4 h per step: the lists are rebuilt about every 10-30 steps, not every step
    assert 1 <= sim.n_halo_builds < 400 / 5


def test_lists_are_rebuilt_every_step_without_verlet():
    sc = scene.load(jobs.path("bouncing_aggregate"), ["bodies.aggregate.spacing=1.25e-4",
                                                      "bodies.aggregate.center=[0,0,0.55e-3]",
                                                      "numerics.verlet=false"])
    sim = Simulation(sc)
    while sim.step < 20:
        sim.advance()
    assert sim.n_halo_builds == 20


def assert_kept_evaluation_gives_fresh_rates(sim):
    """The kept evaluation's work arrays, filled with NaN, give the rates of freshly allocated ones, bit for bit."""
    q, solver = sim._q, sim.solver
    kept = solver.last
    assert kept is not None and kept.serves(solver, q, sim.domain, sim.walls)
    work = ("pressure", "c", "irho", "vol", *sim.pl.stage_arrays)
    assert len(sim.pl.stage_arrays) > 0
    for name in work:  # garbage in every work array: nothing may read it before writing it
        kept.arrays[name].fill(np.nan)
    again = solver.rates(q, sim.domain, sim.walls)
    assert solver.last is kept
    solver.last = None  # a fresh Evaluation
    fresh = solver.rates(q, sim.domain, sim.walls)
    assert solver.last is not kept
    for name in ("dxdt", "dvdt", "drho", "dS", "c", "mu_max", "wall_an"):
        a, b = getattr(again, name), getattr(fresh, name)
        assert (a is None and b is None) or np.array_equal(a, b), name


def test_kept_evaluation_arrays_give_the_same_rates_as_fresh_ones():
    """Between rebuilds the solver reuses one evaluation's work arrays (pressure, sound speed, stage arrays);
    every stage overwrites them first, so the rates equal those of freshly allocated arrays, bit for bit: the
    porous bounce on a wall (mirrors, plastic limiter, correction) and two elastic blocks colliding with every
    pair effect on (viscosity, artificial stress, XSPH, correction; no wall)."""
    sc = scene.load(jobs.path("bouncing_aggregate"), ["bodies.aggregate.spacing=1.25e-4",
                                                      "bodies.aggregate.center=[0,0,0.55e-3]"])
    sim = Simulation(sc)
    while sim.step < 60:  # in contact: the wall terms, the plastic limiter and the correction all act
        sim.advance()
    assert_kept_evaluation_gives_fresh_rates(sim)
    dx = 1e-3  # m
    blocks = [{"name": n, "shape": "box", "material": "el", "spacing": dx, "size": [4 * dx] * 3,
               "center": [c * 2.6 * dx, 0.0, 0.0], "velocity": [-c * 2.0, 0.0, 0.0]} for n, c in (("a", -1), ("b", 1))]
    sim = make_sim(3, blocks, materials={"el": elastic(alpha=1.0, beta=2.0)},
                   effects={"viscosity": "all", "artificial_stress": True, "tensorial_correction": True, "xsph": True})
    assert not sim.walls
    while sim.step < 30:  # the blocks touch from the first step (1.2 dx apart, h = 1.3 dx)
        sim.advance()
    assert sim.n_halo_builds < sim.step  # the step compared reuses a build
    assert_kept_evaluation_gives_fresh_rates(sim)
