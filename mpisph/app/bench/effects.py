"""`python -m mpisph bench effects`: cost per particle-step of the effects switched on one after the other (or,
with --isolated, each on top of the porous baseline) on two porous spheres, and the same scene with every other
effect `false` versus absent: both resolve to the same compiled `Options`, hence the same compiled loops and the same cost.
"""
from __future__ import annotations

import math

from .clock import StageClock, timed_steps
from .scenes import two_spheres

LINEAR_DUST = {"eos": "linear", "rho0": 300.0, "K0": 3.0e5, "mu": 1.5e5}  # the Sirono dust's initial stiffness
SIRONO_DUST = {"eos": "sirono"}  # material defaults: RBD dust, phi0 0.15, rho 300 kg/m^3
BASELINE = "solid_stress"


def effect_steps():
    """(label, effects added, material keys added), applied one after the other: the baseline (solid stress,
    linear EOS), then every other effect of the registry in its order, switched on as its `bench` says."""
    from ... import effects
    steps = [("baseline: solid stress, linear EOS", {BASELINE: True}, {})]
    for e in effects.REGISTRY:
        if e.name == BASELINE:
            continue
        value, mat = e.bench
        what = f" ({value}{', ' if mat else ''}{', '.join(f'{k} {v}' for k, v in mat.items())})" if (
            value is not True or mat) else ""
        steps.append((f"+ {e.name.replace('_', ' ')}{what}", {e.name: value}, dict(mat)))
    return tuple(steps)


def _effect_scenes(isolated: bool):
    """[(label, effects, material)]: cumulative, or each effect on top of the porous baseline."""
    rows = []
    eff, extra = {}, {}
    steps = effect_steps()
    for i, (label, add, mat_add) in enumerate(steps):
        if isolated and i >= 2:
            eff_i, mat_i = {**steps[0][1], **steps[1][1], **add}, dict(mat_add)
        else:
            eff, extra = {**eff, **add}, {**extra, **mat_add}
            eff_i, mat_i = dict(eff), dict(extra)
        base = SIRONO_DUST if eff_i.get("porosity") else LINEAR_DUST
        rows.append((label, eff_i, {**base, **mat_i}))
    return rows


def _cost(sc: dict, steps: int) -> dict:
    """One Simulation of `sc`: a warm-up step, then `steps` timed steps; cost per particle-step."""
    from ...solver.simulation import Simulation
    sim = Simulation(sc)
    clock = StageClock(sim.solver)
    sim.run(t_end=math.inf, max_steps=sim.step + 1)  # warm-up
    r = timed_steps(sim, clock, steps)
    ps = r["n"] * steps
    # CPU seconds of this single-threaded process (the figure other load disturbs least), median step
    return {"cpu_us_per_particle_step": 1e6 * r["step_cpu_median_s"] / r["n"],
            "cpu_us_per_particle_step_mean": 1e6 * r["cpu_s"] / ps,
            "wall_us_per_particle_step": 1e6 * r["step_wall_median_s"] / r["n"],
            "fused_rates_cpu_us_per_particle_step": 1e6 * r["stages_cpu_s"]["fused_rates"] / ps,
            "neighbours_cpu_us_per_particle_step": 1e6 * r["stages_cpu_s"]["neighbours"] / ps,
            "cpu_share": r["cpu_s"] / r["wall_s"],
            "pairs_per_particle": r["pairs"] / max(r["loop_calls"], 1) / r["n"], "particles": r["n"],
            "stages": list(sim.pl.stages), "options": sim.pl.options}


def bench_effects(n: int = 5000, steps: int = 5, isolated: bool = False, quiet: bool = False) -> dict:
    from ... import effects
    from ...solver.pair_loop import make_loops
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
    explicit = {**absent, **{e.name: e.default for e in effects.REGISTRY if e.name not in absent}}
    sa = two_spheres(n, SIRONO_DUST, absent, "bench_effects", speed, dx)
    sb = two_spheres(n, SIRONO_DUST, explicit, "bench_effects", speed, dx)
    oa, ob = (_pipeline_options(s) for s in (sa, sb))
    ca, cb = [], []
    for _ in range(3):  # interleaved, so that a drift of the machine's load hits both alike
        ca.append(_cost(sa, steps)["cpu_us_per_particle_step"])
        cb.append(_cost(sb, steps)["cpu_us_per_particle_step"])
    off = {"effects_absent": absent, "effects_explicit_off": explicit, "same_options": oa == ob,
           "same_loops": make_loops(oa) is make_loops(ob), "same_resolved_scene": sa == sb,
           "absent_cpu_us_per_particle_step": min(ca), "explicit_off_cpu_us_per_particle_step": min(cb),
           "explicit_off_over_absent": min(cb) / min(ca), "absent_all_runs": ca, "explicit_off_all_runs": cb,
           # six runs of one compiled loop on one scene: the run-to-run noise of every figure in the table
           "spread_of_identical_runs": (max(ca + cb) - min(ca + cb)) / min(ca + cb)}
    say(f"  off vs absent: same Options {off['same_options']}, same compiled loops {off['same_loops']}, same resolved "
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
    from ...solver import pipeline
    return pipeline.build(sc).options


def _print_effects(rows: list[dict], isolated: bool) -> None:
    what = "vs porous baseline" if isolated else "vs previous row"
    print(f"\n  | effects | CPU us/particle-step | added ({what}) | x baseline | fused loop | neighbours |")
    print("  |---|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"  | {r['label']} | {r['cpu_us_per_particle_step']:.2f} | {r['added_cpu_us_per_particle_step']:+.2f} | "
              f"{r['relative_to_baseline']:.2f} | {r['fused_rates_cpu_us_per_particle_step']:.2f} | "
              f"{r['neighbours_cpu_us_per_particle_step']:.2f} |")
