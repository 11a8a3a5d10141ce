"""exact_sum over ranks: prints the hex bits of the result on rank 0.

Usage: mpiexec -n N python mpi_exact_sum.py N_ROWS SEED
The rows are `exact_sum_data` (the test imports it, hence mpi4py is imported in `main` only); rank r holds an
uneven, shuffled share of them.
"""
import sys

import numpy as np

from mpisph.decomposition import run_guarded


def exact_sum_data(n_rows: int, seed: int):
    """(n, 3) values spanning 16 decades with both signs, so the order of addition matters."""
    rng = np.random.default_rng(seed)
    return rng.choice([-1.0, 1.0], size=(n_rows, 3)) * 10.0 ** rng.uniform(-8, 8, size=(n_rows, 3))


def main() -> None:
    from mpi4py import MPI

    from mpisph.decomposition import MPIDomain

    comm = MPI.COMM_WORLD
    n_rows, seed = int(sys.argv[1]), int(sys.argv[2])
    values = exact_sum_data(n_rows, seed)
    mine = np.random.default_rng(seed + 1).integers(0, comm.Get_size() + 1, n_rows) % comm.Get_size() == comm.Get_rank()
    mine = np.random.default_rng(seed + 2 + comm.Get_rank()).permutation(np.flatnonzero(mine))  # any local order
    dom = MPIDomain(comm)
    total = dom.exact_sum(values[mine])
    scalar = dom.exact_sum(values[mine, 0])
    # the same sums in one reduction of two partials, twice over in another order
    batch = dom.exact_totals([dom.exact_partial(values[mine]), dom.exact_partial(values[mine, 0])])
    batch2 = dom.exact_totals([dom.exact_partial(values[mine[::-1], 0]), dom.exact_partial(values[mine[::-1]])])
    for a, b in ((batch[0], total), (batch[1], scalar), (batch2[0], scalar), (batch2[1], total)):
        if a.tobytes() != b.tobytes():
            raise AssertionError(f"exact_totals {a!r} differs from exact_sum {b!r}")
    if dom.is_root:
        print(total.tobytes().hex(), scalar.tobytes().hex(), flush=True)


if __name__ == "__main__":
    run_guarded(main)
