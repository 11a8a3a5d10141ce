"""Benchmarks: `python -m mpisph bench [solver|effects|integrators|all|scaling|peer] [options]`, one module each.

Each benchmark prints its figures and merges them, under its own name, into a JSON file (default
runs/bench/bench.json, `--out FILE` or `--out DIR/`; `record.py`). They measure; they never gate anything (CI and
tests do not compare timings). One rank, one numba thread, after a warm-up step (warm cache). Headline figures use
the CPU time of this process (`time.thread_time` around compiled loops, `time.process_time` around steps; `clock.py`): on
a shared machine the wall clock also counts the time other processes held the core. Wall-clock figures are
recorded beside them.

- `solver.py`: pair rate of the pair loop, step rate, time per stage and memory on an elastic block;
- `effects.py`: cost per particle-step of each effect, and an effect that is off against one never named;
- `integrators.py`: predictor_corrector vs leapfrog, cost and energy error (`energy.py`);
- `scaling.py`: 1 vs 2 ranks against the machine's ceiling (multi-rank subprocesses);
  `--interleaved` steps the three runs in turn in one 2-rank job (`interleaved.py`).
- `traffic.py`, `scaling_model.py`: counts per rank on many (oversubscribed) ranks, and the scaling model to
  1,024 ranks that they and a one-rank calibration give (`bench traffic`, `bench model`).
- `peer.py`: mpisph against PySPH 1.0b2 on PySPH's rings example (both as one-core subprocesses, alternated).

The scenes are built in code (`scenes.py`); `scaling` finds its shipped scene through `mpisph.jobs`, so every
command runs from any directory.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from .clock import STAGES, StageClock, timed_steps  # noqa: F401  (the package's public names)
from .effects import bench_effects
from .integrators import bench_integrators
from .record import machine, write  # noqa: F401
from .scenes import block_scene, two_spheres  # noqa: F401
from .solver import bench_solver

DEFAULT_OUT = Path("runs/bench/bench.json")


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
    s.add_argument("--steps", type=_positive_int, default=40,
                   help="timed steps (default 40: with Verlet lists most steps reuse the lists; time some rebuilds)")
    s.add_argument("--repeats", type=_positive_int, default=5, help="replays of the compiled loops alone (default 5)")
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
    # run by their own modules (main below hands them the rest of the command line): listed here for --help only
    sub.add_parser("scaling", add_help=False, help="1 vs 2 ranks against the machine's ceiling, multi-rank "
                   "subprocesses (bench scaling --help)")
    sub.add_parser("peer", add_help=False, help="mpisph against PySPH 1.0b2 on PySPH's rings example "
                   "(bench peer --help)")
    sub.add_parser("traffic", add_help=False, help="ghosts, pairs, messages and bytes per rank on several rank counts "
                   "(bench traffic --help)")
    sub.add_parser("model", add_help=False, help="strong and weak scaling to 1,024 ranks from traffic counts "
                   "(bench model --help)")
    return ap


def main(argv: list[str]) -> int:
    argv = list(argv)
    if argv and argv[0] == "scaling":  # multi-rank runs as subprocesses: mpisph.app.bench.scaling
        from .scaling import main as scaling_main
        return scaling_main(argv[1:])
    if argv and argv[0] in ("traffic", "model"):  # multi-rank counts and the model: mpisph.app.bench.scaling_model
        from .scaling_model import main as model_main
        return model_main(argv)
    if argv and argv[0] == "peer":  # PySPH 1.0b2 and mpisph as subprocesses: mpisph.app.bench.peer
        from .peer import main as peer_main
        return peer_main(argv[1:], str(DEFAULT_OUT))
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
