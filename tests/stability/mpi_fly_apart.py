"""Run a scene for N steps on the ranks mpiexec gives; save the gathered fields and, per rank, the fewest particles
it owned after any step (to show that a rank's domain emptied).

usage: mpi_fly_apart.py SCENE STEPS OUT.npz [section.key=value ...]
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
    fewest = sim.p.n_local
    while sim.step < steps:
        sim.advance()
        fewest = min(fewest, sim.p.n_local)
    fewest_all = comm.gather(fewest, root=0)
    g = sim.gather()
    tot = sim.totals()
    if dom.is_root:
        np.savez(out, t=sim.t, step=sim.step, momentum=tot["momentum"], kinetic=tot["kinetic_energy"],
                 fewest=np.array(fewest_all), **{k: g.arrays[k] for k in g.names})


run_guarded(main, __import__("mpi4py.MPI", fromlist=["MPI"]).COMM_WORLD)
