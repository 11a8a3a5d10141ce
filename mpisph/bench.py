"""Benchmarks: `python -m mpisph bench [solver|effects|integrators|all] [options]`.

Each benchmark prints its figures and merges them, under its own name, into a JSON file (default
runs/bench/bench.json, `--out FILE` or `--out DIR/`). They measure; they never gate anything (CI and tests do not
compare timings). One rank, one numba thread, after a warm-up step (warm cache). Headline figures use the CPU
time of this process (`time.thread_time` around kernels, `time.process_time` around steps): on a shared machine
the wall clock also counts the time other processes held the core. Wall-clock figures are recorded beside them.

- solver: a 3D elastic block (linear EOS, solid stress; cubic lattice, h/dx 1.3, about 80 neighbours inside).
  Directed neighbour pairs per second of the fused `rates` kernel (inside the steps, and replayed alone on the
  captured arguments), particle-steps per second of whole steps, time per step split by stage, peak memory per
  particle, and two reference loops over the same neighbour lists: `gather` (sum m_j, the cost of the irregular
  reads alone) and `minimal_pair` (sum m_j grad W_ij . v_ij, the ceiling of a pair loop on this machine).
- effects: cost per particle-step of the effects switched on one after the other (or, with --isolated, each on
  top of the porous baseline) on two porous spheres, and the same scene with every other effect `false` versus
  absent: both resolve to the same compiled `Options`, hence the same kernel and the same cost.
- integrators: predictor_corrector vs leapfrog on an elastic collision of two spheres: cost per step and per
  simulated second, and accuracy: the relative error of the total energy (kinetic + elastic, below) after a
  fixed simulated time at Courant C and C/2, the energy difference between the C and C/2 runs over time (the
  time-step part of the error; the rest is spatial), and the distance between the C and the C/2 end states.

Elastic energy of a linear-EOS solid (p = K0 (rho/rho0 - 1), S = 2 mu dev(eps)), in J:
    E_el = sum_i m_i (K0/rho0) (ln(rho_i/rho0) + rho0/rho_i - 1)  +  sum_i (m_i/rho_i) S_i:S_i / (4 mu)
(the first term is the integral of p/rho^2 drho; leapfrog's rho and S lead its x and v by half a step, so its
total is time-centred, see `EnergyLog`).
"""
from __future__ import annotations

import argparse
import functools
import json
import math
import os
import platform
import resource
import statistics
import subprocess
import time
import tracemalloc
from pathlib import Path

import numpy as np
from numba import njit

from . import materials as M
from .kernels import dw_dr
from .rates import SOURCE_KEY

DEFAULT_OUT = Path("runs/bench/bench.json")
STAGES = ("neighbours", "prepare", "contact_alpha", "fused_rates", "strain_rates", "rates_other", "halo",
          "commit", "integrator_other")


# ---- reference pair loops (the machine's ceiling for a loop over the same CSR lists) --------------------------
@functools.lru_cache(maxsize=None)
def make_reference_loops(dim: int, kind: int):
    """(gather, minimal_pair) compiled for one dimension and kernel (constants unrolled like `rates`)."""
    DIM = dim
    KIND = kind
    SRC = SOURCE_KEY  # closure constant: recompiles when kernels.py (dw_dr) changes, as in mpisph.rates

    @njit(cache=True)
    def gather(n, offsets, index, m, out):
        """out_i = sum_j m_j: only the irregular reads of the neighbour loop."""
        if SRC < 0:
            return
        for i in range(n):
            s = 0.0
            for k in range(offsets[i], offsets[i + 1]):
                s += m[index[k]]
            out[i] = s

    @njit(cache=True)
    def minimal_pair(n, offsets, index, x, v, m, h, out):
        """out_i = sum_j m_j grad_i W_ij . v_ij (1/s): distance, kernel gradient and one dot product per pair."""
        if SRC < 0:
            return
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


