"""Upper bound on what an asynchronous step could gain on 2 ranks: the normal step against one that never waits.

    mpiexec -n 2 python benchmarks/sync_bound.py --job default --steps 1500 --rounds 6 [--out runs/bench/sync.json]

Each round runs the scene for `steps` steps (after 50 untimed ones) twice, alternated, in one mpiexec job:
- 'sync': the code as it is;
- 'nosync': the halo refresh between rebuilds does nothing, the time step's min and the diagnostic's sums stay
  local, and the lists are rebuilt every 18 steps (about the scene's own rate) on every rank: the rebuild is then the
  only point where a rank waits for the other.
In 'nosync' the ghosts are stale, so its physics is wrong; its work per step is the same. Its time per step bounds
from below what a step that overlaps the halo exchange with computation and takes no blocking reduction between
evaluations could reach. Prints seconds per step and the medians; writes them to a JSON file on rank 0. A
measurement of the code's structure, not a benchmark of the physics, and never a test.
"""
from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

from mpisph.scene import reader as scene_mod
from mpisph.app.run import make_domain
from mpisph.diagnostics import for_scene
from mpisph.jobs import scene_file
from mpisph.solver.simulation import Simulation

REBUILD_EVERY = 18  # steps between the forced rebuilds of 'nosync'


def _never_wait(sim: Simulation, dom) -> None:
    """Turn off every per-step exchange of `sim` on `dom` (see the module docstring)."""
    dom.refresh = lambda p, names: None
    dom.min = float
    rebuild = sim._needs_rebuild

    def needs_rebuild() -> bool:
        if sim.step % REBUILD_EVERY:
            return False
        sim.force_rebuild = True
        return rebuild()  # collective: every rank on the same step

    sim._needs_rebuild = needs_rebuild
    dom.exact_totals = lambda parts: [np.ones(len(a)) for a in parts]


def one_run(job: str, steps: int, wait: bool) -> float:
    """Seconds per step of `steps` steps after 50 untimed ones, the slowest rank's."""
    comm = MPI.COMM_WORLD
    sc = scene_mod.load(scene_file(job), ["output.every_time=0"])
    dom = make_domain(sc, comm)
    sim = Simulation(sc, dom)
    diag = for_scene(sc)(sim)
    sim.run(t_end=math.inf, max_steps=sim.step + 50, callback=diag.update)
    if not wait:
        _never_wait(sim, dom)
    comm.Barrier()
    t0 = time.perf_counter()
    sim.run(t_end=math.inf, max_steps=sim.step + steps, callback=diag.update)  # ends with one reduction
    return comm.allreduce((time.perf_counter() - t0) / steps, op=MPI.MAX)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--job", default="default")
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--out", type=Path, default=Path("runs/bench/sync_bound.json"))
    args = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    if comm.size != 2:
        raise SystemExit(f"sync_bound: run on 2 ranks (mpiexec -n 2), not {comm.size}")
    res = {"sync": [], "nosync": []}
    for r in range(args.rounds):
        for mode in ("sync", "nosync"):
            res[mode].append(one_run(args.job, args.steps, wait=mode == "sync"))
        if comm.rank == 0:
            print(f"round {r + 1}: sync {res['sync'][-1] * 1e3:.3f} ms/step, nosync {res['nosync'][-1] * 1e3:.3f}",
                  flush=True)
    if comm.rank == 0:
        med = {k: statistics.median(v) for k, v in res.items()}
        print(f"median: sync {med['sync'] * 1e3:.3f} ms/step, nosync {med['nosync'] * 1e3:.3f}: a step without "
              f"waits at most {med['sync'] / med['nosync']:.3f}x faster ({args.job}, {args.steps} steps)")
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"job": args.job, "steps": args.steps, "s_per_step": res,
                                        "median_s_per_step": med}, indent=2))
        print(f"written: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
