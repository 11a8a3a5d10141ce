"""The history of a diagnostic that a snapshot keeps, so that a resumed run reports the whole run.

A diagnostic lists in `RESUMED` the attributes that hold what it has seen so far (initial values taken at
t = 0, time series, extrema, event times). `state(sim)` (collective: every rank calls it together) returns
them as plain JSON values; `restore(state)` puts them back after the diagnostic was built on the resumed state.
Floats go through JSON by their shortest repr, which reads back to the same bits.
"""
from __future__ import annotations

import numpy as np


def plain(v):
    """`v` with numpy scalars, arrays and tuples made JSON values (floats exact; inf and nan kept)."""
    if isinstance(v, np.ndarray):
        return [plain(x) for x in v.tolist()]
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v)
    if v is None or isinstance(v, str):
        return v
    raise TypeError(f"diagnostic state value {v!r} is not a number, string, list or None")


class Resumable:
    """Mixin: `state` / `restore` of the attributes named in RESUMED (see the module docstring)."""

    RESUMED: tuple[str, ...] = ()

    def before_state(self, sim) -> None:
        """Collective hook run before `state` reads the attributes (e.g. reduce pending sums)."""

    def state(self, sim) -> dict:
        self.before_state(sim)
        return {k: plain(getattr(self, k)) for k in self.RESUMED}

    def restore(self, state: dict) -> None:
        missing = [k for k in self.RESUMED if k not in state]
        if missing:
            raise ValueError(f"{type(self).__name__}: stored diagnostic state lacks {', '.join(missing)}")
        for k in self.RESUMED:
            setattr(self, k, state[k])
