"""Slab decomposition: space cut by planes normal to one axis into one slab per rank, rank r the r-th along it.

The planes are the weighted quantiles of the ORB rule (`orb.py`) with the axis held fixed: the rank range is
bisected n -> n // 2, n - n // 2 and each cut lies at the weighted quantile n_left / n of its node, so slab r
holds about 1 / n of the total work. 'auto' takes the axis of largest global extent of the positions (m).
"""
from __future__ import annotations

import numpy as np

from .orb import Reduce, bisect_boxes, serial_boxes

AXIS_NAMES = "xyz"


def parse_axis(axis) -> int | str:
    """0, 1, 2, 'x', 'y', 'z' -> int; 'auto' stays 'auto'."""
    if isinstance(axis, str):
        if axis == "auto":
            return axis
        if axis in ("x", "y", "z"):
            return AXIS_NAMES.index(axis)
    elif isinstance(axis, (int, np.integer)) and not isinstance(axis, bool) and 0 <= axis <= 2:
        return int(axis)
    raise ValueError(f"axis = {axis!r}: allowed 0, 1, 2, 'x', 'y', 'z' or 'auto'")


def longest_axis(x: np.ndarray, reduce: Reduce) -> int:
    """Axis of largest global extent of the points `x` (m, dim) of all ranks (lowest index on ties; 0 if none)."""
    dim = x.shape[1]
    bb = np.full(2 * dim, np.inf)
    if len(x):
        bb[:dim] = x.min(axis=0)
        bb[dim:] = -x.max(axis=0)
    bb = reduce.min(bb)
    ext = -bb[dim:] - bb[:dim]
    return int(np.argmax(ext)) if np.all(np.isfinite(ext)) else 0


def slab_boxes(x: np.ndarray, w: np.ndarray, n_ranks: int, reduce: Reduce, axis: int | str = "auto"):
    """Collective slab boxes (lo, hi), each (n_ranks, dim), and the axis used."""
    axis = parse_axis(axis)
    if axis == "auto":
        axis = longest_axis(x, reduce)
    if axis >= x.shape[1]:
        raise ValueError(f"axis = {axis!r}: allowed 0 .. {x.shape[1] - 1} in {x.shape[1]}D")
    lo, hi = bisect_boxes(x, w, n_ranks, reduce, axis=axis)
    return lo, hi, axis


def serial_slab_boxes(x: np.ndarray, w: np.ndarray, n_ranks: int, axis: int):
    """Reference slab boxes of all points on one process (sort-based), for tests."""
    return serial_boxes(x, w, n_ranks, axis=axis)


def slab_planes(lo: np.ndarray, hi: np.ndarray, axis: int) -> np.ndarray:
    """The n - 1 interior planes of slab boxes, ascending (slab r is [planes[r-1], planes[r]))."""
    return hi[:-1, axis].copy()
