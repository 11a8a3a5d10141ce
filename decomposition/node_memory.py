"""What each node of an MPI run has in memory: the input of mpisph.solver.memory_estimate.check_memory."""
from __future__ import annotations

from mpi4py import MPI

from ..solver.memory_estimate import mem_available


def node_memory(comm) -> list[tuple[int, float | None]]:
    """[(ranks on the node, the node's MemAvailable in bytes or None), ...] for the nodes of the ranks of `comm`
    (one entry per rank, its node's): each node's first rank reads /proc/meminfo, every rank gets every entry.
    Collective."""
    node = comm.Split_type(MPI.COMM_TYPE_SHARED)
    try:
        here = (node.size, node.bcast(mem_available() if node.rank == 0 else None, root=0))
    finally:
        node.Free()
    return comm.allgather(here)
