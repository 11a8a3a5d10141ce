"""Run a scene for N steps on however many ranks mpiexec gives, gather by gid, save all fields to an .npz, with
the totals and, per rank, the fewest particles it owned after any step (`fewest_owned`: shows a domain emptying).

usage: run_scene_dump.py SCENE STEPS OUT.npz [section.key=value ...]
"""
import sys

import numpy as np

from mpisph import scene
from mpisph.decomposition import run_guarded
from mpisph.run import make_domain
from mpisph.simulation import Simulation


def main():
    from mpi4py import MPI
    comm = MPI.COMM_WORLD
    path, steps, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    sc = scene.load(path, sys.argv[4:])
    dom = make_domain(sc, comm if comm.size > 1 else None)
    sim = Simulation(sc, dom)
    fewest = [sim.p.n_local]

    def track(s):
        fewest[0] = min(fewest[0], s.p.n_local)

    sim.run(t_end=np.inf, max_steps=steps, callback=track)
    fewest_all = comm.gather(fewest[0], root=0)
    g = sim.gather()
    tot = sim.totals()
    if dom.is_root:
        np.savez(out, t=sim.t, step=sim.step, momentum=tot["momentum"], kinetic=tot["kinetic_energy"],
                 fewest_owned=np.array(fewest_all), **{k: g.arrays[k] for k in g.names})


run_guarded(main, __import__("mpi4py.MPI", fromlist=["MPI"]).COMM_WORLD)
