"""`python -m mpisph bench peer`: mpisph against PySPH 1.0b2 on PySPH's own `solid_mech.rings` example.

Two elastic rings (inner radius 3 cm, outer 4 cm, dx 0.5 mm, h = 1.5 dx, rho0 = 1 kg/m^3, E = 1e7 Pa,
nu = 0.3975) approach each other at +-0.059 c0. PySPH's ElasticSolidsScheme (pysph/sph/solid_mech/basic.py):
continuity, momentum with Monaghan's artificial stress (eps 0.3, n 4, W(dx) as reference), Monaghan viscosity
(alpha 1, beta 1, eta^2 = 0.01 h^2), XSPH (eps 0.5), Hooke/Jaumann stress rate, the EPEC (midpoint
predictor-corrector) integrator, fixed dt = 1e-8 s, cubic spline. `rings_scene()` is the same set-up as an
mpisph scene; `DIFFERENCES` lists what mpisph cannot match (printed with the figures and in the JSON).

Method: each code runs in its own subprocess, one at a time, on one core (NUMBA_NUM_THREADS = OMP_NUM_THREADS = 1),
alternated mpisph / PySPH for --repeats rounds. Each process is driven by a small script (PySPH: the Application
set up from the example's class, with a post-step callback; mpisph: a Simulation of `rings_scene()`) that reads
`time.process_time()` and the wall clock when --short steps are done and again at --long steps: the difference
is the CPU time of the steps in between alone (start-up, cython/numba compilation, the set-up and the first
--short steps do not count). Headline: particle-steps per CPU-second, and the ratio mpisph / PySPH per round
with its median; wall figures, the whole process's CPU time (getrusage of the child) and the 1-minute load
average before each run are recorded beside. Physical cross-check: the mean x-velocity of the left ring after
--long steps in both codes (reported, never asserted).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# PySPH 1.0b2, pysph/examples/solid_mech/rings.py and pysph/sph/solid_mech/basic.py
E_MOD, NU, RHO0 = 1.0e7, 0.3975, 1.0  # Pa, -, kg/m^3 (PySPH's rho_ref = 1)
DX, HDX = 5.0e-4, 1.5  # m, h/dx
R_IN, R_OUT = 0.03, 0.04  # m
SPACING = 0.041  # m: PySPH's ring centres are 2 x 0.041 m apart
DT = 1.0e-8  # s, fixed
U_F = 0.059  # each ring moves at U_F * c0 towards the other
AS_EPS, AS_N = 0.3, 4.0  # artificial stress
XSPH_EPS = 0.5
ALPHA, BETA = 1.0, 1.0  # Monaghan viscosity (ElasticSolidsScheme defaults; rings.py does not change them)

K_BULK = E_MOD / (3.0 * (1.0 - 2.0 * NU))  # Pa (PySPH: c0^2 rho0 of its isothermal EOS)
G_SHEAR = E_MOD / (2.0 * (1.0 + NU))  # Pa
C0 = math.sqrt(K_BULK / RHO0)  # m/s: PySPH's sound speed `cs` (constant), used by its viscosity and for u
V0 = U_F * C0  # m/s
# PySPH's 2D stress rate uses the 3D deviator of the in-plane strain rate (tr/3: plane strain), mpisph's the 2D
# one (tr/2). K0 = K + G/3 makes mpisph's in-plane stress rate equal PySPH's (the extra (G/3) tr(eps) I of
# PySPH's S is isotropic in the plane, so the Jaumann terms do not see it); the P-wave modulus is then
# K + 4G/3 in both.
K0_MPISPH = K_BULK + G_SHEAR / 3.0
C_P_MPISPH = math.sqrt((K0_MPISPH + G_SHEAR) / RHO0)  # mpisph's viscosity speed at rho0 (2D P-wave speed)
ALPHA_MPISPH = ALPHA * C0 / C_P_MPISPH  # so that alpha c_ij equals PySPH's at rho0

DIFFERENCES = (
    "particles: mpisph 8,792 per ring (lattice points with R_in <= r < R_out) against PySPH's 8,796, whose "
    "mgrid test d < ro^2 keeps 4 of the 12 lattice points on the outer circle by round-off (17,584 vs 17,592)",
    "bulk modulus: mpisph K0 = K + G/3 = %.4g Pa (PySPH K = %.4g Pa): PySPH's 2D deviator is plane strain "
    "(tr/3), mpisph's is 2D (tr/2); equal in-plane stress rates to first order in rho - rho0" % (K0_MPISPH, K_BULK),
    "viscosity: mpisph's c_ij is the P-wave speed sqrt((K0 rho/rho0 + G)/rho) per particle, PySPH's the constant "
    "c0 = sqrt(K/rho0); mpisph alpha = %.4f so that alpha c_ij matches at rho0 (beta 1 in both)" % ALPHA_MPISPH,
    "pair forms: mpisph (sigma_i + sigma_j)/(rho_i rho_j) and (R_i + R_j)/(rho_i rho_j) in the momentum equation, "
    "drho_i/dt = rho_i sum_j (m_j/rho_j) v_ij.gradW; PySPH sigma_i/rho_i^2 + sigma_j/rho_j^2, R_i/rho_i^2 + "
    "R_j/rho_j^2 and sum_j m_j v_ij.gradW (equal at uniform density)",
    "integrator: both midpoint predictor-corrector (two rate evaluations per step); mpisph's numerics.dt_max = "
    "1e-8 s caps an adaptive step (its other limits are larger here; the run reports the steps' dt range)",
    "neighbours: mpisph Verlet lists with a skin (numerics.verlet, default on), PySPH's linked-list NNPS rebuilt "
    "at every stage",
)

DEFAULT_PYSPH = Path("/work/venv-pysph/bin/python")
INSTALL = ('python -m venv venv-pysph && venv-pysph/bin/pip install pysph==1.0b2 && '
           'venv-pysph/bin/pip install "numpy<2.4"')
MARK = "PEER_RESULT "
# The facing lattice points of the rings start 6 dx apart and close at 2 V0: the first pairs come within the
# support 2h = 3 dx at step ~315. Before that nothing changes (uniform velocity, no stress): the default run goes
# on to step 600 so that the cross-check sees the first ~300 steps of contact.
CONTACT_STEP = round(3 * DX / (2 * V0) / DT)
SHORT, LONG = 100, 600
PYSPH_STEPS = 5000  # the example's tf / dt


def rings_scene(max_steps: int = 10_000_000) -> dict:
    """The resolved mpisph scene of PySPH's rings example (ring centres at -+0.041 m; PySPH puts them at 0 and
    0.082 m). t_end = PySPH's tf = 5e-5 s."""
    from ...scene import reader as scene_mod
    radius = R_OUT * (1.0 - 1.0e-6)  # exclude the lattice points on the outer circle (PySPH's d < ro^2)
    bodies = [{"name": name, "shape": "ring", "material": "rings", "spacing": DX, "radius": radius,
               "inner_radius": R_IN, "center": [s * SPACING, 0.0], "velocity": [-s * V0, 0.0]}
              for name, s in (("left", -1.0), ("right", 1.0))]
    raw = {"scene": {"name": "peer_rings", "dim": 2, "t_end": 5.0e-5, "max_steps": max_steps},
           "numerics": {"kernel": "cubic", "h_over_dx": HDX, "integrator": "predictor_corrector", "dt_max": DT},
           "effects": {"solid_stress": True, "artificial_stress": True, "viscosity": "all", "xsph": True},
           "artificial_stress": {"epsilon": AS_EPS, "exponent": AS_N},
           "xsph": {"epsilon": XSPH_EPS},
           "materials": {"rings": {"eos": "linear", "rho0": RHO0, "K0": K0_MPISPH, "mu": G_SHEAR,
                                   "alpha": ALPHA_MPISPH, "beta": BETA}},
           "bodies": bodies}
    return scene_mod.resolve(raw)


