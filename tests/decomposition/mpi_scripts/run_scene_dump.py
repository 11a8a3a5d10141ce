"""Run a scene for N steps on however many ranks mpiexec gives, gather by gid, save all fields to an .npz.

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
    sim.run(t_end=np.inf, max_steps=steps)
    g = sim.gather()
    tot = sim.totals()
    if dom.is_root:
        np.savez(out, t=sim.t, step=sim.step, momentum=tot["momentum"], **{k: g.arrays[k] for k in g.names})


run_guarded(main, __import__("mpi4py.MPI", fromlist=["MPI"]).COMM_WORLD)
