"""A NaN made by one step on one rank stops every rank with the same NonFiniteError.

Usage: mpiexec -n N python mpi_non_finite.py GID STEP LAST
Runs the default scene; the step that ends at STEP sets rho of particle GID to NaN on its owner. With LAST = 1 that
is the run's last step (only the closing check of `run` can find it). Rank 0 prints "non-finite ok <message>".
"""
import sys

import numpy as np

from mpisph.decomposition import run_guarded


def main() -> None:
    from mpi4py import MPI

    from mpisph.scene import reader as scene_mod
    from mpisph.app.run import make_domain
    from mpisph.jobs import scene_file
    from mpisph.solver.simulation import NonFiniteError, Simulation

    gid, step, last = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3] == "1"
    comm = MPI.COMM_WORLD
    scene = scene_mod.load(scene_file("default"), ["output.every_time=0"])
    sim = Simulation(scene, make_domain(scene, comm))
    integrate = sim.integrate

    def broken(s):
        dt = integrate(s)
        if s.step + 1 == step:  # advance counts the step after the integrator
            s.p.rho[np.flatnonzero(s.p.gid == gid)] = np.nan
        return dt

    sim.integrate = broken
    try:
        sim.run(max_steps=step if last else step + 10)
    except NonFiniteError as e:
        messages = comm.allgather(str(e))
        if len(set(messages)) != 1:
            raise RuntimeError(f"ranks disagree: {messages}")
        if sim.step != step:
            raise RuntimeError(f"raised after step {sim.step}, not at the start of step {step + 1}")
        if comm.rank == 0:
            print("non-finite ok", messages[0], flush=True)
        return
    raise RuntimeError("no NonFiniteError")


if __name__ == "__main__":
    run_guarded(main)