def mpisph_worker(short: int, long: int) -> None:
    """Run in a subprocess: `long` steps of `rings_scene()`, clocks read after `short` and `long` steps; prints
    one MARK line of JSON."""
    import numpy as np

    from ...solver.simulation import Simulation
    sim = Simulation(rings_scene())
    p = sim.p
    n = p.n_local
    left_gids = np.sort(p.gid[:n][p.v[:n, 0] > 0])
    v_left0 = float(np.mean(p.v[:n][p.v[:n, 0] > 0, 0]))
    marks, dts = {}, []
    t_prev = [sim.t]
    step0 = sim.step

    def tick(s):  # after each step: its dt, and the clocks at the two marks
        dts.append(s.t - t_prev[0])
        t_prev[0] = s.t
        if s.step - step0 in (short, long):
            marks[s.step - step0] = (time.process_time(), time.perf_counter())

    sim.run(t_end=math.inf, max_steps=step0 + long, callback=tick)
    p = sim.p
    n = p.n_local
    left = np.isin(p.gid[:n], left_gids)
    out = {"code": "mpisph", "n": int(n), "n_left": int(left.sum()), "steps": long, "t_end": float(sim.t),
           "cpu_s": marks[long][0] - marks[short][0], "wall_s": marks[long][1] - marks[short][1],
           "dt_min": float(min(dts)), "dt_max": float(max(dts)), "v_left0": v_left0,
           "v_left": float(np.mean(p.v[:n][left, 0])), "v_right": float(np.mean(p.v[:n][~left, 0])),
           "rho_max": float(np.max(p.rho[:n])), "rho_min": float(np.min(p.rho[:n]))}
    print(MARK + json.dumps(out), flush=True)