# ---- stage clock: timing wrappers on one LocalSolver's pieces (the solver files stay untouched) ---------------
class StageClock:
    """Wraps the solver's neighbour search and kernels (instance attributes) with timers.

    `t[name]` accumulates seconds, `calls[name]` counts calls, `pairs` the directed pairs the fused kernel
    visited, `last_kernel_args` the arguments of its last call (to replay the kernel alone).
    """

    PIECES = {"neighbours": "neighbours", "prepare": "prepare", "contact_alpha": "contact_alpha",
              "kernel": "fused_rates", "strain_kernel": "strain_rates", "rates": "rates_call"}

    def __init__(self, solver):
        self.solver = solver
        self.t = dict.fromkeys(list(self.PIECES.values()), 0.0)
        self.cpu = dict.fromkeys(self.t, 0.0)
        self.calls = dict.fromkeys(self.t, 0)
        self.pairs = 0
        self.last_kernel_args = None
        if not hasattr(solver, "kernel"):
            raise RuntimeError("bench: LocalSolver has no attribute 'kernel' (the fused rates kernel)")
        for attr, name in self.PIECES.items():
            if hasattr(solver, attr):
                setattr(solver, attr, self._timed(getattr(solver, attr), name, attr == "kernel"))

    def _timed(self, fn, name: str, is_kernel: bool):
        def timed(*args, **kwargs):
            t0, c0 = time.perf_counter(), time.thread_time()
            out = fn(*args, **kwargs)
            self.t[name] += time.perf_counter() - t0
            self.cpu[name] += time.thread_time() - c0
            self.calls[name] += 1
            if is_kernel:
                self.pairs += self.kernel_pairs(args)
                self.last_kernel_args = args
            return out
        timed.original = fn
        return timed

    def kernel_pairs(self, args) -> int:
        """Directed pairs of one kernel call: offsets[-1] of its CSR lists (argument 1, else solver.nb)."""
        offs = args[1] if len(args) > 1 and isinstance(args[1], np.ndarray) and args[1].dtype == np.int64 else None
        if offs is None:
            offs = self.solver.nb[0]
        return int(offs[-1])

    def snapshot(self) -> dict:
        return {"t": dict(self.t), "cpu": dict(self.cpu), "calls": dict(self.calls), "pairs": self.pairs}


def timed_steps(sim, clock: StageClock, steps: int) -> dict:
    """Advance `steps` steps; wall and CPU seconds, stage seconds per step, pairs and particle count."""
    before = clock.snapshot()
    sim_t0 = dict(sim.timings)
    n_pairs0 = sim.n_pairs
    n = sim.p.n_local
    walls, cpus = [], []
    for _ in range(steps):
        w0, c0 = time.perf_counter(), time.process_time()
        sim.advance()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    wall, cpu = sum(walls), sum(cpus)
    d = {k: clock.t[k] - before["t"][k] for k in clock.t}
    dc = {k: clock.cpu[k] - before["cpu"][k] for k in clock.cpu}
    st = _split(d, wall, sim.timings["halo"] - sim_t0["halo"], sim.timings["commit"] - sim_t0["commit"])
    # CPU split: halo and commit are cheap Python/numpy on one rank, their wall time stands in for CPU time
    st_cpu = _split(dc, cpu, st["halo"], st["commit"])
    return {"wall_s": wall, "cpu_s": cpu, "steps": steps, "n": n, "stages_s": st, "stages_cpu_s": st_cpu,
            "step_cpu_median_s": statistics.median(cpus), "step_wall_median_s": statistics.median(walls),
            "kernel_calls": clock.calls["fused_rates"] - before["calls"]["fused_rates"],
            "pairs": clock.pairs - before["pairs"], "sim_pairs": sim.n_pairs - n_pairs0}


def _split(d: dict, total: float, halo: float, commit: float) -> dict:
    """Stage seconds from the clock's pieces; whatever the pieces do not cover is integrator_other."""
    st = {"neighbours": d["neighbours"], "prepare": d["prepare"], "contact_alpha": d["contact_alpha"],
          "fused_rates": d["fused_rates"], "strain_rates": d["strain_rates"],
          "rates_other": max(d["rates_call"] - d["neighbours"] - d["prepare"] - d["contact_alpha"]
                             - d["fused_rates"], 0.0),
          "halo": halo, "commit": commit}
    st["integrator_other"] = max(total - sum(st.values()), 0.0)
    return st


def _repeat(fn, repeats: int) -> tuple[list[float], list[float]]:
    """Wall and CPU (thread) seconds of `repeats` calls of fn()."""
    ws, cs = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.thread_time()
        fn()
        ws.append(time.perf_counter() - t0)
        cs.append(time.thread_time() - c0)
    return ws, cs


