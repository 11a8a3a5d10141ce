"""Halo = brute force: each rank's ghosts are exactly the foreign particles within `reach` of its box.

Usage: mpiexec -n N python mpi_ghosts.py DIM METHOD SEED   (prints 'ghosts ok <n ghosts>' on rank 0)
Checks ghost gids and order (source rank, source index), all ghost fields bitwise equal to the owner's rows,
that owned rows are untouched, and that the domain's traffic counts (`decomposition.traffic`) are what the halo and
a refresh of x moved: over all ranks, the bytes sent are the ghosts received times the row's (or x's) bytes, and
the messages the (source, destination) rank pairs with at least one ghost.
"""
import sys

import numpy as np
from mpi4py import MPI

from mpi_common import allgather_rows, check, make_particles, my_share
from mpisph.decomposition import MPIDomain, run_guarded


def clip_distance(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Distance to the box via the nearest point of its closure (independent of ghosts.box_point_distance)."""
    return np.linalg.norm(x - np.clip(x, lo, hi), axis=1)


def main() -> None:
    comm = MPI.COMM_WORLD
    dim, method, seed = int(sys.argv[1]), sys.argv[2], int(sys.argv[3])
    rank = comm.Get_rank()
    n_total = 900 if dim == 2 else 1500
    dom = MPIDomain(comm, method=method)
    p = dom.decompose(make_particles(my_share(n_total, comm, seed), dim, seed, shape="ball"))
    reach = 2.5 * (np.pi / n_total) ** (1 / dim)
    g = dom.build_halo(p, reach)
    check(g.n_local == p.n_local, "n_local changed")
    for k in p.names:
        check(np.array_equal(g.arrays[k][: p.n_local], p.arrays[k]), f"owned {k} changed")
    everyone = allgather_rows(comm, p)
    lo, hi = dom.boxes
    near = (clip_distance(everyone["x"], lo[rank], hi[rank]) <= reach) & (everyone["src_rank"] != rank)
    expect = np.flatnonzero(near)  # already ordered by (source rank, source index)
    check(np.array_equal(g.gid[g.n_local:], everyone["gid"][expect]),
          f"ghost gids differ: got {len(g) - g.n_local}, expected {len(expect)}")
    for k in p.names:
        check(np.array_equal(g.arrays[k][g.n_local:], everyone[k][expect]), f"ghost field {k} differs")
        check(g.arrays[k].dtype == p.arrays[k].dtype, f"dtype of {k} changed")
    n_ghosts = comm.allreduce(len(g) - g.n_local)
    check(n_ghosts > 0, "no ghosts at all: the test is vacuous")
    row_bytes = sum(a.dtype.itemsize * int(np.prod(a.shape[1:])) for a in p.arrays.values())
    links = comm.allreduce(len(np.unique(everyone["src_rank"][expect])))  # ranks this rank receives ghosts from
    halo = dom.traffic.as_dict()["halo"]
    check(halo["calls"] == 1, f"halo calls {halo['calls']}, expected 1")
    check(comm.allreduce(halo["bytes"]) == n_ghosts * row_bytes, "halo bytes sent differ from the ghosts' rows")
    check(comm.allreduce(halo["messages"]) == links, "halo messages differ from the rank pairs with ghosts")
    dom.refresh(g, "x")
    ref = dom.traffic.as_dict()["refresh"]
    check(comm.allreduce(ref["bytes"]) == n_ghosts * 8 * dim, "refresh bytes differ from the ghosts' x")
    check(comm.allreduce(ref["messages"]) == links and ref["calls"] == 1, "refresh messages or calls differ")
    if rank == 0:
        print(f"ghosts ok {n_ghosts}", flush=True)


if __name__ == "__main__":
    run_guarded(main, MPI.COMM_WORLD)
