"""Timing of decompose / build_halo / refresh (not a test): random 3D points in the unit sphere.

Usage: mpiexec -n N python mpi_halo_bench.py [N_TOTAL=30000] [METHOD=orb] [REPEATS=10]
reach = 2.5 * spacing with spacing = (volume / N_TOTAL)^(1/3). Prints per-phase times (max over ranks).
"""
import sys
import time

import numpy as np
from mpi4py import MPI

from mpisph.decomposition import MPIDomain, run_guarded
from mpisph.solver.particles import CORE_FIELDS, Particles


def main() -> None:
    comm = MPI.COMM_WORLD
    n_total = int(sys.argv[1]) if len(sys.argv) > 1 else 30000
    method = sys.argv[2] if len(sys.argv) > 2 else "orb"
    repeats = int(sys.argv[3]) if len(sys.argv) > 3 else 10
    rng = np.random.default_rng(0)
    x = rng.uniform(-1.0, 1.0, size=(3 * n_total, 3))
    x = x[np.einsum("ij,ij->i", x, x) < 1.0][:n_total]
    mine = np.arange(n_total)[comm.Get_rank()::comm.Get_size()]  # every rank starts with scattered points
    p = Particles.empty(3, len(mine), CORE_FIELDS + ("S", "rho0p", "K"))
    p.x[:] = x[mine]
    p.gid[:] = mine
    p.v[:] = rng.normal(size=(n_total, 3))[mine]
    spacing = (4.0 / 3.0 * np.pi / n_total) ** (1.0 / 3.0)
    reach = 2.5 * spacing
    dom = MPIDomain(comm, method=method)

    def timed(fn):
        comm.Barrier()
        t0 = time.perf_counter()
        out = fn()
        dt = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
        return out, dt

    p, t_first = timed(lambda: dom.decompose(p))
    t_dec = min(timed(lambda: dom.decompose(p))[1] for _ in range(repeats))
    halo = []
    for _ in range(repeats):
        g, dt = timed(lambda: dom.build_halo(p, reach))
        halo.append(dt)
    t_ref = min(timed(lambda: dom.refresh(g, ["x", "v", "rho", "h"]))[1] for _ in range(repeats))
    t_ref_all = min(timed(lambda: dom.refresh(g, g.names))[1] for _ in range(repeats))
    ghosts = comm.gather(len(g) - g.n_local)
    owned = comm.gather(g.n_local)
    if comm.Get_rank() == 0:
        print(f"{comm.Get_size()} ranks, {method}, N={n_total}, reach={reach:.4f} m, owned={owned}, ghosts={ghosts}, "
              f"fields={len(g.names)} ({sum(a[0].nbytes for a in g.arrays.values())} B/particle)")
        print(f"first decompose (boxes + migration of scattered points): {t_first * 1e3:.1f} ms")
        print(f"decompose (no movement, min of {repeats}): {t_dec * 1e3:.1f} ms")
        print(f"build_halo: min {min(halo) * 1e3:.1f} ms, median {np.median(halo) * 1e3:.1f} ms")
        print(f"refresh x,v,rho,h: {t_ref * 1e3:.2f} ms; refresh all {len(g.names)} fields: {t_ref_all * 1e3:.2f} ms")


if __name__ == "__main__":
    run_guarded(main, MPI.COMM_WORLD)