# ---- scenes ----------------------------------------------------------------------------------------------------
def block_scene(n: int, integrator: str = "predictor_corrector") -> dict:
    """A cube of about `n` particles (odd lattice side) of a linear elastic solid, slightly rotating."""
    from . import scene as scene_mod
    side = max(3, 2 * round((n ** (1 / 3) - 1) / 2) + 1)
    dx = 1.0e-3
    raw = {"scene": {"name": "bench_solver", "dim": 3, "t_end": 1.0},
           "numerics": {"h_over_dx": 1.3, "integrator": integrator},
           "effects": {"solid_stress": True},
           "materials": {"block": {"eos": "linear", "rho0": 1000.0, "K0": 1.0e6, "mu": 5.0e5}},
           "bodies": [{"name": "block", "shape": "box", "material": "block", "size": [(side - 1) * dx] * 3,
                       "spacing": dx, "velocity": [0.1, 0.0, 0.0], "angular_velocity": [0.0, 0.0, 10.0]}]}
    return scene_mod.resolve(raw)


def two_spheres(n: int, material: dict, effects: dict, name: str, speed: float, dx: float,
                numerics: dict | None = None, t_end: float = 1.0, surface_gap: float = 1.0) -> dict:
    """Two equal spheres of about n/2 particles each along x, approaching at +-speed (m/s), their facing
    surface particles `surface_gap` lattice spacings apart (below 2 h/dx = 2.6 they interact from the start)."""
    from . import scene as scene_mod
    radius = dx * max(2.0, (3 * n / 2 / (4 * math.pi)) ** (1 / 3))
    gap = (math.floor(radius / dx + 1e-9) + 0.5 * surface_gap) * dx  # centre offset from the origin
    raw = {"scene": {"name": name, "dim": 3, "t_end": t_end},
           "numerics": {"h_over_dx": 1.3, **(numerics or {})},
           "effects": effects,
           "materials": {"mat": material},
           "bodies": [{"name": "a", "shape": "sphere", "material": "mat", "radius": radius, "spacing": dx,
                       "center": [-gap, 0.0, 0.0], "velocity": [speed, 0.0, 0.0]},
                      {"name": "b", "shape": "sphere", "material": "mat", "radius": radius, "spacing": dx,
                       "center": [gap, 0.0, 0.0], "velocity": [-speed, 0.0, 0.0]}]}
    return scene_mod.resolve(raw)


