"""SIGTERM and SIGINT held back while a snapshot is written, then delivered (`write_snapshot`).

A Python handler that raises, run inside h5py's clean-up callbacks, would have its exception swallowed and the
run go on; holding the signal until the snapshot is published lets a batch system's SIGTERM end the run with a
finished snapshot. A second such signal acts at once.
"""
from __future__ import annotations

import signal
import threading
from contextlib import contextmanager


@contextmanager
def signals_deferred(signums=(signal.SIGTERM, signal.SIGINT)):
    """Hold back `signums` while the block runs; deliver them, once each, when it ends."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.getsignal(s) for s in signums}
    old = {s: h for s, h in old.items() if h is not None}  # None: installed outside Python, leave it
    pending: list[int] = []

    def restore() -> None:
        for s, h in old.items():
            signal.signal(s, h)

    def hold(signum, frame) -> None:
        if signum in pending:  # asked twice: stop waiting
            restore()
            signal.raise_signal(signum)
        pending.append(signum)

    for s in old:
        signal.signal(s, hold)
    try:
        yield
    finally:
        restore()
        for s in pending:
            signal.raise_signal(s)
