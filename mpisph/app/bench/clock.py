"""The stage clock of the benchmarks: timing wrappers on one LocalSolver's pieces.

`StageClock` wraps the solver's neighbour search and compiled loops (its attributes `neighbours`, `prepare`,
`pair_loop`, `strain_loop`, `rates`) with timers, and reads the effects' stages from the solver's own stage clock;
`timed_steps` advances a Simulation and splits its wall and CPU time into the stages of `STAGES`.
"""
from __future__ import annotations

import math
import statistics
import time

import numpy as np

STAGES = ("neighbours", "prepare", "contact_alpha", "fused_rates", "strain_rates", "rates_other", "halo",
          "commit", "integrator_other")


class StageClock:
    """Wraps the solver's neighbour search and compiled loops (instance attributes) with timers.

    `t[name]` accumulates seconds, `calls[name]` counts calls, `pairs` the directed pairs the pair loop
    visited, `last_loop_args` the arguments of its last call (to replay the loop alone).
    """

    PIECES = {"neighbours": "neighbours", "prepare": "prepare", "pair_loop": "fused_rates",
              "strain_loop": "strain_rates", "rates": "rates_call"}
    #: the effects' own stages before the pairs, timed by the solver itself (`LocalSolver.stage_seconds`)
    EFFECT_STAGES = "contact_alpha"

    def __init__(self, solver):
        self.solver = solver
        self.t = dict.fromkeys(list(self.PIECES.values()) + [self.EFFECT_STAGES], 0.0)
        self.cpu = dict.fromkeys(self.t, 0.0)
        self.calls = dict.fromkeys(self.t, 0)
        self.pairs = 0
        self.last_loop_args = None
        if not hasattr(solver, "pair_loop"):
            raise RuntimeError("bench: LocalSolver has no attribute 'pair_loop' (the compiled pair loop)")
        for attr, name in self.PIECES.items():
            if hasattr(solver, attr):
                setattr(solver, attr, self._timed(getattr(solver, attr), name, attr == "pair_loop"))
        solver.clock_cpu = True
        self._effect_stages = [st.name for st in solver.stages if type(st).__name__ == "EffectStage"]

    def _timed(self, fn, name: str, is_loop: bool):
        def timed(*args, **kwargs):
            t0, c0 = time.perf_counter(), time.thread_time()
            out = fn(*args, **kwargs)
            self.t[name] += time.perf_counter() - t0
            self.cpu[name] += time.thread_time() - c0
            self.calls[name] += 1
            if is_loop:
                self.pairs += self.loop_pairs(args)
                self.last_loop_args = args
            return out
        timed.original = fn
        return timed

    def loop_pairs(self, args) -> int:
        """Directed pairs of one pair-loop call: offsets[-1] of its CSR lists (argument 1, else solver.nb)."""
        offs = args[1] if len(args) > 1 and isinstance(args[1], np.ndarray) and args[1].dtype == np.int64 else None
        if offs is None:
            offs = self.solver.nb[0]
        return int(offs[-1])

    def snapshot(self) -> dict:
        self.t[self.EFFECT_STAGES] = sum(self.solver.stage_seconds[k] for k in self._effect_stages)
        self.cpu[self.EFFECT_STAGES] = sum(self.solver.stage_cpu_seconds[k] for k in self._effect_stages)
        return {"t": dict(self.t), "cpu": dict(self.cpu), "calls": dict(self.calls), "pairs": self.pairs}


def timed_steps(sim, clock: StageClock, steps: int) -> dict:
    """Advance `steps` steps; wall and CPU seconds, stage seconds per step, pairs and particle count."""
    before = clock.snapshot()
    sim_t0 = dict(sim.timings)
    n_pairs0 = sim.n_pairs
    builds0 = sim.n_halo_builds
    n = sim.p.n_local
    walls, cpus = [], []
    last = [time.perf_counter(), time.process_time()]

    def tick(s):  # after each step: its wall and CPU seconds
        w, c = time.perf_counter(), time.process_time()
        walls.append(w - last[0])
        cpus.append(c - last[1])
        last[:] = time.perf_counter(), time.process_time()

    last[:] = time.perf_counter(), time.process_time()
    sim.run(t_end=math.inf, max_steps=sim.step + steps, callback=tick)
    wall, cpu = sum(walls), sum(cpus)
    after = clock.snapshot()
    d = {k: after["t"][k] - before["t"][k] for k in after["t"]}
    dc = {k: after["cpu"][k] - before["cpu"][k] for k in after["cpu"]}
    st = _split(d, wall, sim.timings["halo"] - sim_t0["halo"], sim.timings["commit"] - sim_t0["commit"])
    # CPU split: halo and commit are cheap Python/numpy on one rank, their wall time stands in for CPU time
    st_cpu = _split(dc, cpu, st["halo"], st["commit"])
    return {"wall_s": wall, "cpu_s": cpu, "steps": steps, "n": n, "stages_s": st, "stages_cpu_s": st_cpu,
            "step_cpu_median_s": statistics.median(cpus), "step_wall_median_s": statistics.median(walls),
            "loop_calls": clock.calls["fused_rates"] - before["calls"]["fused_rates"],
            "pairs": clock.pairs - before["pairs"], "sim_pairs": sim.n_pairs - n_pairs0,
            "neighbour_rebuilds": sim.n_halo_builds - builds0}


def _split(d: dict, total: float, halo: float, commit: float) -> dict:
    """Stage seconds from the clock's pieces; whatever the pieces do not cover is integrator_other."""
    st = {"neighbours": d["neighbours"], "prepare": d["prepare"], "contact_alpha": d["contact_alpha"],
          "fused_rates": d["fused_rates"], "strain_rates": d["strain_rates"],
          "rates_other": max(d["rates_call"] - d["neighbours"] - d["prepare"] - d["contact_alpha"]
                             - d["fused_rates"], 0.0),
          # the step's neighbour search runs inside the halo build (Simulation.halo): counted once, as neighbours
          "halo": max(halo - d["neighbours"], 0.0), "commit": commit}
    st["integrator_other"] = max(total - sum(st.values()), 0.0)
    return st


def repeat(fn, repeats: int) -> tuple[list[float], list[float]]:
    """Wall and CPU (thread) seconds of `repeats` calls of fn()."""
    ws, cs = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.thread_time()
        fn()
        ws.append(time.perf_counter() - t0)
        cs.append(time.thread_time() - c0)
    return ws, cs
