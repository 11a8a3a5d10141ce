"""Write snapshots 0, 1, 2, ... of a large particle set until killed (serial when run without mpiexec).

usage: write_loop.py OUT_DIR N_PER_RANK
Stops by itself (status 3) after 40 snapshots, to bound the disk space if nobody kills it.
Snapshot k has step k and rho = 1000 + k + 1e-3 gid, x[:, 0] = 1e-6 gid, so a reader can check it. SIGTERM
raises SystemExit (status 143), as a solver's handler would, so the writer's clean-up path runs.
"""
import signal
import sys
from pathlib import Path

import numpy as np
from mpi4py import MPI

from mpisph.io import write_snapshot
from mpisph.solver.particles import CORE_FIELDS, Particles

signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(143))
comm = MPI.COMM_WORLD
rank, size = comm.Get_rank(), comm.Get_size()
out, n = Path(sys.argv[1]), int(sys.argv[2])
names = CORE_FIELDS + ("S",)
p = Particles.empty(3, n, names)
rng = np.random.default_rng(rank)
for k in ("v", "m", "h", "S"):
    p.arrays[k][...] = rng.normal(size=p.arrays[k].shape)
p.gid[:] = rank * n + np.arange(n)
p.x[:, 0] = 1e-6 * p.gid
base = 1e-3 * p.gid
k = 0
while k < 40:
    p.rho[:] = 1000.0 + k + base
    meta = dict(time=1e-3 * k, step=k, dt=1e-3, n_ranks=size, decomposition="test",
                scene_toml="[scene]\n", code_version="test")
    write_snapshot(out, k, p, meta, comm if size > 1 else None)
    if rank == 0:
        print(f"WROTE {k}", flush=True)
    k += 1
sys.exit(3)
