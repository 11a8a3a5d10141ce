"""run_guarded: an exception on rank 1 only must end every rank (rank 0 waits in a barrier meanwhile).

Usage: mpiexec -n 2 python mpi_guarded.py   (expected: non-zero exit, 'mpisph: error: ' printed once)
"""
from mpi4py import MPI

from mpisph.decomposition import run_guarded


def main() -> None:
    comm = MPI.COMM_WORLD
    comm.Barrier()
    if comm.Get_rank() == 1:
        raise ValueError("deliberate failure on rank 1")
    comm.Barrier()  # never completes: rank 1 is gone
    print("rank 0 passed the barrier", flush=True)


if __name__ == "__main__":
    run_guarded(main, MPI.COMM_WORLD)
