"""`python -m mpisph bench solver`: a 3D elastic block (linear EOS, solid stress; cubic lattice, h/dx 1.3, about
80 neighbours inside).

Directed neighbour pairs per second of the compiled pair loop (inside the steps, and replayed alone on the
captured arguments), particle-steps per second of whole steps, time per step split by stage, peak memory per
particle, and two reference loops over the same neighbour lists: `gather` (sum m_j, the cost of the irregular
reads alone) and `minimal_pair` (sum m_j grad W_ij . v_ij, the ceiling of a pair loop on this machine).
"""
from __future__ import annotations

import functools
import math
import resource
import statistics
import time
import tracemalloc

import numpy as np
from numba import njit

from ...physics.kernels import dw_dr
from ...solver.pipeline import CORE_STAGE_ARRAYS
from .clock import StageClock, repeat, timed_steps
from .scenes import block_scene


def held_bytes(sim) -> dict:
    """Bytes a run holds between steps (by part): the particle rows (the kept build with its ghosts and wall mirrors,
    or the owned rows), the positions at the last build, the neighbour lists and the kept evaluation's work
    arrays (`mpisph.solver.local_solver.Evaluation`: its stage arrays and the pair loops' per-row sums)."""
    q = sim._q if sim._q is not None else sim.p
    rows = sum(a.nbytes for a in q.arrays.values())
    if sim._x_build is not None:
        rows += sim._x_build.nbytes
    lists = sum(a.nbytes for a in sim.solver.nb) if sim.solver.nb is not None else 0
    ev = sim.solver.last
    work = 0 if ev is None else sum(ev.arrays[k].nbytes for k in (*CORE_STAGE_ARRAYS, *sim.pl.stage_arrays))
    work += 0 if ev is None else sum(a.nbytes for a in ev.work)  # the pair loops' per-row sums
    return {"particle_rows": rows, "neighbour_lists": lists, "evaluation_work_arrays": work}


# ---- reference pair loops (the machine's ceiling for a loop over the same CSR lists) --------------------------
@functools.lru_cache(maxsize=None)
def make_reference_loops(dim: int, kind: int):
    """(gather, minimal_pair) compiled for one dimension and kernel (constants unrolled like the pair loop)."""
    DIM = dim
    KIND = kind

    @njit(cache=True)
    def gather(n, offsets, index, m, out):
        """out_i = sum_j m_j: only the irregular reads of the neighbour loop."""
        for i in range(n):
            s = 0.0
            for k in range(offsets[i], offsets[i + 1]):
                s += m[index[k]]
            out[i] = s

    @njit(cache=True)
    def minimal_pair(n, offsets, index, x, v, m, h, out):
        """out_i = sum_j m_j grad_i W_ij . v_ij (1/s): distance, kernel gradient and one dot product per pair."""
        for i in range(n):
            s = 0.0
            for k in range(offsets[i], offsets[i + 1]):
                j = index[k]
                r2 = 0.0
                for a in range(DIM):
                    r2 += (x[i, a] - x[j, a]) ** 2
                r = math.sqrt(r2)
                if r == 0.0:
                    continue
                f = dw_dr(r, 0.5 * (h[i] + h[j]), DIM, KIND) / r
                dot = 0.0
                for a in range(DIM):
                    dot += (v[i, a] - v[j, a]) * (x[i, a] - x[j, a])
                s += m[j] * f * dot
            out[i] = s

    return gather, minimal_pair


