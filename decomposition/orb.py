"""Orthogonal recursive bisection (ORB): one axis-aligned box per rank, cut at weighted quantiles.

A node owning `n` ranks is split into `n_left = n // 2` and `n_right = n - n_left` ranks by a plane
x_a = c: points with x_a < c go left, the others right (half-open boxes [lo, hi), outer faces at -inf/+inf).
The axis `a` is the one of largest extent of the node's particles (or a fixed axis: slabs, `slab.py`).

The cut is a weighted quantile. With integer weights w (work units), node weight W and target
T = ceil(n_left * W / n), let u be the first sorted coordinate whose cumulative weight reaches T. The left side
takes either all points with x_a <= u or all with x_a < u, whichever puts its weight closer to n_left * W / n
(ties: <= u). The plane lies halfway between u and the neighbouring coordinate on the other side, so no point sits
on it. `split_sorted` is this definition on sorted data (the serial reference); `bisect_boxes` computes the same
cuts when each rank holds only its own points, using a few global reductions per tree level: weighted histograms
of an order-preserving integer key of the coordinate, narrowed until one value is left. Integer weights make the
sums exact, so every rank and every reduction order gives bit-identical cuts.

Units: positions in m, weights dimensionless (work per particle, e.g. neighbour count).
"""
from __future__ import annotations

from typing import Protocol

import numpy as np

_SIGN = np.int64(0x7FFFFFFFFFFFFFFF)
_IMAX = np.iinfo(np.int64).max
_N_BINS = 256  # histogram bins per narrowing round: at most 8 rounds for a 64-bit key
_INT_WEIGHT_MAX = 2.0**31  # integer weights up to this are used as they are
_WEIGHT_UNITS = 2.0**20  # otherwise the largest weight is mapped to this many units


class Reduce(Protocol):
    """Element-wise global reductions over ranks, returning new arrays (identical on every rank)."""

    def sum(self, a: np.ndarray) -> np.ndarray: ...

    def min(self, a: np.ndarray) -> np.ndarray: ...


class SerialReduce:
    """The one-rank `Reduce`: the local data are the global data."""

    def sum(self, a: np.ndarray) -> np.ndarray:
        return np.array(a, copy=True)

    def min(self, a: np.ndarray) -> np.ndarray:
        return np.array(a, copy=True)


def float_key(y: np.ndarray) -> np.ndarray:
    """Order-preserving int64 key of float64 values (-0.0 and +0.0 share the key 0)."""
    bits = np.ascontiguousarray(y, dtype=np.float64).view(np.int64)
    return np.where(bits >= 0, bits, -(bits & _SIGN))


def key_float(k) -> float:
    """Inverse of `float_key` for one key."""
    k = int(k)
    bits = k if k >= 0 else (-k) | (1 << 63)
    return float(np.array([bits], dtype=np.uint64).view(np.float64)[0])


def weight_stats(w: np.ndarray) -> tuple[float, bool, bool]:
    """Local (max weight, all weights integer-valued, all weights finite and >= 0)."""
    w = np.asarray(w, dtype=np.float64)
    ok = bool(np.all(np.isfinite(w)) and np.all(w >= 0.0))
    if len(w) == 0 or not ok:
        return 0.0, True, ok
    return float(w.max()), bool(np.all(w == np.rint(w))), ok


def quantize_weights(w: np.ndarray, w_max: float, all_integer: bool) -> np.ndarray:
    """Integer work units of the weights; `w_max` and `all_integer` are global (see `weight_stats`).

    Integer weights up to 2^31 are kept exactly; others are scaled so the largest is 2^20 units (relative
    resolution 1e-6, ample for load balance) and sums stay below 2^63 for up to 8e12 particles.
    """
    w = np.asarray(w, dtype=np.float64)
    if all_integer and w_max <= _INT_WEIGHT_MAX:
        return w.astype(np.int64)
    if w_max <= 0.0:
        return np.zeros(len(w), dtype=np.int64)
    return np.rint(w * (_WEIGHT_UNITS / w_max)).astype(np.int64)


def midpoint(a: float, b: float) -> float:
    """A value m with a < m <= b, halfway when representable (a < b, both finite)."""
    m = a + (0.5 * b - 0.5 * a)  # halves first: b - a may overflow
    return m if a < m <= b else b


def empty_cut(lo: float, hi: float) -> float:
    """Cut of a node with no particles: the middle of its box, or its finite face, or 0."""
    if np.isfinite(lo) and np.isfinite(hi):
        return midpoint(lo, hi) if lo < hi else lo
    if np.isfinite(hi):
        return float(hi)
    if np.isfinite(lo):
        return float(lo)
    return 0.0


