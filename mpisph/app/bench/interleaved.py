"""The 2-rank fraction of the machine's ceiling, with the three runs interleaved in short blocks in one job.

    python -m mpisph bench scaling --interleaved --job default --steps 2000 --block 50 --rounds 3
    mpiexec -n 2 python -m mpisph.app.bench.interleaved --job default --steps 2000 --block 50 [--set KEY=VALUE ...]
        [--out runs/bench/interleaved_scaling.json]

(The first runs the second `rounds` times and reports the median. This file imports only `mpisph`'s public modules,
so that another checkout's interpreter can run it as a script, for an A/B of two trees.)

`bench scaling` runs one rank, two ranks and two independent one-rank copies one after another, some 10 s each on
the default scene; on a VM whose speed drifts by 10-40 % within a minute, the drift between the runs is larger than
the differences the figure is meant to show. Here one mpiexec job on 2 ranks holds three simulations of the scene
and advances them in turn, `block` steps at a time, until each has taken `steps` steps (after 20 untimed ones):

- 'one': a serial simulation on rank 0 while rank 1 sleeps (it polls a non-blocking barrier every millisecond, so
  it leaves its core idle as a finished copy would);
- 'copies': a serial simulation on each rank at once (two independent copies: the ceiling's other half);
- 'two': one simulation over both ranks (the scene's own decomposition, ORB by default).

The order of the three turns round from block to block. Each simulation runs as `python -m mpisph run` steps it
(`Simulation.advance` and the scene's diagnostic), without output. With t1, t_copies (the slower copy) and t2 the
summed seconds per step: ceiling = 2 t1 / t_copies, speed-up = t1 / t2, fraction = speed-up / ceiling =
t_copies / (2 t2), as in `bench scaling`; the fraction is also given per group of blocks (each group one block
of each run) as its median, and all of it goes to a JSON file on rank 0. The figures only, never a test.
"""
from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from pathlib import Path

from mpi4py import MPI

from mpisph.scene import reader as scene_mod
from mpisph.app.run import make_domain
from mpisph.diagnostics import for_scene
from mpisph.solver.domain import SerialDomain
from mpisph.jobs import scene_file
from mpisph.solver.simulation import Simulation

WARM_STEPS = 20  # untimed steps of each simulation: compiled code loaded, first builds done


def _sleep_until_all(comm) -> None:
    """Wait for the other rank without spinning (MPI's blocking calls poll and would keep this core busy)."""
    req = comm.Ibarrier()
    while not req.Test():
        time.sleep(1e-3)


class Run:
    """One of the three simulations: which ranks step it, and its seconds per block."""

    def __init__(self, name: str, scene: dict, comm, ranks: tuple[int, ...], serial: bool):
        self.name, self.comm, self.ranks = name, comm, ranks
        self.mine = comm.rank in ranks
        self.seconds: list[float] = []
        if self.mine:
            domain = SerialDomain() if serial else make_domain(scene, comm)
            self.sim = Simulation(scene, domain)
            self.diag = for_scene(scene)(self.sim)
            self._steps(WARM_STEPS)

    def _steps(self, n: int) -> None:
        self.sim.run(t_end=math.inf, max_steps=self.sim.step + n, callback=self.diag.update)

    def block(self, n: int) -> None:
        """`n` steps on its ranks while the others sleep; the block's seconds (the slowest rank's) on all."""
        comm = self.comm
        comm.Barrier()
        t = 0.0
        if self.mine:
            t0 = time.perf_counter()
            self._steps(n)
            t = time.perf_counter() - t0
        if not self.mine or len(self.ranks) < comm.size:
            _sleep_until_all(comm)  # the idle rank sleeps; the busy one arrives when done
        self.seconds.append(comm.allreduce(t, op=MPI.MAX) / n)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--job", default="default", help="scene file or shipped scene name (default: default)")
    ap.add_argument("--steps", type=int, default=2000, help="timed steps of each run (default 2000)")
    ap.add_argument("--block", type=int, default=50, help="steps per block (default 50)")
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--out", type=Path, default=Path("runs/bench/interleaved_scaling.json"))
    args = ap.parse_args(argv)
    comm = MPI.COMM_WORLD
    if comm.size != 2:
        raise SystemExit(f"interleaved_scaling: run on 2 ranks (mpiexec -n 2), not {comm.size}")
    if args.steps < args.block or args.block < 1:
        raise SystemExit(f"--steps {args.steps} --block {args.block}: allowed 1 <= block <= steps")
    scene = scene_mod.load(scene_file(args.job), ["output.every_time=0", "output.every_steps=0", *args.sets])
    runs = [Run("one", scene, comm, (0,), serial=True), Run("copies", scene, comm, (0, 1), serial=True),
            Run("two", scene, comm, (0, 1), serial=False)]
    groups = args.steps // args.block
    t0 = time.perf_counter()
    for g in range(groups):
        for run in runs[g % 3:] + runs[:g % 3]:
            run.block(args.block)
    wall = time.perf_counter() - t0
    one, copies, two = (statistics.fmean(r.seconds) for r in runs)
    per_group = [c / (2 * t) for c, t in zip(runs[1].seconds, runs[2].seconds)]
    res = {"job": args.job, "sets": args.sets, "steps": groups * args.block, "block": args.block,
           "particles": int(comm.allreduce(runs[2].sim.p.n_local if runs[2].mine else 0)),
           "one_rank_s_per_step": one, "two_copies_s_per_step": copies, "two_ranks_s_per_step": two,
           "ceiling_speedup": 2 * one / copies, "speedup": one / two, "fraction_of_ceiling": copies / (2 * two),
           "median_group_fraction": statistics.median(per_group), "decomposition": runs[2].sim.domain.name,
           "bench_wall_s": wall, "seconds_per_step": {r.name: r.seconds for r in runs},
           "steps_taken": {r.name: comm.allreduce(r.sim.step if r.mine else 0, op=MPI.MAX) for r in runs},
           "warm_steps": WARM_STEPS}
    if comm.rank == 0:
        print(f"{args.job}: {res['particles']} particles, {res['steps']} steps in blocks of {args.block}, "
              f"{res['decomposition']}: 1 rank {one * 1e3:.3f} ms/step, two copies {copies * 1e3:.3f} -> ceiling "
              f"{res['ceiling_speedup']:.2f}x; 2 ranks {two * 1e3:.3f} ms/step, speed-up {res['speedup']:.2f}x = "
              f"{res['fraction_of_ceiling']:.3f} of the ceiling (median over {groups} groups "
              f"{res['median_group_fraction']:.3f}); {wall:.0f} s")
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(res, indent=2))
        print(f"written: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