# Run by PySPH's interpreter: argv short long output_dir.
PYSPH_DRIVER = r'''
import json, sys, time
import numpy as np
from pysph.examples.solid_mech.rings import Rings
short, long, outdir = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
app = Rings()
app.setup(["--max-steps", str(long), "--disable-output", "-q", "-d", outdir])
pa = app.particles[0]
pa.add_property("ring_left")  # a property travels with its particle whatever reordering the solver does
pa.ring_left[:] = (pa.u > 0).astype(float)
v_left0 = float(np.mean(pa.u[pa.u > 0]))
marks, dts = {}, []
def mark(solver):
    done = solver.count + 1  # called after the step, before the solver counts it
    dts.append(solver.dt)
    if done in (short, long):
        marks[done] = (time.process_time(), time.perf_counter())
app.solver.add_post_step_callback(mark)
app.solve()
left = pa.ring_left > 0.5
out = {"code": "pysph", "n": int(pa.get_number_of_particles()), "n_left": int(left.sum()), "steps": len(dts),
       "t_end": float(app.solver.t), "cpu_s": marks[long][0] - marks[short][0],
       "wall_s": marks[long][1] - marks[short][1], "dt_min": float(min(dts)), "dt_max": float(max(dts)),
       "v_left0": v_left0, "v_left": float(np.mean(pa.u[left])), "v_right": float(np.mean(pa.u[~left])),
       "rho_max": float(np.max(pa.rho)), "rho_min": float(np.min(pa.rho))}
print("PEER_RESULT " + json.dumps(out), flush=True)
'''


def _pysph_python(arg: str | None) -> str | None:
    cand = arg or os.environ.get("MPISPH_PEER_PYTHON") or (str(DEFAULT_PYSPH) if DEFAULT_PYSPH.exists() else None)
    if cand and Path(cand).is_file() and os.access(cand, os.X_OK):
        return cand
    return None


def _env(code: str) -> dict:
    env = dict(os.environ, NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
               MKL_NUM_THREADS="1")
    if code == "mpisph":  # this checkout's mpisph, whatever the working directory
        root = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _run_one(code: str, python: str, short: int, long: int, workdir: str, timeout: float) -> dict:
    if code == "mpisph":
        cmd = [python, "-c", f"from mpisph.app.bench.peer import mpisph_worker; mpisph_worker({short}, {long})"]
    else:
        cmd = [python, "-c", PYSPH_DRIVER, str(short), str(long), os.path.join(workdir, "pysph_output")]
    load = os.getloadavg()
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=workdir, env=_env(code), capture_output=True, text=True, timeout=timeout)
    wall = time.perf_counter() - w0
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith(MARK)]
    if proc.returncode != 0 or not lines:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-8:]
        raise RuntimeError(f"bench peer: the {code} run failed (exit {proc.returncode}): " + " | ".join(tail))
    rec = json.loads(lines[-1][len(MARK):])
    steps = long - short
    rec.update({"timed_steps": steps, "load_before": list(load), "process_wall_s": wall,
                "process_cpu_s": (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime),
                "particle_steps_per_cpu_s": rec["n"] * steps / rec["cpu_s"] if rec["cpu_s"] > 0 else math.inf,
                "particle_steps_per_wall_s": rec["n"] * steps / rec["wall_s"] if rec["wall_s"] > 0 else math.inf,
                "cpu_share": rec["cpu_s"] / rec["wall_s"] if rec["wall_s"] > 0 else math.nan})
    return rec


