"""Parallel ORB and slab cuts equal the serial (sort-based) reference on the gathered points, on every rank.

Usage: mpiexec -n N python mpi_cuts.py SEED   (prints 'cuts ok <count>' on rank 0)
"""
import sys

import numpy as np
from mpi4py import MPI

from mpi_common import check
from mpisph.decomposition import MPIDomain, run_guarded
from mpisph.decomposition.domain import CommReduce
from mpisph.decomposition.orb import bisect_boxes, quantize_weights, serial_boxes
from mpisph.decomposition.slab import serial_slab_boxes, slab_boxes
from mpisph.solver.particles import Particles


def same_everywhere(comm, a: np.ndarray) -> bool:
    return all(np.array_equal(b, a) for b in comm.allgather(a))


def main() -> None:
    comm = MPI.COMM_WORLD
    seed = int(sys.argv[1])
    rank = comm.Get_rank()
    rng = np.random.default_rng([seed, rank])
    n_checked = 0
    for dim in (2, 3):
        # uneven counts, rank 0 empty for odd seeds; some repeated coordinates
        n = 0 if (rank == 0 and seed % 2) else int(rng.integers(20, 200))
        x = rng.normal(size=(n, dim)) * np.array([3.0, 1.0, 0.5][:dim])
        x[: n // 4, 0] = np.round(x[: n // 4, 0])
        w_int = rng.integers(0, 7, n).astype(np.int64)
        x_all = np.concatenate(comm.allgather(x)).reshape(-1, dim)
        w_all = np.concatenate(comm.allgather(w_int)).astype(np.int64)
        red = CommReduce(comm)
        for n_boxes in (2, 3, 5, 6, 7):
            lo, hi = bisect_boxes(x, w_int, n_boxes, red)
            rlo, rhi = serial_boxes(x_all, w_all, n_boxes)
            check(np.array_equal(lo, rlo) and np.array_equal(hi, rhi), f"orb {dim}D n={n_boxes} differs from serial")
            check(same_everywhere(comm, lo) and same_everywhere(comm, hi), "orb boxes differ between ranks")
            for axis in range(dim):
                slo, shi, a = slab_boxes(x, w_int, n_boxes, red, axis)
                rlo, rhi = serial_slab_boxes(x_all, w_all, n_boxes, axis)
                check(a == axis and np.array_equal(slo, rlo) and np.array_equal(shi, rhi), "slab differs from serial")
            n_checked += 1 + dim
        # through MPIDomain with float weights (scaled to integer work units)
        p = Particles.empty(dim, n, ("gid", "x", "m"))
        p.x[:] = x
        p.gid[:] = np.arange(n) + 1000 * rank
        for method in ("orb", "slab"):
            dom = MPIDomain(comm, method=method, weights_fn=lambda q: 1.0 + np.abs(q.x[:, 0]))
            dom.decompose(p)
            w_loc = 1.0 + np.abs(x[:, 0])
            w_max = max(comm.allgather(float(w_loc.max()) if n else 0.0))
            wq_all = quantize_weights(np.concatenate(comm.allgather(w_loc)), w_max, False)
            axis = None
            if method == "slab":
                ext = x_all.max(axis=0) - x_all.min(axis=0)
                axis = int(np.argmax(ext))
                check(dom.name == "slab-" + "xyz"[axis], f"slab name {dom.name}")
            rlo, rhi = serial_boxes(x_all, wq_all, comm.Get_size(), axis=axis)
            check(np.array_equal(dom.boxes[0], rlo) and np.array_equal(dom.boxes[1], rhi),
                  f"MPIDomain {method} boxes differ from serial")
            n_checked += 1
    for bad, key in ((dict(method="kd"), "method"), (dict(rebalance_threshold=0.9), "rebalance_threshold"),
                     (dict(axis=3), "axis"), (dict(weights_fn=1.0), "weights_fn")):
        try:
            MPIDomain(comm, **bad)
        except ValueError as exc:
            check(str(exc).startswith(key), f"message {exc} does not name {key}")
        else:
            check(False, f"MPIDomain accepted {bad}")
    if rank == 0:
        print(f"cuts ok {n_checked}", flush=True)


if __name__ == "__main__":
    run_guarded(main, MPI.COMM_WORLD)
