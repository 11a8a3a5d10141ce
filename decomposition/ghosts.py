"""Box geometry and destinations: the owner box of a point and the ghost copies each rank must send.

Boxes are half-open [lo, hi) per axis with outer faces at -inf/+inf; `lo`, `hi` are (n_boxes, dim) arrays
(m). A particle owned by rank s is sent as a ghost to every other rank r whose box lies within distance `reach`
(m) of it: dist(x, box) = |max(lo - x, 0, x - hi)| <= reach (Euclidean, the closure of the box).
Pure numpy, no MPI.
"""
from __future__ import annotations

import numpy as np


def owner_of(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Index of the box holding each point (lo <= x < hi on every axis), -1 for none (e.g. NaN positions)."""
    owner = np.full(len(x), -1, dtype=np.int64)
    for r in range(len(lo)):
        inside = np.all((x >= lo[r]) & (x < hi[r]), axis=1)
        owner[inside] = r
    return owner


def box_point_distance(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Euclidean distance (m) from each point of `x` (n, dim) to the box [lo, hi) (0 inside; inf faces allowed)."""
    gap = np.maximum(np.maximum(lo - x, x - hi), 0.0)
    return np.sqrt(np.sum(gap * gap, axis=1))


def box_box_distance(lo_a: np.ndarray, hi_a: np.ndarray, lo_b: np.ndarray, hi_b: np.ndarray) -> float:
    """Smallest distance (m) between the closures of two boxes (0 when they touch or overlap)."""
    gap = np.maximum(np.maximum(lo_b - hi_a, lo_a - hi_b), 0.0)
    return float(np.sqrt(np.sum(gap * gap)))


def depth_inside(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Distance (m) from each point to the nearest face of its box; negative when the point is outside."""
    return np.min(np.minimum(x - lo, hi - x), axis=1) if len(x) else np.zeros(0)


def ghost_send_lists(x: np.ndarray, lo: np.ndarray, hi: np.ndarray, rank: int, reach: float) -> list[np.ndarray]:
    """For each box r, the ascending indices of this rank's points `x` within `reach` of box r (none for r = rank).

    A point deeper than `reach` inside its own box is farther than `reach` from every other box (the boxes are
    disjoint), so only the shell near the faces is tested against the other boxes.
    """
    n_boxes = len(lo)
    empty = np.zeros(0, dtype=np.int64)
    depth = depth_inside(x, lo[rank], hi[rank])
    cand = np.flatnonzero(depth <= reach)
    all_inside = bool(np.all(depth >= 0.0))
    xc = x[cand]
    out = []
    for r in range(n_boxes):
        if r == rank or len(cand) == 0:
            out.append(empty)
            continue
        if all_inside and box_box_distance(lo[rank], hi[rank], lo[r], hi[r]) > reach:
            out.append(empty)
            continue
        out.append(cand[box_point_distance(xc, lo[r], hi[r]) <= reach].astype(np.int64))
    return out
