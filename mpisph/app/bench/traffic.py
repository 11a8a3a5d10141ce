"""One run's per-rank, per-step counts: owned rows, ghosts, pairs, CPU seconds and what each rank sent over MPI.

    mpiexec -n P python -m mpisph.app.bench.traffic --job JOB --steps K [--set KEY=VALUE ...] --out FILE.json

(`python -m mpisph bench traffic` runs this on a list of rank counts and collects them; `bench model` reads its
files.) The scene runs as `python -m mpisph run` steps it (`Simulation.run` with the scene's diagnostic, no
output), on `make_domain`'s decomposition (SerialDomain on one rank: no traffic). After the constructor (which
hands each rank its rows) and one untimed step, each of the K steps records on every rank:

- `owned`, `ghosts` (halo rows from other ranks), `mirrors` (wall images) at the step's evaluations;
- `pairs`: the entries of the neighbour lists the step's evaluations visited (`Rates.n_pairs`, both evaluations);
- `rebuilt`: whether the step rebuilt the lists (migration, halo, mirrors and the neighbour search); after the K
  steps, `--rebuilds` more steps are made to rebuild (`forced`), for what a rebuild costs and sends;
- `cpu_s` (`time.process_time`) and `wall_s` of the step, and `loop_cpu_s`, its CPU seconds in the compiled pair
  and strain loops (`bench.clock.StageClock`);
- the step's traffic by purpose (`decomposition.traffic`): calls, messages to other ranks, bytes.

On an oversubscribed machine only the counts mean anything (`--sleep-waits` then lets the ranks that wait sleep,
`SleepingComm`); the CPU seconds are for runs with a core per rank.
Rank 0 writes every rank's records to one JSON file. Figures only, never a test.
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

from mpi4py import MPI

from mpisph.app.bench.clock import StageClock
from mpisph.app.run import make_domain
from mpisph.diagnostics import for_scene
from mpisph.jobs import scene_file
from mpisph.scene import reader as scene_mod
from mpisph.solver.simulation import Simulation

WARM_STEPS = 2  # untimed: the first build after the constructor's, and a step that reuses it (compiled code loaded)


class SleepingComm:
    """`comm` whose collectives first wait for every rank in a sleeping poll (an Ibarrier tested every millisecond),
    for runs with more ranks than cores, where a waiting MPI rank spins and takes the core from the ranks that have
    work. Measured, it does not pay here: 64 ranks of the 33,371-particle bounce took 160 s with it and 65 s without
    (2 cores, warm cache), so it is off by default. The extra barrier is not the code's traffic and is not counted
    (the domain counts its own calls)."""

    WAITS = ("Alltoall", "Alltoallv", "Allreduce", "allreduce", "allgather", "Barrier", "bcast", "gather",
             "Gatherv")

    def __init__(self, comm):
        self._comm = comm

    def __getattr__(self, name):
        attr = getattr(self._comm, name)
        if name not in self.WAITS:
            return attr

        def waited(*args, **kwargs):
            req = self._comm.Ibarrier()
            while not req.Test():
                time.sleep(1e-3)
            return attr(*args, **kwargs)
        return waited


def _traffic(domain) -> dict:
    t = getattr(domain, "traffic", None)
    return t.as_dict() if t is not None else {}


def _delta(after: dict, before: dict) -> dict:
    return {k: {q: after[k][q] - before[k][q] for q in after[k]} for k in after}


class StepRecorder:
    """Counts one Simulation's steps on this rank (wraps `Simulation.evaluate` to read each evaluation's rows and
    pairs)."""

    def __init__(self, sim: Simulation):
        self.sim = sim
        self.rows = []
        self._pairs = 0
        self._last = (0, 0, 0)
        evaluate = sim.evaluate

        def counted(q):
            k = evaluate(q)
            self._pairs += k.n_pairs
            ghosts = getattr(sim.domain, "ghost_rows", 0)  # SerialDomain: none
            self._last = (q.n_local, ghosts, len(q) - q.n_local - ghosts)
            return k

        sim.evaluate = counted
        self.clock = StageClock(sim.solver)

    def _loop_cpu(self) -> float:
        c = self.clock.cpu
        return c["fused_rates"] + c["strain_rates"]

    def step(self, diag, forced: bool = False) -> None:
        """One step, recorded; `forced`: it rebuilds the lists (what a rebuild step costs and sends)."""
        sim = self.sim
        sim.force_rebuild = sim.force_rebuild or forced
        before, builds = _traffic(sim.domain), sim.n_halo_builds
        self._pairs = 0
        loop0 = self._loop_cpu()
        c0, t0 = time.process_time(), time.perf_counter()
        sim.run(t_end=math.inf, max_steps=sim.step + 1, callback=diag.update if diag is not None else None)
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
        owned, ghosts, mirrors = self._last
        self.rows.append({"owned": owned, "ghosts": ghosts, "mirrors": mirrors, "pairs": self._pairs,
                          "rebuilt": sim.n_halo_builds > builds, "forced": forced, "cpu_s": cpu, "wall_s": wall,
                          "loop_cpu_s": self._loop_cpu() - loop0,
                          "traffic": _delta(_traffic(sim.domain), before) if before else {}})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--job", default="bouncing_aggregate", help="scene file or shipped scene name")
    ap.add_argument("--steps", type=int, default=3, help="counted steps after one untimed step (default 3)")
    ap.add_argument("--rebuilds", type=int, default=1, help="further steps that rebuild the lists (default 1)")
    ap.add_argument("--sleep-waits", action="store_true", help="ranks sleep while they wait (more ranks than cores)")
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    if args.steps < 1:
        raise SystemExit(f"--steps {args.steps}: allowed an integer >= 1")
    comm = SleepingComm(MPI.COMM_WORLD) if args.sleep_waits else MPI.COMM_WORLD
    scene = scene_mod.load(scene_file(args.job), ["output.every_time=0", "output.every_steps=0", *args.sets])
    t0 = time.perf_counter()
    domain = make_domain(scene, comm)
    sim = Simulation(scene, domain)
    setup = {"traffic": _traffic(domain), "wall_s": time.perf_counter() - t0}
    diag_cls = for_scene(scene)
    diag = diag_cls(sim) if diag_cls is not None else None
    rec = StepRecorder(sim)
    for _ in range(WARM_STEPS):
        rec.step(diag)
    rec.rows.clear()
    for _ in range(args.steps):
        rec.step(diag)
    for _ in range(args.rebuilds):
        rec.step(diag, forced=True)
    mine = {"rank": comm.rank, "setup": setup, "steps": rec.rows}
    everyone = comm.gather(mine, root=0)
    n = comm.allreduce(sim.p.n_local)
    if comm.rank == 0:
        res = {"job": args.job, "sets": args.sets, "ranks": comm.size, "particles": int(n),
               "decomposition": domain.name if hasattr(domain, "name") else "serial", "steps": args.steps,
               "warm_steps": WARM_STEPS, "reach_over_dx": sim.reach / min(b["spacing"] for b in scene["bodies"]),
               "per_rank": everyone}
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(res))
        print(f"{args.job}: {n} particles on {comm.size} rank(s): {args.steps} steps counted -> {args.out}",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