def bench_solver(n: int = 30000, steps: int = 40, repeats: int = 5, integrator: str = "predictor_corrector",
                 quiet: bool = False) -> dict:
    from ...solver.simulation import Simulation
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    n_req = n
    sc = block_scene(n, integrator)
    t0 = time.perf_counter()
    sim = Simulation(sc)
    setup = time.perf_counter() - t0
    n = sim.p.n_local
    opts = sim.pl.options
    clock = StageClock(sim.solver)
    say(f"bench solver: {n} particles, 3D elastic block, h/dx 1.3, {integrator}, effects {', '.join(sim.pl.stages)}")
    t0 = time.perf_counter()
    sim.run(t_end=math.inf, max_steps=sim.step + 1)  # warm-up: loads (or compiles) every compiled loop of the step
    gather, minimal = make_reference_loops(opts.dim, opts.kernel)
    tiny = np.zeros(2, dtype=np.int64)
    gather(1, tiny, tiny, np.zeros(1), np.zeros(1))
    minimal(1, tiny, tiny, np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1), np.ones(1), np.zeros(1))
    warm = time.perf_counter() - t0
    say(f"  setup {setup:.2f} s, warm-up step {warm:.2f} s (includes numba cache load / compile)")

    r = timed_steps(sim, clock, steps)
    wall_step, cpu_step = r["wall_s"] / steps, r["cpu_s"] / steps

    # the pair loop alone, replayed on the arguments of its last call
    kargs = clock.last_loop_args
    raw_loop = sim.solver.pair_loop.original
    k_pairs = clock.loop_pairs(kargs)
    kw, kc = repeat(lambda: raw_loop(*kargs), repeats)
    # the reference loops and the neighbour search on precomputed lists of the current state
    p = sim.p
    search = sim.solver.neighbours.original
    offsets, index = search(p)[:2]  # the full lists (the half lists follow)
    nq = p.n_local
    out = np.empty(nq)
    ref_pairs = int(offsets[-1])
    gw, gc = repeat(lambda: gather(nq, offsets, index, p.m, out), repeats)
    mw, mc = repeat(lambda: minimal(nq, offsets, index, p.x, p.v, p.m, p.h, out), repeats)
    nw, nc = repeat(lambda: search(p), max(1, repeats // 2))

    # memory: what the run holds between steps (`held_bytes`) + everything numpy/numba allocates during one step
    # (numba's runtime allocates through Python's raw allocator, so tracemalloc sees the neighbour lists too)
    arrays_bytes = sum(a.nbytes for a in sim.p.arrays.values())
    held = held_bytes(sim)
    tracemalloc.start()
    sim.run(t_end=math.inf, max_steps=sim.step + 1)
    _, step_peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    tracemalloc.start()
    nb = search(sim.p)
    nb_held, nb_peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    del nb
    maxrss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: KiB

    res = {
        "particles": n,
        "pairs_per_particle": r["pairs"] / max(r["loop_calls"], 1) / n,
        # per core = per CPU-second of this (single-threaded) process; wall figures suffer from other load
        "fused_rates_pairs_per_cpu_s": k_pairs / min(kc),
        "fused_rates_pairs_per_s": k_pairs / min(kw),
        "fused_rates_pairs_per_s_median": k_pairs / statistics.median(kw),
        "fused_rates_pairs_per_cpu_s_in_steps": r["pairs"] / r["stages_cpu_s"]["fused_rates"],
        "fused_rates_pairs_per_s_in_steps": r["pairs"] / r["stages_s"]["fused_rates"],
        "fused_rates_ns_per_pair_cpu": 1e9 * min(kc) / k_pairs,
        "reference_minimal_pair_pairs_per_cpu_s": ref_pairs / min(mc),
        "reference_minimal_pair_pairs_per_s": ref_pairs / min(mw),
        "reference_gather_pairs_per_cpu_s": ref_pairs / min(gc),
        "reference_gather_pairs_per_s": ref_pairs / min(gw),
        "neighbour_search_pairs_per_cpu_s": ref_pairs / min(nc),
        "neighbour_search_pairs_per_s": ref_pairs / min(nw),
        "particle_steps_per_s": n / wall_step,
        "particle_steps_per_cpu_s": n / cpu_step,
        "step_s": wall_step,
        "step_cpu_s": cpu_step,
        "step_cpu_median_s": r["step_cpu_median_s"],
        "cpu_share": r["cpu_s"] / r["wall_s"],
        "rates_evaluations_per_step": r["loop_calls"] / steps,
        "neighbour_rebuilds_in_timed_steps": r["neighbour_rebuilds"],
        "stages_s_per_step": {k: v / steps for k, v in r["stages_s"].items()},
        "stages_cpu_s_per_step": {k: v / steps for k, v in r["stages_cpu_s"].items()},
        "stages_cpu_fraction": {k: v / r["cpu_s"] for k, v in r["stages_cpu_s"].items()},
        "memory_bytes_per_particle": (sum(held.values()) + step_peak) / n,
        "memory_held_bytes_per_particle": {k: v / n for k, v in held.items()},
        "memory_particle_arrays_bytes_per_particle": arrays_bytes / n,
        "memory_step_peak_traced_bytes_per_particle": step_peak / n,
        "memory_neighbour_lists_bytes_per_particle": nb_held / n,
        "memory_neighbour_search_peak_bytes_per_particle": nb_peak / n,
        "ru_maxrss_bytes": float(maxrss),
        "ru_maxrss_bytes_per_particle": maxrss / n,
        "setup_s": setup,
        "warmup_step_s": warm,
    }
    res["fused_over_minimal_pair"] = res["fused_rates_pairs_per_cpu_s"] / res["reference_minimal_pair_pairs_per_cpu_s"]
    targets = {"fused_rates_pairs_per_cpu_s": 2.0e7, "memory_bytes_per_particle": 2000.0}
    if not quiet:
        _print_solver(res, targets)
    return {"config": {"n_requested": n_req, "steps": steps, "repeats": repeats, "integrator": integrator,
                       "h_over_dx": 1.3, "lattice": "cubic", "dim": 3, "stages": list(sim.pl.stages)},
            "targets": targets, "results": res}


def _print_solver(r: dict, targets: dict) -> None:
    ok = lambda good: "meets target" if good else "BELOW target"  # noqa: E731
    t_pair = targets["fused_rates_pairs_per_cpu_s"]
    t_mem = targets["memory_bytes_per_particle"]
    print(f"  {r['pairs_per_particle']:.1f} directed pairs per particle; this process got {100 * r['cpu_share']:.0f} % "
          f"of a core during the steps (wall figures below 100 % include other load)")
    print(f"  fused rates loop alone: {r['fused_rates_pairs_per_cpu_s']:.3e} pairs per CPU-s "
          f"({r['fused_rates_ns_per_pair_cpu']:.1f} ns/pair; wall {r['fused_rates_pairs_per_s']:.3e} pairs/s)  "
          f"[{ok(r['fused_rates_pairs_per_cpu_s'] >= t_pair)}: {t_pair:.0e} per core]")
    print(f"  fused rates loop inside steps: {r['fused_rates_pairs_per_cpu_s_in_steps']:.3e} pairs per CPU-s "
          f"(wall {r['fused_rates_pairs_per_s_in_steps']:.3e})")
    print(f"  reference loops: minimal pair {r['reference_minimal_pair_pairs_per_cpu_s']:.3e}, gather "
          f"{r['reference_gather_pairs_per_cpu_s']:.3e} pairs per CPU-s; fused / minimal = "
          f"{r['fused_over_minimal_pair']:.2f}")
    print(f"  neighbour search: {r['neighbour_search_pairs_per_cpu_s']:.3e} pairs per CPU-s")
    print(f"  whole steps: {r['particle_steps_per_cpu_s']:.3e} particle-steps per CPU-s, "
          f"{r['particle_steps_per_s']:.3e} per wall-s ({r['step_cpu_s'] * 1e3:.1f} ms CPU, {r['step_s'] * 1e3:.1f} ms "
          f"wall per step, {r['rates_evaluations_per_step']:.0f} rate evaluations/step, "
          f"{r['neighbour_rebuilds_in_timed_steps']} neighbour-list rebuilds in the timed steps)")
    print(f"    {'stage':<17} {'CPU ms/step':>11} {'share':>7} {'wall ms/step':>13}")
    for k, v in r["stages_cpu_s_per_step"].items():
        print(f"    {k:<17} {v * 1e3:11.2f} {100 * r['stages_cpu_fraction'][k]:6.1f}% "
              f"{r['stages_s_per_step'][k] * 1e3:13.2f}")
    print(f"  memory: {r['memory_bytes_per_particle']:.0f} B/particle [{ok(r['memory_bytes_per_particle'] < t_mem)}: "
          f"< {t_mem:.0f}] = held (" + ", ".join(f"{k} {v:.0f}" for k, v in r["memory_held_bytes_per_particle"].items())
          + f") + step peak {r['memory_step_peak_traced_bytes_per_particle']:.0f} (a fresh search: lists "
          f"{r['memory_neighbour_lists_bytes_per_particle']:.0f}, peak "
          f"{r['memory_neighbour_search_peak_bytes_per_particle']:.0f}); "
          f"ru_maxrss {r['ru_maxrss_bytes'] / 2**20:.0f} MiB (interpreter, numba and LLVM included)")