# ---- bench solver ----------------------------------------------------------------------------------------------
def bench_solver(n: int = 30000, steps: int = 5, repeats: int = 5, integrator: str = "predictor_corrector",
                 quiet: bool = False) -> dict:
    from .simulation import Simulation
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
    sim.advance()  # warm-up: loads (or compiles) every kernel of the step
    gather, minimal = make_reference_loops(opts.dim, opts.kernel)
    tiny = np.zeros(2, dtype=np.int64)
    gather(1, tiny, tiny, np.zeros(1), np.zeros(1))
    minimal(1, tiny, tiny, np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1), np.ones(1), np.zeros(1))
    warm = time.perf_counter() - t0
    say(f"  setup {setup:.2f} s, warm-up step {warm:.2f} s (includes numba cache load / compile)")

    r = timed_steps(sim, clock, steps)
    wall_step, cpu_step = r["wall_s"] / steps, r["cpu_s"] / steps

    # the fused kernel alone, replayed on the arguments of its last call
    kargs = clock.last_kernel_args
    raw_kernel = sim.solver.kernel.original
    k_pairs = clock.kernel_pairs(kargs)
    kw, kc = _repeat(lambda: raw_kernel(*kargs), repeats)
    # the reference loops and the neighbour search on precomputed lists of the current state
    p = sim.p
    search = sim.solver.neighbours.original
    offsets, index = search(p)
    nq = p.n_local
    out = np.empty(nq)
    ref_pairs = int(offsets[-1])
    gw, gc = _repeat(lambda: gather(nq, offsets, index, p.m, out), repeats)
    mw, mc = _repeat(lambda: minimal(nq, offsets, index, p.x, p.v, p.m, p.h, out), repeats)
    nw, nc = _repeat(lambda: search(p), max(1, repeats // 2))

    # memory: particle arrays held between steps + everything numpy/numba allocates during one step
    # (numba's runtime allocates through Python's raw allocator, so tracemalloc sees the neighbour lists too)
    arrays_bytes = sum(a.nbytes for a in sim.p.arrays.values())
    tracemalloc.start()
    sim.advance()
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
        "pairs_per_particle": r["pairs"] / max(r["kernel_calls"], 1) / n,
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
        "rates_evaluations_per_step": r["kernel_calls"] / steps,
        "stages_s_per_step": {k: v / steps for k, v in r["stages_s"].items()},
        "stages_cpu_s_per_step": {k: v / steps for k, v in r["stages_cpu_s"].items()},
        "stages_cpu_fraction": {k: v / r["cpu_s"] for k, v in r["stages_cpu_s"].items()},
        "memory_bytes_per_particle": (arrays_bytes + step_peak) / n,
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
          f"wall per step, {r['rates_evaluations_per_step']:.0f} rate evaluations/step)")
    print(f"    {'stage':<17} {'CPU ms/step':>11} {'share':>7} {'wall ms/step':>13}")
    for k, v in r["stages_cpu_s_per_step"].items():
        print(f"    {k:<17} {v * 1e3:11.2f} {100 * r['stages_cpu_fraction'][k]:6.1f}% "
              f"{r['stages_s_per_step'][k] * 1e3:13.2f}")
    print(f"  memory: {r['memory_bytes_per_particle']:.0f} B/particle [{ok(r['memory_bytes_per_particle'] < t_mem)}: "
          f"< {t_mem:.0f}] = arrays {r['memory_particle_arrays_bytes_per_particle']:.0f} + step peak "
          f"{r['memory_step_peak_traced_bytes_per_particle']:.0f} (neighbour lists held: "
          f"{r['memory_neighbour_lists_bytes_per_particle']:.0f}, search peak "
          f"{r['memory_neighbour_search_peak_bytes_per_particle']:.0f}); "
          f"ru_maxrss {r['ru_maxrss_bytes'] / 2**20:.0f} MiB (interpreter, numba and LLVM included)")


# ---- bench effects ---------------------------------------------------------------------------------------------
LINEAR_DUST = {"eos": "linear", "rho0": 300.0, "K0": 3.0e5, "mu": 1.5e5}  # the Sirono dust's initial stiffness
SIRONO_DUST = {"eos": "sirono"}  # material defaults: RBD dust, phi0 0.15, rho 300 kg/m^3
#: (label, effects added, material keys added) applied one after the other
EFFECT_STEPS = (
    ("baseline: solid stress, linear EOS", {"solid_stress": True}, {}),
    ("+ porosity (Sirono)", {"porosity": True}, {}),
    ("+ plasticity", {"plasticity": True}, {}),
    ("+ tensorial correction", {"tensorial_correction": True}, {}),
    ("+ viscosity (all, alpha 1, beta 2)", {"viscosity": "all"}, {"alpha": 1.0, "beta": 2.0}),
    ("+ artificial stress", {"artificial_stress": True}, {}),
    ("+ xsph", {"xsph": True}, {}),
    ("+ gravity", {"gravity": True}, {}),
)


def _effect_scenes(isolated: bool):
    """[(label, effects, material)]: cumulative, or each effect on top of the porous baseline."""
    rows = []
    eff, extra = {}, {}
    for i, (label, add, mat_add) in enumerate(EFFECT_STEPS):
        if isolated and i >= 2:
            eff_i, mat_i = {**EFFECT_STEPS[0][1], **EFFECT_STEPS[1][1], **add}, dict(mat_add)
        else:
            eff, extra = {**eff, **add}, {**extra, **mat_add}
            eff_i, mat_i = dict(eff), dict(extra)
        base = SIRONO_DUST if eff_i.get("porosity") else LINEAR_DUST
        rows.append((label, eff_i, {**base, **mat_i}))
    return rows


def _cost(sc: dict, steps: int) -> dict:
    """One Simulation of `sc`: a warm-up step, then `steps` timed steps; cost per particle-step."""
    from .simulation import Simulation
    sim = Simulation(sc)
    clock = StageClock(sim.solver)
    sim.advance()
    r = timed_steps(sim, clock, steps)
    ps = r["n"] * steps
    # CPU seconds of this single-threaded process (the figure other load disturbs least), median step
    return {"cpu_us_per_particle_step": 1e6 * r["step_cpu_median_s"] / r["n"],
            "cpu_us_per_particle_step_mean": 1e6 * r["cpu_s"] / ps,
            "wall_us_per_particle_step": 1e6 * r["step_wall_median_s"] / r["n"],
            "fused_rates_cpu_us_per_particle_step": 1e6 * r["stages_cpu_s"]["fused_rates"] / ps,
            "neighbours_cpu_us_per_particle_step": 1e6 * r["stages_cpu_s"]["neighbours"] / ps,
            "cpu_share": r["cpu_s"] / r["wall_s"],
            "pairs_per_particle": r["pairs"] / max(r["kernel_calls"], 1) / r["n"], "particles": r["n"],
            "stages": list(sim.pl.stages), "options": sim.pl.options}


def bench_effects(n: int = 5000, steps: int = 5, isolated: bool = False, quiet: bool = False) -> dict:
    from .rates import make_kernels
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    dx, speed = 1.0e-3, 0.5
    mode = "isolated (each on top of the porous baseline)" if isolated else "cumulative (one after the other)"
    say(f"bench effects: two porous spheres, about {n} particles, {steps} steps each, {mode}")
    rows = []
    for label, eff, mat in _effect_scenes(isolated):
        c = _cost(two_spheres(n, mat, eff, "bench_effects", speed, dx), steps)
        rows.append({"label": label, "effects": eff, **{k: v for k, v in c.items() if k != "options"}})
        say(f"  {label:<38} {c['cpu_us_per_particle_step']:7.2f} CPU-us/particle-step (fused loop "
            f"{c['fused_rates_cpu_us_per_particle_step']:.2f}; wall {c['wall_us_per_particle_step']:.2f}; "
            f"{c['particles']} particles)")
    base = rows[0]["cpu_us_per_particle_step"]
    for i, row in enumerate(rows):
        ref = rows[1] if isolated and i >= 2 else rows[i - 1] if i else row
        row["added_cpu_us_per_particle_step"] = row["cpu_us_per_particle_step"] - ref["cpu_us_per_particle_step"]
        row["relative_to_baseline"] = row["cpu_us_per_particle_step"] / base

    # the same porous scene with every other effect false versus absent
    absent = {"solid_stress": True, "porosity": True}
    explicit = {**absent, "plasticity": False, "tensorial_correction": False, "viscosity": "off",
                "artificial_stress": False, "xsph": False, "gravity": False}
    sa = two_spheres(n, SIRONO_DUST, absent, "bench_effects", speed, dx)
    sb = two_spheres(n, SIRONO_DUST, explicit, "bench_effects", speed, dx)
    oa, ob = (_pipeline_options(s) for s in (sa, sb))
    ca, cb = [], []
    for _ in range(3):  # interleaved, so that a drift of the machine's load hits both alike
        ca.append(_cost(sa, steps)["cpu_us_per_particle_step"])
        cb.append(_cost(sb, steps)["cpu_us_per_particle_step"])
    off = {"effects_absent": absent, "effects_explicit_off": explicit, "same_options": oa == ob,
           "same_kernels": make_kernels(oa) is make_kernels(ob), "same_resolved_scene": sa == sb,
           "absent_cpu_us_per_particle_step": min(ca), "explicit_off_cpu_us_per_particle_step": min(cb),
           "explicit_off_over_absent": min(cb) / min(ca), "absent_all_runs": ca, "explicit_off_all_runs": cb,
           # six runs of one compiled kernel on one scene: the run-to-run noise of every figure in the table
           "spread_of_identical_runs": (max(ca + cb) - min(ca + cb)) / min(ca + cb)}
    say(f"  off vs absent: same Options {off['same_options']}, same kernels {off['same_kernels']}, same resolved "
        f"scene {off['same_resolved_scene']}; {off['absent_cpu_us_per_particle_step']:.2f} vs "
        f"{off['explicit_off_cpu_us_per_particle_step']:.2f} CPU-us/particle-step, best of 3 "
        f"(ratio {off['explicit_off_over_absent']:.3f}); spread of these 6 identical runs "
        f"{100 * off['spread_of_identical_runs']:.1f} % (the noise of the table)")
    if not quiet:
        _print_effects(rows, isolated)
    return {"config": {"n_requested": n, "steps": steps, "mode": "isolated" if isolated else "cumulative",
                       "spacing_m": dx, "speed_m_s": speed, "scene": "two porous spheres, 3D, cubic lattice, h/dx 1.3"},
            "results": {"rows": rows, "off_vs_absent": off}}


def _pipeline_options(sc: dict):
    from . import pipeline
    return pipeline.build(sc).options


def _print_effects(rows: list[dict], isolated: bool) -> None:
    what = "vs porous baseline" if isolated else "vs previous row"
    print(f"\n  | effects | CPU us/particle-step | added ({what}) | x baseline | fused loop | neighbours |")
    print("  |---|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"  | {r['label']} | {r['cpu_us_per_particle_step']:.2f} | {r['added_cpu_us_per_particle_step']:+.2f} | "
              f"{r['relative_to_baseline']:.2f} | {r['fused_rates_cpu_us_per_particle_step']:.2f} | "
              f"{r['neighbours_cpu_us_per_particle_step']:.2f} |")


# ---- bench integrators -----------------------------------------------------------------------------------------
def kinetic_energy(sim) -> float:
    """sum m v^2 / 2 (J) of the owned rows."""
    p = sim.p
    n = p.n_local
    return float(0.5 * np.sum(p.m[:n] * np.einsum("ij,ij->i", p.v[:n], p.v[:n])))


def elastic_energy(sim) -> float:
    """Elastic energy (J) of linear-EOS solids (module docstring): volumetric + deviatoric."""
    p = sim.p
    n = p.n_local
    row = sim.pl.table[p.mat[:n]]
    m, rho = p.m[:n], p.rho[:n]
    rho0, k0, mu = row[:, M.RHO0], row[:, M.K0], row[:, M.MU]
    e = float(np.sum(m * k0 / rho0 * (np.log(rho / rho0) + rho0 / rho - 1.0)))
    if "S" in p:
        ss = np.einsum("iab,iab->i", p.S[:n], p.S[:n])
        e += float(np.sum(np.where(mu > 0, m / rho * ss / (4.0 * np.where(mu > 0, mu, 1.0)), 0.0)))
    return e


def total_energy(sim) -> float:
    """Kinetic + elastic energy (J), every field taken as stored (no time centring)."""
    return kinetic_energy(sim) + elastic_energy(sim)


class EnergyLog:
    """Per-step energies; `centred` also gives leapfrog's time-centred total (its rho and S lead by dt/2):
    E_n = KE_n + (E_el after step n-1 + E_el after step n) / 2, from the second step on."""

    def __init__(self, sim):
        self.t = [sim.t]
        self.ke = [kinetic_energy(sim)]
        self.el = [elastic_energy(sim)]
        self.cpu = 0.0
        self.wall = 0.0

    def __call__(self, sim) -> None:
        t0, c0 = time.perf_counter(), time.process_time()
        self.t.append(sim.t)
        self.ke.append(kinetic_energy(sim))
        self.el.append(elastic_energy(sim))
        self.wall += time.perf_counter() - t0
        self.cpu += time.process_time() - c0

    def totals(self, centred: bool) -> np.ndarray:
        ke, el = np.array(self.ke), np.array(self.el)
        e = ke + el
        if centred and len(e) > 2:
            e[2:] = ke[2:] + 0.5 * (el[1:-1] + el[2:])
        return e


def _collision(integrator: str, courant: float, n: int, t_end: float) -> dict:
    """Run the elastic collision to t_end; cost, energies and the end positions (for the C vs C/2 comparison)."""
    from .simulation import Simulation
    rubber = {"eos": "linear", "rho0": 1000.0, "K0": 1.0e6, "mu": 5.0e5}
    sc = two_spheres(n, rubber, {"solid_stress": True}, "bench_integrators", 1.0, 1.0e-4,
                     {"integrator": integrator, "courant": courant}, t_end, surface_gap=2.8)
    sim = Simulation(sc)
    clock = StageClock(sim.solver)
    log = EnergyLog(sim)
    w0, c0 = time.perf_counter(), time.process_time()
    sim.run(t_end, callback=log)
    wall, cpu = time.perf_counter() - w0 - log.wall, time.process_time() - c0 - log.cpu
    e = log.totals(centred=integrator == "leapfrog")
    e0 = e[0]
    ke = np.array(log.ke)
    p = sim.gather()
    x = p.x + p.v * (t_end - sim.t)  # drift the last overshoot of t_end back (the runs end at different t)
    return {"integrator": integrator, "courant": courant, "steps": sim.step, "t_final_s": sim.t,
            "particles": len(p), "wall_s": wall, "cpu_s": cpu, "cpu_s_per_step": cpu / sim.step,
            "wall_s_per_step": wall / sim.step, "cpu_s_per_simulated_s": cpu / sim.t,
            "wall_s_per_simulated_s": wall / sim.t,
            "rates_evaluations_per_step": clock.calls["fused_rates"] / sim.step,
            "strain_passes_per_step": clock.calls["strain_rates"] / sim.step,
            "energy_initial_J": float(e0), "energy_final_J": float(e[-1]),
            "energy_error_final_rel": float(abs(e[-1] - e0) / e0),
            "energy_error_max_rel": float(np.max(np.abs(e - e0)) / e0),
            "energy_error_final_rel_uncentred": float(abs(log.ke[-1] + log.el[-1] - e0) / e0),
            "kinetic_min_over_initial": float(ke.min() / ke[0]), "kinetic_final_over_initial": float(ke[-1] / ke[0]),
            "_x": x, "_t": np.array(log.t), "_e": e}


def bench_integrators(n: int = 1000, t_end: float = 2.0e-4, courant: float = 0.3, quiet: bool = False) -> dict:
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    dx = 1.0e-4
    say(f"bench integrators: elastic collision of two rubber spheres closing at 2 m/s, about {n} particles, "
        f"t_end {t_end:.2e} s, Courant {courant} and {courant / 2}")
    for integ in ("predictor_corrector", "leapfrog"):  # warm-up: load every kernel both integrators call
        _collision(integ, courant, n, 2e-6)
    rows = []
    for integ in ("predictor_corrector", "leapfrog"):
        a = _collision(integ, courant, n, t_end)
        b = _collision(integ, courant / 2, n, t_end)
        diff = float(np.max(np.linalg.norm(a.pop("_x") - b.pop("_x"), axis=1))) / dx
        # the time-step part of the energy error: E(t) at C against E(t) at C/2 (interpolated to the same t)
        ta, ea, tb, eb = a.pop("_t"), a.pop("_e"), b.pop("_t"), b.pop("_e")
        de = np.abs(ea - np.interp(ta, tb, eb)) / ea[0]
        row = {"integrator": integ, "at_C": a, "at_half_C": b, "max_position_diff_C_vs_half_C_over_dx": diff,
               "energy_diff_C_vs_half_C_max_rel": float(de.max()), "energy_diff_C_vs_half_C_final_rel": float(de[-1]),
               "energy_error_ratio_C_over_half_C": a["energy_error_final_rel"] / b["energy_error_final_rel"]
               if b["energy_error_final_rel"] > 0 else math.inf}
        rows.append(row)
        say(f"  {integ}: C={courant}: {a['steps']} steps, {a['cpu_s_per_step'] * 1e3:.2f} CPU-ms/step "
            f"({a['rates_evaluations_per_step']:.2f} rate evaluations + {a['strain_passes_per_step']:.2f} strain "
            f"passes per step), {a['cpu_s_per_simulated_s']:.3e} CPU-s per simulated s")
        say(f"    energy error at t_end {a['energy_error_final_rel']:.2e} (max over the run "
            f"{a['energy_error_max_rel']:.2e}); at C={courant / 2}: {b['energy_error_final_rel']:.2e} (max "
            f"{b['energy_error_max_rel']:.2e}); KE min/initial {a['kinetic_min_over_initial']:.3f}, "
            f"end/initial {a['kinetic_final_over_initial']:.3f}")
        say(f"    C vs C/2: max |x_C - x_C/2| at t_end {diff:.2e} dx, max |E_C(t) - E_C/2(t)| / E0 "
            f"{row['energy_diff_C_vs_half_C_max_rel']:.2e}")
    pc, lf = rows
    summary = {"leapfrog_over_pc_cpu_per_step": lf["at_C"]["cpu_s_per_step"] / pc["at_C"]["cpu_s_per_step"],
               "leapfrog_over_pc_cpu_per_simulated_s":
                   lf["at_C"]["cpu_s_per_simulated_s"] / pc["at_C"]["cpu_s_per_simulated_s"]}
    say(f"  leapfrog / predictor_corrector: {summary['leapfrog_over_pc_cpu_per_step']:.2f} x CPU per step, "
        f"{summary['leapfrog_over_pc_cpu_per_simulated_s']:.2f} x CPU per simulated second")
    return {"config": {"n_requested": n, "t_end_s": t_end, "courant": courant, "spacing_m": dx,
                       "speed_m_s": 1.0, "surface_gap_dx": 2.8,
                       "material": "linear, K0 1e6 Pa, mu 5e5 Pa, rho0 1000 kg/m^3",
                       "energy": "kinetic + elastic; leapfrog time-centred (see EnergyLog)"},
            "results": {"rows": rows, "summary": summary}}


# ---- output ----------------------------------------------------------------------------------------------------
def machine() -> dict:
    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba
    info = {"cpu": cpu or platform.processor(), "cores": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "numba": numba.__version__,
            "numba_threads": int(os.environ.get("NUMBA_NUM_THREADS", "0") or 0),
            "load_average_1min": os.getloadavg()[0], "date": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    try:
        root = Path(__file__).resolve().parent.parent
        info["git_commit"] = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
                                            capture_output=True, text=True, timeout=5).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5).stdout.strip()
        info["git_dirty"] = bool(dirty)
    except (OSError, subprocess.SubprocessError):
        pass
    return info


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(x) else str(float(x))
    if isinstance(x, (np.integer, np.bool_)):
        return x.item()
    return x


