"""`python -m mpisph bench integrators`: predictor_corrector vs leapfrog on an elastic collision of two spheres.

Cost per step and per simulated second, and accuracy: the relative error of the total energy (kinetic + elastic,
`energy.py`) after a fixed simulated time at Courant C and C/2, the energy difference between the C and C/2 runs
over time (the time-step part of the error; the rest is spatial), and the distance between the C and the C/2 end
states.
"""
from __future__ import annotations

import math
import time

import numpy as np

from .clock import StageClock
from .energy import EnergyLog
from .scenes import two_spheres


def _collision(integrator: str, courant: float, n: int, t_end: float) -> dict:
    """Run the elastic collision to t_end; cost, energies and the end positions (for the C vs C/2 comparison)."""
    from ...solver.simulation import Simulation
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
    for integ in ("predictor_corrector", "leapfrog"):  # warm-up: load every compiled loop both integrators call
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
