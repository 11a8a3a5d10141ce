"""Verlet lists (mpisph.simulation): the halo, the wall mirrors and the padded neighbour lists live for many
steps, and every pair closer than 2 h_ij is in the lists at every evaluation (both stages of every step)."""
import numpy as np
import pytest

from mpisph import jobs, scene
from mpisph.kernels import SUPPORT
from mpisph.simulation import Simulation


def pairs_within(x, h, i):
    """Rows j (any row, ghosts and mirrors included) with |x_i - x_j| < 2 h_ij, by brute force."""
    d = np.sqrt(np.einsum("ij,ij->i", x - x[i], x - x[i]))
    return np.flatnonzero(d < SUPPORT * 0.5 * (h + h[i]))


@pytest.mark.parametrize("integrator", ["predictor_corrector", "leapfrog"])
def test_lists_hold_every_pair_and_live_for_many_steps(integrator):
    sc = scene.load(jobs.path("bouncing_aggregate"), ["bodies.aggregate.spacing=1.25e-4",
                                                      "bodies.aggregate.center=[0,0,0.55e-3]",
                                                      f"numerics.integrator={integrator!r}"])
    sim = Simulation(sc)
    evaluate = sim.evaluate
    checked = {"n": 0, "missing": 0}

    def checked_evaluate(q):
        off, idx = sim.solver.nb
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


def test_kept_evaluation_arrays_give_the_same_rates_as_fresh_ones():
    """Between rebuilds the solver reuses one evaluation's work arrays (pressure, sound speed, stage arrays);
    every stage overwrites them first, so the rates equal those of freshly allocated arrays, bit for bit."""
    sc = scene.load(jobs.path("bouncing_aggregate"), ["bodies.aggregate.spacing=1.25e-4",
                                                      "bodies.aggregate.center=[0,0,0.55e-3]"])
    sim = Simulation(sc)
    while sim.step < 60:  # in contact: the wall terms, the plastic limiter and the correction all act
        sim.advance()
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
        assert np.array_equal(getattr(again, name), getattr(fresh, name)), name