def _rel(a: float, b: float) -> float:
    """|a - b| / |b|; 0 when equal, nan when b alone is 0."""
    if a == b:
        return 0.0
    return abs(a - b) / abs(b) if b != 0 else math.nan


def bench_peer(pysph_python: str, repeats: int = 2, short: int = SHORT, long: int = LONG, quiet: bool = False,
               timeout: float = 3600.0) -> dict:
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))
    say(f"bench peer: PySPH 1.0b2 rings example vs mpisph, {repeats} round(s), CPU time of steps {short + 1}-{long}"
        f" ({long - short} steps), one core each; PySPH interpreter {pysph_python}")
    rounds = []
    with tempfile.TemporaryDirectory(prefix="mpisph_peer_") as work:
        for r in range(repeats):
            rnd = {}
            for code, py in (("mpisph", sys.executable), ("pysph", pysph_python)):
                rec = _run_one(code, py, short, long, work, timeout)
                rnd[code] = rec
                say(f"  round {r + 1} {code:6s}: {rec['n']} particles, {rec['particle_steps_per_cpu_s']:.3e} "
                    f"particle-steps/CPU-s ({rec['cpu_s']:.2f} CPU s, {rec['wall_s']:.2f} wall s for "
                    f"{rec['timed_steps']} steps; process {rec['process_cpu_s']:.1f} CPU s), load before "
                    f"{rec['load_before'][0]:.2f}")
            rnd["ratio_cpu"] = rnd["mpisph"]["particle_steps_per_cpu_s"] / rnd["pysph"]["particle_steps_per_cpu_s"]
            rnd["ratio_wall"] = (rnd["mpisph"]["particle_steps_per_wall_s"]
                                 / rnd["pysph"]["particle_steps_per_wall_s"])
            say(f"  round {r + 1}: mpisph / PySPH = {rnd['ratio_cpu']:.2f} (CPU), {rnd['ratio_wall']:.2f} (wall)")
            rounds.append(rnd)
    ratios = [rd["ratio_cpu"] for rd in rounds]
    last_m, last_p = rounds[-1]["mpisph"], rounds[-1]["pysph"]
    dv_m, dv_p = last_m["v_left"] - last_m["v_left0"], last_p["v_left"] - last_p["v_left0"]
    physics = {"steps": long, "t_end_mpisph": last_m["t_end"], "t_end_pysph": last_p["t_end"],
               "v_left0_mpisph": last_m["v_left0"], "v_left0_pysph": last_p["v_left0"],
               "v_left_mpisph": last_m["v_left"], "v_left_pysph": last_p["v_left"],
               "v_left_rel_diff": _rel(last_m["v_left"], last_p["v_left"]),
               "dv_left_mpisph": dv_m, "dv_left_pysph": dv_p, "dv_left_rel_diff": _rel(dv_m, dv_p),
               "rho_max_mpisph": last_m["rho_max"], "rho_max_pysph": last_p["rho_max"]}
    summary = {"ratio_cpu_median": statistics.median(ratios),
               "ratio_wall_median": statistics.median(rd["ratio_wall"] for rd in rounds),
               "mpisph_particle_steps_per_cpu_s_median":
                   statistics.median(rd["mpisph"]["particle_steps_per_cpu_s"] for rd in rounds),
               "pysph_particle_steps_per_cpu_s_median":
                   statistics.median(rd["pysph"]["particle_steps_per_cpu_s"] for rd in rounds),
               "target_ratio": 3.0}
    say(f"bench peer: median mpisph / PySPH = {summary['ratio_cpu_median']:.2f} particle-steps per CPU-s "
        f"(target >= 3), wall {summary['ratio_wall_median']:.2f}; rounds {', '.join(f'{x:.2f}' for x in ratios)}")
    say(f"  cross-check after {long} steps (t = {last_m['t_end']:.3e} s mpisph, {last_p['t_end']:.3e} s PySPH): "
        f"left ring mean v_x {last_m['v_left']:.5g} vs {last_p['v_left']:.5g} m/s (rel. diff "
        f"{physics['v_left_rel_diff']:.2e}); its change {dv_m:.4g} vs {dv_p:.4g} m/s (rel. diff "
        f"{physics['dv_left_rel_diff']:.2e}); max rho {last_m['rho_max']:.5g} vs {last_p['rho_max']:.5g}")
    if last_m["n"] != last_p["n"] or last_m["dt_min"] < DT * (1 - 1e-9):
        say(f"  note: {last_m['n']} vs {last_p['n']} particles; mpisph dt in [{last_m['dt_min']:.3e}, "
            f"{last_m['dt_max']:.3e}] s, PySPH [{last_p['dt_min']:.3e}, {last_p['dt_max']:.3e}] s")
    for d in DIFFERENCES:
        say("  difference: " + d)
    config = {"repeats": repeats, "short_steps": short, "long_steps": long, "timed_steps": long - short,
              "pysph_python": pysph_python, "order": "mpisph then PySPH in every round, one process at a time",
              "threads": "NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1", "dt": DT,
              "pysph_command": "pysph.examples.solid_mech.rings (Rings.setup --max-steps N --disable-output)",
              "mpisph_scene": {"K0": K0_MPISPH, "mu": G_SHEAR, "rho0": RHO0, "alpha": ALPHA_MPISPH, "beta": BETA,
                               "v0": V0, "h_over_dx": HDX, "dx": DX, "artificial_stress": [AS_EPS, AS_N],
                               "xsph": XSPH_EPS},
              "differences": list(DIFFERENCES)}
    return {"config": config, "results": {"rounds": rounds, "summary": summary, "physics": physics}}