def write(out: str | Path, name: str, record: dict) -> Path:
    """Merge `record` under `name` into the JSON file `out` (an existing directory or a path ending in '/' gets
    bench.json)."""
    text = str(out)
    out = Path(out)
    if out.is_dir() or text.endswith(("/", os.sep)):
        out = out / "bench.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    data = {}
    if out.is_file():
        try:
            data = json.loads(out.read_text())
        except (OSError, ValueError):
            data = {}
        if not isinstance(data, dict):
            data = {}
    data[name] = _jsonable({"benchmark": name, "machine": machine(), **record})
    out.write_text(json.dumps(data, indent=1) + "\n")
    return out


# ---- command line ----------------------------------------------------------------------------------------------
def _positive_int(s: str) -> int:
    v = int(s)
    if v < 1:
        raise argparse.ArgumentTypeError(f"{s!r}: must be >= 1")
    return v


def _positive_float(s: str) -> float:
    v = float(s)
    if not v > 0 or not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{s!r}: must be a finite number > 0")
    return v


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m mpisph bench", description="Benchmarks (figures, never gates).")
    sub = ap.add_subparsers(dest="which")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--out", default=str(DEFAULT_OUT), help=f"JSON file, or DIR/ (default {DEFAULT_OUT})")
    common.add_argument("--quiet", action="store_true", help="print nothing but the output path")
    s = sub.add_parser("solver", parents=[common], help="pair rate, step rate, stages, memory (default)")
    s.add_argument("--n", type=_positive_int, default=30000, help="particles in the block (default 30000)")
    s.add_argument("--steps", type=_positive_int, default=5, help="timed steps (default 5)")
    s.add_argument("--repeats", type=_positive_int, default=5, help="replays of the kernels alone (default 5)")
    s.add_argument("--integrator", choices=("predictor_corrector", "leapfrog"), default="predictor_corrector")
    e = sub.add_parser("effects", parents=[common], help="cost per particle-step of each effect")
    e.add_argument("--n", type=_positive_int, default=5000, help="particles (default 5000)")
    e.add_argument("--steps", type=_positive_int, default=5, help="timed steps per scene (default 5)")
    e.add_argument("--isolated", action="store_true", help="each effect on the porous baseline, not cumulative")
    i = sub.add_parser("integrators", parents=[common], help="predictor_corrector vs leapfrog")
    i.add_argument("--n", type=_positive_int, default=1000, help="particles (default 1000)")
    i.add_argument("--t-end", type=_positive_float, default=2.0e-4, help="simulated time, s (default 2e-4)")
    i.add_argument("--courant", type=_positive_float, default=0.3, help="Courant number C (default 0.3)")
    sub.add_parser("all", parents=[common], help="solver, effects and integrators with their defaults")
    return ap


def main(argv: list[str]) -> int:
    argv = list(argv)
    if argv and argv[0] == "scaling":  # multi-rank runs as subprocesses: mpisph.bench_scaling
        from .bench_scaling import main as scaling_main
        return scaling_main(argv[1:])
    if not argv or argv[0].startswith("-") and argv[0] not in ("-h", "--help"):
        argv = ["solver"] + argv
    args = _parser().parse_args(argv)
    runs = {
        "solver": lambda: bench_solver(args.n, args.steps, args.repeats, args.integrator, args.quiet),
        "effects": lambda: bench_effects(args.n, args.steps, args.isolated, args.quiet),
        "integrators": lambda: bench_integrators(args.n, args.t_end, args.courant, args.quiet),
    }
    if args.which == "all":
        chosen = {"solver": lambda: bench_solver(quiet=args.quiet), "effects": lambda: bench_effects(quiet=args.quiet),
                  "integrators": lambda: bench_integrators(quiet=args.quiet)}
    else:
        chosen = {args.which: runs[args.which]}
    for name, fn in chosen.items():
        path = write(args.out, name, fn())
        print(f"bench {name}: figures written to {path}", flush=True)
    return 0

