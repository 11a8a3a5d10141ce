"""The contract between the local solver and a domain layer, and its one-rank implementation.

The solver never imports mpi4py. It talks to a `Domain`:

- `decompose(p) -> Particles`: returns the particles this rank owns (migrating and rebalancing as needed);
  the result has no ghost rows.
- `build_halo(p, reach) -> Particles`: owned rows of `p` followed by ghost copies (all fields) of every foreign
  particle within distance `reach` (m) of this rank's domain. Ghost rows are valid for all fields right after
  this call. The exchange plan is kept until the next `build_halo`.
- `refresh(p, names, arrays=())`: overwrite the ghost rows of the named fields with the owners' current values
  (the owned rows must not have been reordered since `build_halo`). Fields not named stay as they were.
  `arrays`: (name, array) pairs of further C-contiguous float64 arrays with one row per row of `p` (the solver's
  stage arrays), whose ghost rows are overwritten alike, in the same message.
  Rows appended after the halo (wall mirrors, see `mpisph.solver.walls`) are left to their owner, the solver.
- `min(x)`, `max(x)`: global reductions of a float (exact, hence rank-count independent); `maxima(xs)`: the
  element-wise global maxima of a few floats in one reduction.
- `sum(x)`: global sum of a number or an array, for diagnostics and counts only (a float sum's order of
  addition depends on the rank count; integers are exact).
- `exact_sum(values)`: the column sums over all ranks of the rows of `values` (n,) or (n, ...), flat (length
  prod(shape[1:])): the exact sums, each rounded once (`mpisph.exact_sum`), so identical to the last bit on every
  rank and for every rank count.
- `exact_partial(values)` and `exact_totals(partials)`: the same sums in two halves, so that several of them (e.g.
  one per step) travel in one reduction: `exact_partial` makes this rank's accumulators without communicating,
  `exact_totals` reduces a list of them at once and returns each one's sums, the bits of `exact_sum`.
- `gather_owned(p) -> Particles | None`: all owned particles on the root rank (sorted by gid), None elsewhere.
- `bcast(obj)`: the root rank's `obj` on every rank; `barrier()`; `abort(code)`: end every rank (one failing rank
  must never leave the others waiting).
- `rank`, `size`, `is_root`, `name` (decomposition name for logs and snapshots), `timings` (s, keys 'migrate',
  'halo', 'wait'), `last_imbalance`, `n_rebalances`.
`build_halo` needs a `decompose` first.
"""
from __future__ import annotations

import numpy as np

from .. import exact_sum as exact
from ..exact_sum import exact_sum_local
from .particles import Particles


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

    def refresh(self, p: Particles, names, arrays=()) -> None:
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

    def exact_sum(self, values: np.ndarray) -> np.ndarray:
        return exact_sum_local(values)

    def exact_partial(self, values: np.ndarray) -> np.ndarray:
        return exact.accumulators(values)

    def exact_totals(self, partials: list[np.ndarray]) -> list[np.ndarray]:
        stacked = np.concatenate(partials) if partials else np.zeros((0, exact.WIDTH), dtype=np.int64)
        return split_totals(partials, stacked)

    def gather_owned(self, p: Particles) -> Particles:
        return p.owned().sorted_by_gid()

    def barrier(self) -> None:
        return None

    def bcast(self, obj):
        return obj

    def abort(self, code: int = 1) -> None:
        raise SystemExit(code)


def split_totals(partials: list[np.ndarray], reduced: np.ndarray) -> list[np.ndarray]:
    """The sums of each of `partials` from `reduced`, their accumulators stacked (and reduced over ranks)."""
    sums = exact.to_float(reduced)
    out, start = [], 0
    for a in partials:
        out.append(sums[start:start + len(a)])
        start += len(a)
    return out
