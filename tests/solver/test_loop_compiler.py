"""The pair loops compiled with `noalias` (mpisph.solver.loop_compiler): the promise holds, and the results are those of
numba's default pipeline to rounding.

`noalias` tells LLVM that no argument's memory overlaps another's. Where that were false the compiled loop could
read a stale value, so the first test checks the promise on the arrays the solver hands the loops. The second
compares the loops with the same source compiled by numba's default pipeline, which assumes nothing: LLVM fuses
other multiply-adds there (both allowed by the loops' `contract` flag), so the two differ in the last bits, and
only there. A stale read would differ by the size of a term.
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest
from numba import njit

from mpisph.scene import reader as scene_mod
from mpisph.jobs import scene_file
from mpisph.solver.pair_loop import FAST, work_arrays
from mpisph.solver.simulation import Simulation


def _evaluated(job: str, steps: int = 1, overrides=()):
    sim = Simulation(scene_mod.load(scene_file(job), ["output.every_time=0", *overrides]))
    for _ in range(steps):
        sim.advance()
    q = sim.halo()
    sim.evaluate(q)
    return sim


def _loop_arguments(sim):
    """Every array the pair loop is handed: the state tuple, the outputs, the work arrays."""
    ev = sim.solver.last
    outs = [ev.dxdt, ev.dvdt, ev.drho, ev.dS, ev.mu_max, ev.wall_an, sim.solver.counters]
    return list(ev.st) + outs + list(ev.work)


@pytest.mark.parametrize("job", ["default", "porous_collision", "bead_drop_2d_reduced"])
def test_no_two_loop_arguments_overlap(job):
    arrays = [a for a in _loop_arguments(_evaluated(job)) if a.size]
    assert len(arrays) > 15
    overlapping = [(i, j) for (i, a), (j, b) in itertools.combinations(enumerate(arrays), 2)
                   if np.may_share_memory(a, b)]
    assert overlapping == []


def test_an_overlap_would_be_seen():
    """The check above can fail: a view of a field overlaps the field."""
    x = np.zeros((10, 3))
    assert np.may_share_memory(x, x[:5])


@pytest.mark.slow
@pytest.mark.parametrize("contact", [True, False])
def test_noalias_loops_agree_with_the_default_pipeline_to_rounding(contact):
    """The porous bounce's three loops, compiled again with numba's default pipeline (which assumes every array
    may overlap every other), agree with the noalias loops the solver uses to 1e-13 of each output's largest
    value: one rounding (1.1e-16) per fused multiply-add, over ~100 neighbours, is below 1e-13. With the contact
    effect (its pair gate decides the wall pairs) and without it (the wall's own one-sided push)."""
    sim = _evaluated("default", steps=150, overrides=[f"effects.contact={str(contact).lower()}"])  # in contact
    assert sim.walls.wall_of is not None
    s, ev = sim.solver, sim.solver.last
    p, n = ev.p, ev.p.n_local
    plain_rates = njit(fastmath=FAST, _nrt=False)(s.pair_loop.py_func)
    plain_prepare = njit(_nrt=False)(s.prepare.py_func)
    plain_strain = njit(_nrt=False)(s.strain_loop.py_func)
    boundary = np.zeros(0, dtype=np.int8)

    def run(rates, prepare, strain):
        prepare(len(p), ev.st)
        out = [np.empty_like(a) for a in (ev.dxdt, ev.dvdt, ev.drho, ev.dS, ev.mu_max, ev.wall_an)]
        rates(n, ev.st, boundary, *out, np.zeros(1, dtype=np.int64), work_arrays(s.opts, len(p)))
        kin = [np.empty_like(ev.drho), np.empty_like(ev.dS)]
        strain(n, ev.st, out[5], *kin, np.zeros(1, dtype=np.int64), work_arrays(s.opts, len(p)))
        return out + kin + [ev.st[i].copy() for i in range(len(ev.st))]

    fast = run(s.pair_loop, s.prepare, s.strain_loop)
    plain = run(plain_rates, plain_prepare, plain_strain)
    assert int(s.nb[0][-1]) > 10 * n  # real neighbour lists
    if contact:  # the aggregate's particles have mirror neighbours: the gate's wall pairs are in the loop
        assert len(p) > n and np.count_nonzero(sim.walls.wall_of >= 0) > 0
    else:
        assert np.count_nonzero(fast[5]) > 0  # the wall pushes
    for a, b in zip(fast, plain):
        finite = np.abs(b[np.isfinite(b)])
        np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-13 * finite.max(initial=0.0))  # infs (table) equal
