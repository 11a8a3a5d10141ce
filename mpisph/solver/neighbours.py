"""Neighbour search with a cell linked list, 2D and 3D, variable h (pair mean h_ij).

j is a neighbour of i when |x_i - x_j| < 2 h_ij, h_ij = (h_i + h_j)/2, j != i. Lists are in CSR form
(`offsets`, `index`) for the first `n_query` rows. Cells sit on a grid anchored at the origin (not at the
local bounding box), and within a cell candidates are visited in ascending global id, so every particle sees
its neighbours in the same order whatever the storage order or the rank count. `half_lists` turns the lists into
the pair loops' each-pair-once form, whose sums are then identical to the last bit on any decomposition.
"""
from __future__ import annotations

import functools

import numpy as np
from numba import njit

from ..physics.kernels import SUPPORT


class NeighbourError(RuntimeError):
    """A particle has more neighbours than the scene allows."""


@njit(cache=True)
def _lower_bound(a, k):
    """First index of sorted `a` whose value is >= k (binary search)."""
    lo, hi = 0, a.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] < k:
            lo = mid + 1
        else:
            hi = mid
    return lo


@functools.lru_cache(maxsize=None)
def _make_query(dim: int):
    """The query loop compiled for one dimension (loops over components unrolled)."""
    DIM = dim

    @njit(cache=True)
    def _query(x, h, n_query, cell_key, sorted_keys, order, strides, max_nb, pad):
        n_off = 3 ** DIM
        offs = np.empty(n_off, dtype=np.int64)
        for c in range(n_off):  # fixed visiting order of the 3^d cells around i
            rem = c
            k = 0
            for a in range(DIM):
                k += ((rem % 3) - 1) * strides[a]
                rem //= 3
            offs[c] = k
        offsets = np.zeros(n_query + 1, dtype=np.int64)
        cap = max(16, n_query * 32)
        index = np.empty(cap, dtype=np.int32)  # rows per rank < 2^31 (checked by `build`)
        count = 0
        n_sorted = sorted_keys.shape[0]
        xs = np.empty((n_sorted, DIM))
        hs = np.empty(n_sorted)
        for q in range(n_sorted):  # candidates in cell order: contiguous reads in the inner loop
            for a in range(DIM):
                xs[q, a] = x[order[q], a]
            hs[q] = h[order[q]]
        for i in range(n_query):
            if count + max_nb + 1 > cap:  # grow outside the hot loop
                cap = 2 * cap + max_nb + 1
                grown = np.empty(cap, dtype=np.int32)
                grown[:count] = index[:count]
                index = grown
            start_i = count
            stop_i = count + max_nb + 1
            x0 = x[i, 0]
            x1 = x[i, 1]
            x2 = x[i, 2] if DIM == 3 else 0.0
            hi = h[i]
            for c in range(n_off):
                k = cell_key[i] + offs[c]
                p = _lower_bound(sorted_keys, k)
                while p < n_sorted and sorted_keys[p] == k:
                    d0 = x0 - xs[p, 0]
                    d1 = x1 - xs[p, 1]
                    r2 = d0 * d0 + d1 * d1
                    if DIM == 3:
                        d2 = x2 - xs[p, 2]
                        r2 += d2 * d2
                    s = SUPPORT * 0.5 * (hi + hs[p]) + pad
                    q = p
                    p += 1
                    if r2 < s * s:
                        j = order[q]
                        if j != i and count < stop_i:
                            index[count] = j
                            count += 1
            if count - start_i > max_nb:
                return offsets, index[:count], i
            offsets[i + 1] = count
        return offsets, index[:count].copy(), -1  # exact size: the growth buffer is freed

    return _query


def cell_keys(x: np.ndarray, cell_size: float):
    """Linear cell key of every row and the grid strides (cells anchored at the origin, padded by one)."""
    ic = np.floor(x / cell_size).astype(np.int64)
    lo = ic.min(axis=0) - 1
    ext = ic.max(axis=0) - lo + 2
    strides = np.ones(x.shape[1], dtype=np.int64)
    for a in range(1, x.shape[1]):
        strides[a] = strides[a - 1] * ext[a - 1]
    if float(np.prod(ext.astype(np.float64))) > 2.0**62:
        raise NeighbourError(f"particle cloud spans {ext.tolist()} cells of {cell_size:g} m: too sparse for the cell grid")
    return (ic - lo) @ strides, strides


