"""MPI domain decomposition for mpisph: ORB or slab boxes, particle migration, halos and global reductions.

The only part of mpisph that imports mpi4py. `MPIDomain` (domain.py) implements the `mpisph.solver.domain` contract;
the box logic (orb.py, slab.py, ghosts.py) is pure numpy and importing it does not start MPI: `MPIDomain` is loaded on
first access, `run_guarded` (errors.py) imports mpi4py only when called without a communicator.
"""
from __future__ import annotations

from mpisph.errors import error_line

from .errors import run_guarded

__all__ = ["MPIDomain", "run_guarded", "error_line"]


def __getattr__(name: str):
    if name == "MPIDomain":
        from .domain import MPIDomain

        return MPIDomain
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