def choose_cut(u: float, prev: float | None, nxt: float | None, w_lt: int, w_le: int, w_tot: int,
               n_left: int, n: int) -> float:
    """The plane for crossing value `u` (see module docstring); `prev`/`nxt`: nearest values below/above u."""
    include = abs(n * w_le - n_left * w_tot) <= abs(n * w_lt - n_left * w_tot)
    if include and nxt is not None:
        return midpoint(u, nxt)
    if prev is not None:
        return midpoint(prev, u)
    return float(u)


def split_sorted(y: np.ndarray, w: np.ndarray, n_left: int, n: int) -> float:
    """Serial definition of the cut of coordinates `y` (>= 1 point) with integer weights `w` (total > 0)."""
    order = np.argsort(y, kind="stable")
    ys, ws = y[order], np.asarray(w, dtype=np.int64)[order]
    w_tot = int(ws.sum())
    target = -(-(n_left * w_tot) // n)
    k = int(np.searchsorted(np.cumsum(ws), target, side="left"))
    u = ys[k]
    below, above = ys < u, ys > u
    w_lt, w_le = int(ws[below].sum()), int(ws[~above].sum())
    prev = float(ys[below].max()) if below.any() else None
    nxt = float(ys[above].min()) if above.any() else None
    return choose_cut(float(u), prev, nxt, w_lt, w_le, w_tot, n_left, n)


def _node_axis(ext: np.ndarray, fixed: int | None) -> int:
    return int(np.argmax(ext)) if fixed is None else fixed


def serial_boxes(x: np.ndarray, w: np.ndarray, n_ranks: int, axis: int | None = None):
    """Reference ORB (or slab when `axis` is given) of all points on one process, by sorting.

    Returns (lo, hi), each (n_ranks, dim): rank r owns [lo[r], hi[r]).
    """
    dim = x.shape[1]
    lo = np.full((n_ranks, dim), -np.inf)
    hi = np.full((n_ranks, dim), np.inf)
    w = np.asarray(w, dtype=np.int64)

    def split(idx: np.ndarray, first: int, n: int) -> None:
        if n == 1:
            return
        n_left = n // 2
        if len(idx) == 0:
            a = _node_axis(hi[first] - lo[first], axis)
            cut = empty_cut(lo[first, a], hi[first, a])
        else:
            xs = x[idx]
            a = _node_axis(xs.max(axis=0) - xs.min(axis=0), axis)
            ws = w[idx] if w[idx].sum() > 0 else np.ones(len(idx), dtype=np.int64)
            cut = split_sorted(xs[:, a], ws, n_left, n)
        hi[first:first + n_left, a] = cut
        lo[first + n_left:first + n, a] = cut
        left = x[idx, a] < cut
        split(idx[left], first, n_left)
        split(idx[~left], first + n_left, n - n_left)

    split(np.arange(len(x)), 0, n_ranks)
    return lo, hi


def bisect_boxes(x: np.ndarray, w: np.ndarray, n_ranks: int, reduce: Reduce, axis: int | None = None):
    """Parallel ORB (slab when `axis` is given): this rank's points `x` (m, dim), integer weights `w` (m,).

    Collective: every rank calls it with its own points and the same `n_ranks`, `axis`. Returns (lo, hi),
    each (n_ranks, dim), identical on all ranks and equal to `serial_boxes` of the union of the points.
    """
    dim = x.shape[1]
    lo = np.full((n_ranks, dim), -np.inf)
    hi = np.full((n_ranks, dim), np.inf)
    w = np.asarray(w, dtype=np.int64)
    nodes = [(0, n_ranks)] if n_ranks > 1 else []  # (first rank, rank count) of the nodes still to split
    node_of = np.zeros(len(x), dtype=np.int64)  # index into `nodes`, -1 once in a leaf
    while nodes:
        cuts, axes = _split_level(x, w, node_of, nodes, lo, hi, reduce, axis)
        children, child_of = [], np.full((len(nodes), 2), -1, dtype=np.int64)
        for i, (first, n) in enumerate(nodes):
            n_left, a = n // 2, axes[i]
            hi[first:first + n_left, a] = cuts[i]
            lo[first + n_left:first + n, a] = cuts[i]
            for side, (f, k) in enumerate(((first, n_left), (first + n_left, n - n_left))):
                if k > 1:
                    child_of[i, side] = len(children)
                    children.append((f, k))
        sel = np.flatnonzero(node_of >= 0)
        s = node_of[sel]
        right = x[sel, np.asarray(axes, dtype=np.int64)[s]] >= np.asarray(cuts)[s]
        node_of = np.full(len(x), -1, dtype=np.int64)
        node_of[sel] = child_of[s, right.astype(np.int64)]
        nodes = children
    return lo, hi


def _split_level(x, w, node_of, nodes, lo, hi, reduce: Reduce, axis):
    """Cuts and axes of all `nodes` of one tree level (a fixed number of collective reductions per round)."""
    m, dim = len(nodes), x.shape[1]
    sel = np.flatnonzero(node_of >= 0)
    slot, xs = node_of[sel], x[sel]
    # node weight, count and bounding box of its points
    tot = np.zeros((m, 2), dtype=np.int64)
    np.add.at(tot[:, 0], slot, w[sel])
    np.add.at(tot[:, 1], slot, 1)
    bb = np.full((m, 2 * dim), np.inf)
    np.minimum.at(bb[:, :dim], slot, xs)
    np.minimum.at(bb[:, dim:], slot, -xs)
    tot, bb = reduce.sum(tot), reduce.min(bb)
    count = tot[:, 1]
    zero_w = (tot[:, 0] == 0) & (count > 0)  # all-zero weights: split by count
    w_tot = np.where(zero_w, count, tot[:, 0])
    ws = np.where(zero_w[slot], 1, w[sel])
    axes = []
    for i, (first, _) in enumerate(nodes):
        ext = (-bb[i, dim:] - bb[i, :dim]) if count[i] > 0 else hi[first] - lo[first]
        axes.append(_node_axis(ext, axis))
    axes_arr = np.array(axes, dtype=np.int64)
    y = xs[np.arange(len(sel)), axes_arr[slot]] if len(sel) else np.zeros(0)
    keys = float_key(y)
    targets = [-(-((n // 2) * int(w_tot[i])) // n) for i, (_, n) in enumerate(nodes)]
    state = {}  # node -> [L key, R key, weight below L, weight in [L, R]]
    for i in range(m):
        if count[i] > 0:
            state[i] = [int(float_key(bb[i:i + 1, axes[i]])[0]), int(float_key(-bb[i:i + 1, dim + axes[i]])[0]),
                        0, int(w_tot[i])]
    _narrow(keys, ws, slot, state, targets, m, reduce)
    # nearest values below and above the crossing value u
    u = np.array([key_float(state[i][0]) if i in state else 0.0 for i in range(m)])
    nb = np.full((m, 2), np.inf)
    below, above = y < u[slot], y > u[slot]
    np.minimum.at(nb[:, 0], slot[below], -y[below])
    np.minimum.at(nb[:, 1], slot[above], y[above])
    nb = reduce.min(nb)
    cuts = []
    for i, (first, n) in enumerate(nodes):
        if i not in state:
            cuts.append(empty_cut(lo[first, axes[i]], hi[first, axes[i]]))
            continue
        _, _, w_lt, w_in = state[i]
        prev = float(-nb[i, 0]) if np.isfinite(nb[i, 0]) else None
        nxt = float(nb[i, 1]) if np.isfinite(nb[i, 1]) else None
        cuts.append(choose_cut(float(u[i]), prev, nxt, w_lt, w_lt + w_in, int(w_tot[i]), n // 2, n))
    return cuts, axes


def _narrow(keys, ws, slot, state, targets, m, reduce: Reduce) -> None:
    """Shrink each node's key range [L, R] to the single value where the cumulative weight reaches its target."""
    while True:
        active = [i for i in state if state[i][0] != state[i][1]]  # the same on every rank
        if not active:
            return
        live = np.zeros(m, dtype=bool)
        live[active] = True
        L = np.array([state[i][0] if live[i] else 0 for i in range(m)], dtype=np.int64)
        R = np.array([state[i][1] if live[i] else 0 for i in range(m)], dtype=np.int64)
        width = np.array([-(-(int(R[i]) - int(L[i]) + 1) // _N_BINS) if live[i] else 1 for i in range(m)],
                         dtype=np.uint64)
        inside = live[slot] & (keys >= L[slot]) & (keys <= R[slot])
        s, k = slot[inside], keys[inside]
        b = ((k.view(np.uint64) - L[s].view(np.uint64)) // width[s]).astype(np.int64)
        hist = np.zeros((m, _N_BINS), dtype=np.int64)
        np.add.at(hist, (s, b), ws[inside])
        kmm = np.full((m, 2 * _N_BINS), _IMAX, dtype=np.int64)
        np.minimum.at(kmm, (s, b), k)
        np.minimum.at(kmm, (s, _N_BINS + b), -k)
        hist, kmm = reduce.sum(hist), reduce.min(kmm)
        for i in active:
            cs = state[i][2] + np.cumsum(hist[i])
            j = int(np.searchsorted(cs, targets[i], side="left"))
            state[i] = [int(kmm[i, j]), int(-kmm[i, _N_BINS + j]), int(cs[j] - hist[i, j]), int(hist[i, j])]