def build(x: np.ndarray, h: np.ndarray, gid: np.ndarray, n_query: int, max_neighbours: int = 1000,
          cell_size: float | None = None, pad: float = 0.0):
    """Neighbour lists of rows 0..n_query-1 among all rows of `x` (m); returns (offsets int64, index int32).

    `cell_size` must be at least 2 max(h); pass the same global value on every rank for rank-independent order
    (it does not change the result, only the cost). `pad` (m) widens the search to |x_i - x_j| < 2 h_ij + pad,
    so that one list serves every stage of a step while particles move less than pad relative to each other;
    the pair loops skip the pairs beyond 2 h_ij. Raises NeighbourError naming the particle's gid when a
    particle has more than `max_neighbours` neighbours.
    """
    n = len(x)
    if n == 0:
        return np.zeros(n_query + 1, dtype=np.int64), np.zeros(0, dtype=np.int32)
    if n > np.iinfo(np.int32).max:
        raise NeighbourError(f"{n} rows on one rank: more than the int32 neighbour lists can index; use more ranks")
    if cell_size is None:
        cell_size = SUPPORT * float(h.max()) + pad
    key, strides = cell_keys(x, cell_size)
    order = np.lexsort((gid, key)).astype(np.int64)
    query = _make_query(x.shape[1])
    offsets, index, bad = query(np.ascontiguousarray(x), h, n_query, key, key[order], order, strides, max_neighbours,
                                float(pad))
    if bad >= 0:
        raise NeighbourError(f"particle gid {int(gid[bad])} has more than {max_neighbours} neighbours "
                             f"(numerics.max_neighbours = {max_neighbours}): particles are clumping or h is too large")
    return offsets, index


@njit(cache=True)
def _half_lists(offsets, index, seq, n_own):
    """See `half_lists`."""
    n_real = seq.shape[0]
    n_all = max(n_real, int(index.max()) + 1 if index.shape[0] else 0)
    turn = np.empty(n_all, dtype=np.int64)  # each row's turn; a wall image's comes after every particle's
    for t in range(n_real):
        turn[seq[t]] = t
    for r in range(n_real, n_all):
        turn[r] = r
    count = np.zeros(n_real, dtype=np.int64)
    for i in range(n_own):
        ti = turn[i]
        for k in range(offsets[i], offsets[i + 1]):
            j = index[k]
            if turn[j] > ti:
                count[i] += 1
            elif j >= n_own:  # a ghost of an earlier turn: the pair is computed at the ghost's turn
                count[j] += 1
    pos = np.empty(n_real, dtype=np.int64)  # where each row's half list starts
    up_off = np.zeros(n_real + 1, dtype=np.int64)
    for t in range(n_real):
        pos[seq[t]] = up_off[t]
        up_off[t + 1] = up_off[t] + count[seq[t]]
    up_idx = np.empty(up_off[n_real], dtype=np.int32)
    for i in range(n_own):
        ti = turn[i]
        for k in range(offsets[i], offsets[i + 1]):
            j = index[k]
            if turn[j] > ti:
                up_idx[pos[i]] = j
                pos[i] += 1
            elif j >= n_own:
                up_idx[pos[j]] = i
                pos[j] += 1
    return up_off, up_idx


def half_lists(offsets: np.ndarray, index: np.ndarray, gid: np.ndarray, n_own: int, n_real: int):
    """Each pair once: (seq, up_off, up_idx) from the owned rows' full lists (`build`).

    The pair loops take the rows 0..n_real-1 (owned and halo ghosts; the wall images after them are partners
    only) in turns, `seq`, in ascending gid (the storage order of the owned rows and of the ghosts, so a turn's
    partners sit near it in memory; turns in Morton order of the cells, with the rows still in gid order, cost
    1.1-1.2x more: benchmarks/README.md). At its turn t,
    row seq[t] meets its partners of later turns, up_idx[up_off[t]:up_off[t+1]], and computes each pair's terms
    for both of its particles (`mpisph.solver.pair_loop`). An owned row's partners are its full list's of later turns,
    in that list's order (the wall images, which come after every particle, among them); a ghost's are the owned
    rows whose lists hold it; ghost-ghost pairs are not met. The lists are symmetric (the search radius 2 h_ij +
    pad is), so every pair with an owned particle is met exactly once, at the earlier turn. The order of the
    turns is a property of the particles (their ids), the same on every rank: an owned particle's sums
    receive their terms in one order, its partners' turns, on any decomposition, and so the same bits on any rank
    count. Indices are int32 (4 bytes a pair; `up_idx` holds half the pairs)."""
    seq = np.argsort(gid[:n_real], kind="stable").astype(np.int64)
    up_off, up_idx = _half_lists(offsets, index, seq, n_own)
    return seq, up_off, up_idx


@njit(cache=True)
def pair_work(offsets, index, n_real):
    """Each queried row's share of the pair loops' work (pairs evaluated): 1/2 for a partner particle (the pair is
    computed once for both), 1 for a wall image (rows >= n_real: computed for this particle alone). It depends
    on the particle and its neighbours only, not on the decomposition (the load-balance weight, `work`)."""
    n = offsets.shape[0] - 1
    out = np.empty(n)
    for i in range(n):
        s = 0.0
        for k in range(offsets[i], offsets[i + 1]):
            s += 0.5 if index[k] < n_real else 1.0
        out[i] = s
    return out
