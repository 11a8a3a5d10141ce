"""The contract between the local solver and a domain layer, and its one-rank implementation.

The solver never imports mpi4py. It talks to a `Domain`:

- `decompose(p) -> Particles`: returns the particles this rank owns (migrating and rebalancing as needed);
  the result has no ghost rows.
- `build_halo(p, reach) -> Particles`: owned rows of `p` followed by ghost copies (all fields) of every foreign
  particle within distance `reach` (m) of this rank's domain. Ghost rows are valid for all fields right after
  this call. The exchange plan is kept until the next `build_halo`.
- `refresh(p, names)`: overwrite the ghost rows of the named fields with the owners' current values
  (the owned rows must not have been reordered since `build_halo`). Fields not named stay as they were.
  Rows appended after the halo (wall mirrors, see `mpisph.walls`) are left to their owner, the solver.
- `min(x)`, `max(x)`: global reductions of a float (exact, hence rank-count independent).
- `sum(x)`: global float sum, for diagnostics only (order of addition depends on the rank count).
- `ordered_sum(keys, values)`: sum over all ranks of the rows of `values` (n, k), added in ascending order
  of the int64 `keys`; identical to the last bit on every rank and for every rank count.
- `gather_owned(p) -> Particles | None`: all owned particles on the root rank (sorted by gid), None elsewhere.
- `rank`, `size`, `is_root`, `name` (decomposition name for logs and snapshots), `timings` (s, keys 'migrate',
  'halo', 'wait'), `last_imbalance`, `n_rebalances`.
`build_halo` needs a `decompose` first; `ordered_sum` keys must be unique (gids).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .particles import Particles


def ordered_sum_local(keys: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Sum the rows of `values` in ascending `keys` order, one row after the other (bitwise reproducible)."""
    width = int(np.prod(values.shape[1:])) if values.ndim > 1 else 1
    order = np.argsort(keys, kind="stable")
    v = np.ascontiguousarray(values[order], dtype=np.float64).reshape(len(order), width)
    return _sequential_sum(v)


@njit(cache=True)
def _sequential_sum(v):
    """Column sums added row after row (np.sum's pairwise blocking would depend on the length)."""
    total = np.zeros(v.shape[1])
    for i in range(v.shape[0]):
        for k in range(v.shape[1]):
            total[k] += v[i, k]
    return total


class SerialDomain:
    """One rank, no halo: everything is owned."""

    name = "serial"
    rank = 0
    size = 1
    is_root = True
    last_imbalance = 1.0
    n_rebalances = 0

    def __init__(self):
        self.timings = {"migrate": 0.0, "halo": 0.0, "wait": 0.0}

    def decompose(self, p: Particles) -> Particles:
        return p.owned() if len(p) != p.n_local else p

    def build_halo(self, p: Particles, reach: float) -> Particles:
        return p.owned() if len(p) != p.n_local else p

    def refresh(self, p: Particles, names) -> None:
        return None

    def min(self, x: float) -> float:
        return float(x)

    def max(self, x: float) -> float:
        return float(x)

    def maxima(self, xs) -> np.ndarray:
        """Element-wise global maxima of a few numbers, in one reduction."""
        return np.asarray(xs, dtype=np.float64)

    def sum(self, x):
        return x

    def ordered_sum(self, keys: np.ndarray, values: np.ndarray) -> np.ndarray:
        return ordered_sum_local(keys, values)

    def gather_owned(self, p: Particles) -> Particles:
        return p.owned().sorted_by_gid()

    def barrier(self) -> None:
        return None

    def bcast(self, obj):
        return obj

    def abort(self, code: int = 1) -> None:
        raise SystemExit(code)
