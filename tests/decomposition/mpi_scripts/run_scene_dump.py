"""Run a scene for N steps, gather by gid, save all fields to an .npz, with the totals and, per rank, the fewest
particles it owned after any step (`fewest_owned`: shows a domain emptying).

usage: run_scene_dump.py SCENE STEPS OUT.npz [section.key=value ...]
           one run on all the ranks mpiexec gives;
       run_scene_dump.py --plan PLAN.json
           many runs in one launch. PLAN is a list of phases run one after the other, each a list of runs
           {"scene", "steps", "out", "sets", "ranks"} and optionally "effect": "FILE.py:NAME", an effect (defined in
           a test module alone) registered for that run. A phase's runs are packed into rounds (largest first); in
           each round COMM_WORLD is split into one communicator per run (as `mpisph study` splits it into groups)
           and the ranks left over sleep, so 1, 2, ..., N ranks run in one launch, the way PyMPDATA-MPI's
           single-vs-multi-node tests do. Runs share a round only while their ranks fit on the cores: more would
           only oversubscribe them, and an oversubscribed MPI rank spins while it waits. (A first phase of one
           serial run per scene compiles each scene's kernels once, into numba's cache, before many ranks would
           compile them at once.) A run on 1 rank uses the serial domain, as `mpisph run` does on one rank.
"""
import json
import os
import sys
import time

import numpy as np

from mpisph.scene import reader as scene
from mpisph.decomposition import run_guarded
from mpisph.app.run import make_domain
from mpisph.solver.simulation import Simulation


def dump(path: str, steps: int, out: str, sets: list[str], comm) -> None:
    sc = scene.load(path, sets)
    dom = make_domain(sc, comm if comm.size > 1 else None)
    sim = Simulation(sc, dom)
    fewest = [sim.p.n_local]
    ledger = None
    if sc["diagnostics"]["energy_ledger"]:  # its entries are dumped too (exact sums: the same bits on any rank count)
        from mpisph.diagnostics.energy_ledger import EnergyLedger
        ledger = EnergyLedger(sim)

    def track(s):
        fewest[0] = min(fewest[0], s.p.n_local)
        if ledger is not None:
            ledger.update(s)

    sim.run(t_end=np.inf, max_steps=steps, callback=track)
    extra = {}
    if ledger is not None:
        res = ledger.result(sim)
        extra = {"ledger_work": np.array(list(res["work_by_channel_J"].values())),
                 "ledger_entries": np.array([res[k] for k in ("kinetic_J", "elastic_J", "dissipated_compaction_J",
                                                               "dissipated_shear_flow_J", "dissipated_viscous_J",
                                                               "interface_J", "residual_J")])}
    fewest_all = comm.gather(fewest[0], root=0)
    g = sim.gather()
    tot = sim.totals()
    counts = json.dumps(sim.counters()["effects"])
    if dom.is_root:
        np.savez(out, t=sim.t, step=sim.step, momentum=tot["momentum"], kinetic=tot["kinetic_energy"], counts=counts,
                 fewest_owned=np.array(fewest_all), **extra, **{k: g.arrays[k] for k in g.names})


def rounds(sizes: list[int], world: int, cores: int) -> list[list[int]]:
    """First-fit decreasing: the run indices of each round. Runs share a round while their ranks add up to at most
    `cores`; a run on more ranks than that has a round to itself (it needs at most `world` ranks)."""
    if max(sizes) > world:
        raise ValueError(f"a run on {max(sizes)} ranks needs mpiexec -n {max(sizes)} or more, got {world}")
    packed: list[tuple[int, list[int]]] = []
    for i in sorted(range(len(sizes)), key=lambda i: -sizes[i]):
        for k, (used, ids) in enumerate(packed):
            if used + sizes[i] <= cores:
                packed[k] = (used + sizes[i], ids + [i])
                break
        else:
            packed.append((sizes[i], [i]))
    return [ids for _, ids in packed]


def registered_effect(spec: str | None):
    """`mpisph.effects.registered` of the effect FILE.py:NAME (an effect defined in a test module alone), or a
    context that does nothing for None."""
    import contextlib
    import importlib

    from mpisph import effects
    if spec is None:
        return contextlib.nullcontext()
    path, name = spec.rsplit(":", 1)
    folder = os.path.dirname(os.path.abspath(path))
    # imported under its own name (numba's cache of its terms names that module), with tests/ on the path too
    for d in (os.path.dirname(folder), folder):
        if d not in sys.path:
            sys.path.insert(0, d)
    mod = importlib.import_module(os.path.splitext(os.path.basename(path))[0])
    return effects.registered(getattr(mod, name))


def wait_idle(comm) -> None:
    """A barrier that sleeps instead of spinning: ranks done with their round leave the cores to the others."""
    req = comm.Ibarrier()
    while not req.Test():
        time.sleep(0.005)


def run_phase(plan: list[dict], world) -> None:
    from mpi4py import MPI
    cores = world.bcast(len(os.sched_getaffinity(0)), root=0)
    for ids in rounds([r["ranks"] for r in plan], world.size, cores):
        first = np.cumsum([0] + [plan[i]["ranks"] for i in ids])
        mine = int(np.searchsorted(first, world.rank, side="right")) - 1
        color = mine if mine < len(ids) else MPI.UNDEFINED
        sub = world.Split(color, world.rank)
        if sub != MPI.COMM_NULL:
            r = plan[ids[mine]]
            t0 = time.perf_counter()
            try:
                with registered_effect(r.get("effect")):
                    dump(r["scene"], r["steps"], r["out"], r["sets"], sub)
            except Exception:  # name the run; run_guarded then prints the error and aborts every rank
                print(f"run_scene_dump: {r['out']} on {r['ranks']} ranks failed:", file=sys.stderr, flush=True)
                raise
            if sub.rank == 0:  # where a launch spends its time
                print(f"run_scene_dump: {r['out']} on {r['ranks']} ranks: {time.perf_counter() - t0:.1f} s", flush=True)
            sub.Free()
        wait_idle(world)


def main():
    from mpi4py import MPI
    if sys.argv[1] == "--plan":
        with open(sys.argv[2]) as f:
            for phase in json.load(f):
                run_phase(phase, MPI.COMM_WORLD)
    else:
        dump(sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4:], MPI.COMM_WORLD)


run_guarded(main, __import__("mpi4py.MPI", fromlist=["MPI"]).COMM_WORLD)
