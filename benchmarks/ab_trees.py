"""A/B whole-step throughput of two source trees on the same scene, alternated in one run.

    python benchmarks/ab_trees.py --a /path/to/old/checkout --b . --job bouncing_aggregate --ranks 2 \
        --steps 200 --rounds 2 [--set KEY=VALUE ...] [--out runs/bench/ab.json]

Each round runs `python -m mpisph run JOB --max-steps STEPS` under `mpiexec -n RANKS` for tree A, then for tree
B (a shipped scene's name is taken from each tree's own jobs/ folder) (PYTHONPATH = the tree, so its own `mpisph` is imported; one numba thread per rank; a numba cache folder per
tree, warmed by a first, untimed 2-step run of each). From each run's summary.json it takes the steps after the
first (the first step loads the compiled code) and reports seconds per step, particle-steps per second, the CPU
seconds of the rank processes (getrusage of the children), the ratio A/B per round and its median, and the load
average before each run. Figures only, never a test.

Each tree runs with the interpreter of its own `.venv` where it has one (else this one): an editable install maps
the package's subpackages (`mpisph.decomposition`, `mpisph.io`) to its own tree ahead of PYTHONPATH, so two trees
sharing one environment would run partly the same code. Give the older tree its own environment:
`cd ../old && python3 -m venv .venv && .venv/bin/pip install -e ".[mpich]"`.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run_once(tree: Path, job: str, ranks: int, steps: int, sets: list[str], cache: Path) -> dict:
    out = Path(tempfile.mkdtemp(prefix="ab_"))
    own = tree / "jobs" / f"{job}.toml"  # each tree runs its own version of a shipped scene
    job = str(own) if own.is_file() else job
    python = tree / ".venv" / "bin" / "python"  # the tree's own environment (see the module docstring)
    python = python if python.exists() else Path(sys.executable)
    cmd = [str(python), "-m", "mpisph", "run", job, "--max-steps", str(steps), "--quiet", "--out", str(out),
           "--set", "output.every_time=0", "--set", "output.every_steps=0", *sum((["--set", s] for s in sets), [])]
    if ranks > 1:
        mpiexec = python.parent / "mpiexec"
        cmd = [str(mpiexec) if mpiexec.exists() else "mpiexec", "-n", str(ranks), *cmd]
    env = {**os.environ, "PYTHONPATH": str(tree), "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
           "NUMBA_CACHE_DIR": str(cache)}
    load = os.getloadavg()[0]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, cwd=tree, check=True, stdin=subprocess.DEVNULL, timeout=7200)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    s = json.loads((out / "summary.json").read_text())
    n = s.get("particles") or s.get("n_particles")
    per_step = (s["wall_time_s"] - s["first_step_s"]) / max(s["steps"] - 1, 1)
    return {"tree": str(tree), "load_avg_1min_before": load, "steps": s["steps"], "particles": n,
            "s_per_step": per_step, "particle_steps_per_s": n * 1.0 / per_step if n else None,
            "process_wall_s": wall, "children_cpu_s": (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime),
            "first_step_s": s["first_step_s"], "t_reached_s": s.get("t"), "neighbour_rebuilds": s.get(
                "neighbour_rebuilds")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--a", required=True, type=Path, help="tree A (e.g. a checkout of the old main)")
    ap.add_argument("--b", required=True, type=Path, help="tree B (e.g. this checkout)")
    ap.add_argument("--job", default="bouncing_aggregate")
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--out", type=Path, default=Path("runs/bench/ab.json"))
    args = ap.parse_args(argv)
    trees = {"A": args.a.resolve(), "B": args.b.resolve()}
    caches = {k: Path(tempfile.mkdtemp(prefix=f"ab_cache_{k}_")) for k in trees}
    for k, t in trees.items():  # warm each tree's numba cache (untimed)
        run_once(t, args.job, args.ranks, 2, args.sets, caches[k])
    rounds = []
    for r in range(args.rounds):
        res = {k: run_once(t, args.job, args.ranks, args.steps, args.sets, caches[k]) for k, t in trees.items()}
        res["ratio_B_over_A_throughput"] = res["A"]["s_per_step"] / res["B"]["s_per_step"]
        rounds.append(res)
        print(f"round {r + 1}: A {res['A']['s_per_step']:.4f} s/step (load {res['A']['load_avg_1min_before']:.2f}), "
              f"B {res['B']['s_per_step']:.4f} s/step (load {res['B']['load_avg_1min_before']:.2f}); "
              f"B/A throughput {res['ratio_B_over_A_throughput']:.3f}; CPU s A {res['A']['children_cpu_s']:.1f} "
              f"B {res['B']['children_cpu_s']:.1f}", flush=True)
    med = statistics.median(r["ratio_B_over_A_throughput"] for r in rounds)
    print(f"median B/A whole-step throughput: {med:.3f} ({args.job}, {args.ranks} rank(s), {args.steps} steps)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"config": vars(args) | {"a": str(trees["A"]), "b": str(trees["B"]),
                                                             "out": str(args.out)},
                                    "rounds": rounds, "median_ratio": med}, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
