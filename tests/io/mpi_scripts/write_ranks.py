"""Each rank writes its particles (with ghost rows that must not be stored) as one snapshot.

usage: write_ranks.py OUT_DIR INDEX LAYOUT   (LAYOUT: default, virtual or mpio)
Rank r owns 5 + 3 r particles (rank 1 of 3 or more ranks owns none) and saves its owned rows to
OUT_DIR/input_rank_RRRR.npz for the test to compare with what is read back.
"""
import sys
from pathlib import Path

import numpy as np
from mpi4py import MPI

from mpisph.io import write_snapshot
from mpisph.solver.particles import CORE_FIELDS, Particles

comm = MPI.COMM_WORLD
rank, size = comm.Get_rank(), comm.Get_size()
out, index, layout = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
n = 0 if (size > 2 and rank == 1) else 5 + 3 * rank
names = CORE_FIELDS + ("S", "p", "rank", "boundary", "body")
rng = np.random.default_rng(100 + rank)
p = Particles.empty(3, n + 2, names)
for k in names:
    a = p.arrays[k]
    a[...] = rng.integers(-5, 5, a.shape) if a.dtype.kind == "i" else rng.normal(size=a.shape)
p.gid[:n] = rank * 1000 + rng.permutation(n)
p.rank[:] = rank
p.gid[n:] = -7  # ghost rows: must not be stored
p.rho[n:] = np.nan
p.n_local = n
np.savez(out / f"input_rank_{rank:04d}.npz", **{k: a[:n] for k, a in p.arrays.items()})
meta = dict(time=2.5e-4, step=index, dt=1.0e-7, n_ranks=size, decomposition="test-blocks",
            scene_toml='[scene]\nname = "round trip"\n', code_version="test")
path = write_snapshot(out, index, p, meta, comm, layout=None if layout == "default" else layout)
if rank == 0:
    print(path, flush=True)
