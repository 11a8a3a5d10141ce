"""Helpers shared by the MPI test scripts (run as `mpiexec -n N python mpi_<name>.py ...`)."""
from __future__ import annotations

import numpy as np
from mpi4py import MPI

from mpisph.solver.particles import Particles

NAMES = ("gid", "mat", "x", "v", "m", "h", "rho", "S", "boundary", "body")


def make_particles(gids: np.ndarray, dim: int, seed: int, shape: str = "cube") -> Particles:
    """Particles with every field a deterministic function of (gid, seed): independent of who creates them."""
    gids = np.asarray(gids, dtype=np.int64)
    p = Particles.empty(dim, len(gids), NAMES)
    for row, g in enumerate(gids):
        r = np.random.default_rng([seed, int(g)])
        if shape == "ball":
            while True:
                x = r.uniform(-1.0, 1.0, dim)
                if x @ x < 1.0:
                    break
        else:
            x = r.random(dim)
        p.x[row] = x
        p.v[row] = r.normal(size=dim)
        p.m[row] = r.uniform(0.5, 2.0)
        p.S[row] = r.normal(size=(dim, dim))
        p.mat[row] = r.integers(0, 3)
        p.boundary[row] = r.integers(0, 2)
        p.body[row] = r.integers(-1, 2)
    p.gid[:] = gids
    p.h[:] = 0.05
    p.rho[:] = 1000.0 + gids
    return p


def my_share(n_total: int, comm, seed: int) -> np.ndarray:
    """An uneven, shuffled share of gids 0..n_total-1 for this rank (rank 0 gets none when seed is odd)."""
    size, rank = comm.Get_size(), comm.Get_rank()
    owner = np.random.default_rng(seed).integers(0, size, n_total)
    if seed % 2 == 1 and size > 1:
        owner[owner == 0] = 1
    g = np.flatnonzero(owner == rank)
    return np.random.default_rng([seed, rank]).permutation(g).astype(np.int64)


def allgather_rows(comm, p: Particles, n: int | None = None) -> dict[str, np.ndarray]:
    """Rows [:n] (default owned) of every field from every rank, concatenated in rank order, plus 'src_rank'
    and 'src_index'."""
    n = p.n_local if n is None else n
    parts = comm.allgather({k: a[:n] for k, a in p.arrays.items()})
    out = {k: np.concatenate([q[k] for q in parts]) for k in p.names}
    out["src_rank"] = np.concatenate([np.full(len(q["gid"]), r) for r, q in enumerate(parts)])
    out["src_index"] = np.concatenate([np.arange(len(q["gid"])) for q in parts])
    return out


def check(cond, what: str) -> None:
    if not cond:
        raise AssertionError(f"rank {MPI.COMM_WORLD.Get_rank()}: {what}")
