"""`python -m mpisph bench scaling`: strong scaling at 1 and 2 ranks against the machine's own ceiling (the model
to 1,024 ranks is `bench model`, `scaling_model.py`).

Runs the bouncing aggregate (the shipped scene bouncing_aggregate, ~33,400 particles; `--set` to reduce) for a fixed
number of steps: one rank; two ranks with ORB and with slab; and two independent one-rank copies at once,
whose throughput ratio is the ceiling of these VMs (two vCPUs do not give 2x even for independent processes).
Reports the time split into compute, halo exchange, migration and waiting, the 2-rank speed-up as a fraction of
the ceiling, and writes everything to a JSON file. Figures only: nothing here is a test.

`--interleaved` measures the same fraction with the three runs interleaved in blocks of `--block` steps in one
2-rank job (`interleaved.py`), `--rounds` times: on a VM whose speed drifts within a minute, the drift between the
four runs one after another is larger than the differences the figure should show.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DEFAULT_JOB = "bouncing_aggregate"  # a shipped scene's name, not a path: the command runs from any directory
WARM_STEPS = 3  # untimed steps of the warm-up runs: a build, then steps that reuse it (refreshes)


def scene_file(job: str) -> Path:
    """The absolute path of `job` (`mpisph.jobs.scene_file`: a TOML file or a shipped scene's name), so that every
    run of the benchmark reads the same file whatever its working directory."""
    from ...jobs import scene_file as resolve
    return resolve(job).resolve()


def _mpiexec() -> str:
    here = Path(sys.executable).parent / "mpiexec"
    return str(here) if here.exists() else "mpiexec"


def _run(ranks: int | None, job: str, steps: int, sets: list[str], out: Path) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "mpisph", "run", job, "--max-steps", str(steps), "--quiet", "--out", str(out),
           "--set", "output.every_time=0", "--set", "output.every_steps=0", *sum((["--set", s] for s in sets), [])]
    if ranks is not None:
        cmd = [_mpiexec(), "-n", str(ranks), *cmd]
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _check(returncode: int, stderr: str) -> None:
    """A failed benchmark run raises with the last line of its stderr (or its exit status)."""
    if returncode != 0:
        raise RuntimeError(f"benchmark run failed: {stderr.strip().splitlines()[-1] if stderr.strip() else returncode}")


def _wait(procs, outs) -> list[dict]:
    res = []
    for pr, out in zip(procs, outs):
        _, err = pr.communicate(timeout=3600)
        _check(pr.returncode, err)
        res.append(json.loads((out / "summary.json").read_text()))
    return res


def _per_step(s: dict) -> float:
    return (s["wall_time_s"] - s["first_step_s"]) / max(s["steps"] - 1, 1)


def _round(job: str, steps: int, sets: list[str], tmp: Path) -> dict:
    """One rank; two ranks with ORB, then slab; two one-rank copies at once: their summaries and the figures."""
    one, = _wait([_run(None, job, steps, sets, tmp / "one")], [tmp / "one"])
    orb, = _wait([_run(2, job, steps, sets + ["decomposition.method=orb"], tmp / "orb")], [tmp / "orb"])
    slab, = _wait([_run(2, job, steps, sets + ["decomposition.method=slab"], tmp / "slab")], [tmp / "slab"])
    copies = [tmp / "c1", tmp / "c2"]
    pair = _wait([_run(None, job, steps, sets, c) for c in copies], copies)
    t1 = _per_step(one)
    t_pair = max(_per_step(s) for s in pair)
    ceiling = 2 * t1 / t_pair
    fig = {"one_rank_s_per_step": t1, "two_copies_s_per_step": t_pair, "ceiling_speedup": ceiling, "cases": {}}
    for name, s in (("orb", orb), ("slab", slab)):
        t2 = _per_step(s)
        fig["cases"][name] = {"s_per_step": t2, "speedup": t1 / t2, "fraction_of_ceiling": t1 / t2 / ceiling,
                              "timings_s": s["timings_s"], "domain_timings_s": s.get("domain_timings_s"),
                              "imbalance": s.get("imbalance")}
    return {"one": one, "orb": orb, "slab": slab, "figures": fig}


def _interleaved(args, job: str) -> int:
    """`rounds` runs of `interleaved.py` on 2 ranks; each one's figures, their median fraction, one JSON file."""
    tmp = Path(tempfile.mkdtemp(prefix="mpisph-interleaved-"))
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    rounds = []
    for r in range(args.rounds):
        out = tmp / f"round{r}.json"
        cmd = [_mpiexec(), "-n", "2", sys.executable, "-m", "mpisph.app.bench.interleaved", "--job", job,
               "--steps", str(args.steps), "--block", str(args.block), "--out", str(out),
               *sum((["--set", s] for s in args.sets), [])]
        pr = subprocess.run(cmd, env=env, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=3600)
        _check(pr.returncode, pr.stderr)
        rounds.append(json.loads(out.read_text()))
        print(pr.stdout.strip().splitlines()[0], flush=True)
    res = {"job": args.job, "sets": args.sets, "steps": args.steps, "block": args.block, "interleaved": True,
           "fraction_of_ceiling": statistics.median(r["fraction_of_ceiling"] for r in rounds),
           "per_round_fraction_of_ceiling": [r["fraction_of_ceiling"] for r in rounds], "rounds": rounds}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=2, default=float))
    print(f"median of {args.rounds} interleaved run(s): 2 ranks at {res['fraction_of_ceiling']:.3f} of the ceiling "
          f"({', '.join(f'{f:.3f}' for f in res['per_round_fraction_of_ceiling'])})")
    print(f"written: {out}")
    return 0


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m mpisph bench scaling")
    ap.add_argument("--job", default=DEFAULT_JOB, help="scene file, or the name of a shipped scene (found through "
                    f"mpisph.jobs from any directory; default {DEFAULT_JOB})")
    ap.add_argument("--steps", type=int, default=6)
    ap.add_argument("--rounds", type=int, default=1, help="repeat the four runs this many times, in turn, and report "
                    "the median fraction of the ceiling (the runs of one round share the machine's state)")
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--out", default="runs/bench/scaling.json")
    ap.add_argument("--interleaved", action="store_true", help="interleave the runs in blocks in one 2-rank job")
    ap.add_argument("--block", type=int, default=50, help="steps per block with --interleaved (default 50)")
    args = ap.parse_args(argv)
    job = str(scene_file(args.job))
    if args.rounds < 1:
        ap.error(f"--rounds {args.rounds}: allowed an integer >= 1")
    if args.interleaved:
        return _interleaved(args, job)
    tmp = Path(tempfile.mkdtemp(prefix="mpisph-scaling-"))
    # warm the numba cache once, on one and on two ranks, so that no case pays a compile: a function first called
    # after the first step (the wall mirrors' and the halo's refresh between rebuilds, from step 2 on) would
    # otherwise be compiled inside the timed steps of the first case that calls it (measured on the default scene,
    # 2,000 steps: the first ORB case of a round-1 ran at 5.4-6.1 ms per step, its halo time 4.6-5.1 s, against
    # 4.3-4.7 ms and 0.7-0.8 s in the later rounds; with this warm-up, round 1 is like the others)
    _wait([_run(None, job, WARM_STEPS, args.sets, tmp / "warm")], [tmp / "warm"])
    _wait([_run(2, job, WARM_STEPS, args.sets, tmp / "warm2")], [tmp / "warm2"])
    t0 = time.perf_counter()
    rounds = [_round(job, args.steps, args.sets, tmp / f"round{r}") for r in range(args.rounds)]
    res = {"job": args.job, "sets": args.sets, "steps": args.steps, "rounds": [r["figures"] for r in rounds]}
    first = rounds[0]
    res["particles"] = first["one"]["particles"]
    for key in ("one_rank_s_per_step", "two_copies_s_per_step", "ceiling_speedup"):
        res[key] = statistics.median(r["figures"][key] for r in rounds)
    res["cases"] = {name: {k: statistics.median(r["figures"]["cases"][name][k] for r in rounds)
                           for k in ("s_per_step", "speedup", "fraction_of_ceiling")} for name in ("orb", "slab")}
    for name in ("orb", "slab"):
        res["cases"][name]["per_round_fraction_of_ceiling"] = [r["figures"]["cases"][name]["fraction_of_ceiling"]
                                                               for r in rounds]
        res["cases"][name]["imbalance"] = first[name].get("imbalance")
    one = first["one"]
    t1 = first["figures"]["one_rank_s_per_step"]
    n = one["particles"]
    steps = max(one["steps"] - 1, 1)
    rates = one["timings_s"].get("rates", 0.0)
    res["compute_share_one_rank"] = rates / steps / t1 if t1 > 0 else None
    res["bench_wall_s"] = time.perf_counter() - t0
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=2, default=float))
    for i, r in enumerate(res["rounds"]):
        print(f"round {i + 1}: 1 rank {r['one_rank_s_per_step'] * 1e3:.2f} ms/step, two copies "
              f"{r['two_copies_s_per_step'] * 1e3:.2f} -> ceiling {r['ceiling_speedup']:.2f}x; "
              + "; ".join(f"{name} {c['s_per_step'] * 1e3:.2f} ms/step = {c['fraction_of_ceiling']:.2f} of the ceiling"
                          for name, c in r["cases"].items()))
    print(f"{n} particles, {args.steps} steps, median of {args.rounds} round(s): 1 rank {res['one_rank_s_per_step']:.4f} "
          f"s/step; two independent copies {res['two_copies_s_per_step']:.4f} s/step -> ceiling "
          f"{res['ceiling_speedup']:.2f}x")
    for name, c in res["cases"].items():
        print(f"  2 ranks {name:4s}: {c['s_per_step']:.4f} s/step, speed-up {c['speedup']:.2f}x = "
              f"{c['fraction_of_ceiling']:.2f} of the ceiling; imbalance {c['imbalance']}")
    print(f"written: {out}")
    return 0
