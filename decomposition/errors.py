"""Entry-point guard for MPI runs: an exception on one rank must not leave the other ranks hanging.

An uncaught exception ends only its own rank; the others block forever in their next collective. `run_guarded`
prints the one-line message from the failing rank and calls `comm.Abort(1)`, which ends every rank, so mpiexec
exits non-zero. mpi4py is imported only when no communicator is passed. The line is `mpisph.errors.error_line`,
the same as the command line's.
"""
from __future__ import annotations

import os
import sys
import traceback
from typing import Callable

from mpisph.errors import error_line


def run_guarded(fn: Callable[[], object], comm=None):
    """Return `fn()`; on any exception print `error_line` to stderr (this rank only) and `comm.Abort(1)`.

    `comm` defaults to MPI.COMM_WORLD. Ranks failing at the same time each print their own line.
    MPISPH_TRACEBACK=1 prints the traceback first. `SystemExit` with code 0/None passes through; another
    integer code aborts with that code, a message code is printed as the error.
    """
    if comm is None:
        from mpi4py import MPI

        comm = MPI.COMM_WORLD
    try:
        return fn()
    except SystemExit as exc:
        if exc.code in (None, 0):
            raise
        if isinstance(exc.code, int):
            comm.Abort(exc.code)
        else:
            print(error_line(exc), file=sys.stderr, flush=True)
            comm.Abort(1)
    except BaseException as exc:  # noqa: BLE001 - any failure must take all ranks down
        if os.environ.get("MPISPH_TRACEBACK"):
            traceback.print_exc()
        print(error_line(exc), file=sys.stderr, flush=True)
        comm.Abort(1)


def all_arrived(comm, timeout: float = 30.0) -> bool:
    """True once every rank of `comm` has called this (a non-blocking barrier, polled), False after `timeout` s.

    Ranks that all raised the same error (`is_collective`) can then end normally, each with exit code 1: nothing
    is left waiting, and the line rank 0 printed is not cut off, as an `Abort` can cut off output that the MPI
    launcher has not forwarded yet. A rank that never arrives makes the others abort after `timeout`."""
    import time
    req = comm.Ibarrier()
    end = time.monotonic() + timeout
    while not req.Test():
        if time.monotonic() > end:
            return False
        time.sleep(0.005)
    return True


def is_collective(e: BaseException) -> bool:
    """Errors that every rank raises together (bad input, global checks, an error marked `collective`, as the
    snapshot writers' gathered ones): printed by rank 0 only."""
    from mpisph.errors import ConfigError
    from mpisph.solver.simulation import NonFiniteError
    from mpisph.solver.timestep import StepCollapse
    marked = getattr(e, "collective", False) is True
    return marked or isinstance(e, (ConfigError, NonFiniteError, StepCollapse, FileNotFoundError))
