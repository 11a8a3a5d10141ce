"""ordered_sum over ranks: prints the hex bits of the result on rank 0.

Usage: mpiexec -n N python mpi_ordered_sum.py N_ROWS SEED
The rows are `ordered_sum_data` (the test imports it, hence mpi4py is imported in `main` only); rank r holds an
uneven, unsorted share of them.
"""
import sys

import numpy as np

from mpisph.decomposition import run_guarded


def ordered_sum_data(n_rows: int, seed: int):
    """Keys (a permutation of 0..n-1) and (n, 3) values spanning 16 decades, so the order of addition matters."""
    rng = np.random.default_rng(seed)
    keys = rng.permutation(n_rows).astype(np.int64)
    values = rng.choice([-1.0, 1.0], size=(n_rows, 3)) * 10.0 ** rng.uniform(-8, 8, size=(n_rows, 3))
    return keys, values


def main() -> None:
    from mpi4py import MPI

    from mpisph.decomposition import MPIDomain

    comm = MPI.COMM_WORLD
    n_rows, seed = int(sys.argv[1]), int(sys.argv[2])
    keys, values = ordered_sum_data(n_rows, seed)
    mine = np.random.default_rng(seed + 1).integers(0, comm.Get_size() + 1, n_rows) % comm.Get_size() == comm.Get_rank()
    dom = MPIDomain(comm)
    total = dom.ordered_sum(keys[mine], values[mine])
    scalar = dom.ordered_sum(keys[mine], values[mine, 0])
    if dom.is_root:
        print(total.tobytes().hex(), scalar.tobytes().hex(), flush=True)


if __name__ == "__main__":
    run_guarded(main)