def _positive_int(s: str) -> int:
    v = int(s)
    if v < 1:
        raise argparse.ArgumentTypeError(f"{s!r}: must be >= 1")
    return v


def main(argv: list[str], default_out: str = "runs/bench/bench.json") -> int:
    ap = argparse.ArgumentParser(prog="python -m mpisph bench peer",
                                 description="mpisph vs PySPH 1.0b2 on PySPH's rings example (figures, never gates).")
    ap.add_argument("--out", default=default_out, help=f"JSON file, or DIR/ (default {default_out})")
    ap.add_argument("--quiet", action="store_true", help="print nothing but the output path")
    ap.add_argument("--repeats", type=_positive_int, default=2, help="alternated rounds (default 2)")
    ap.add_argument("--short", type=_positive_int, default=SHORT,
                    help=f"steps before the clocks start (default {SHORT})")
    ap.add_argument("--long", type=_positive_int, default=LONG,
                    help=f"steps in all (default {LONG}: the rings touch at step ~{CONTACT_STEP})")
    ap.add_argument("--pysph-python", default=None,
                    help=f"PySPH 1.0b2's interpreter (default $MPISPH_PEER_PYTHON, else {DEFAULT_PYSPH})")
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per run (default 3600)")
    args = ap.parse_args(argv)
    if args.long <= args.short:
        ap.error(f"--long {args.long} must exceed --short {args.short}")
    if args.long > PYSPH_STEPS:
        ap.error(f"--long {args.long}: PySPH's example stops at tf = 5e-5 s, step {PYSPH_STEPS}")
    py = _pysph_python(args.pysph_python)
    if py is None:
        where = args.pysph_python or os.environ.get("MPISPH_PEER_PYTHON") or str(DEFAULT_PYSPH)
        print(f"bench peer: no PySPH interpreter at {where}; install the peer with `{INSTALL}` and pass "
              "--pysph-python venv-pysph/bin/python (or set MPISPH_PEER_PYTHON)", file=sys.stderr)
        return 2
    from .record import write
    path = write(args.out, "peer", bench_peer(py, args.repeats, args.short, args.long, args.quiet, args.timeout))
    print(f"bench peer: figures written to {path}", flush=True)
    return 0
