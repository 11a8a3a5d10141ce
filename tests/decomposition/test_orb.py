"""ORB cuts: weighted quantiles on known inputs, odd rank counts, exact partition of space, and the parallel
engine (`bisect_boxes`, here with the one-rank reduction) equal to the sort-based definition (`serial_boxes`)."""
import numpy as np
import pytest

from mpisph.decomposition.ghosts import owner_of
from mpisph.decomposition.orb import (SerialReduce, bisect_boxes, float_key, key_float, midpoint, quantize_weights,
                                      serial_boxes, split_sorted)


def line(n: int, dim: int = 3) -> np.ndarray:
    """n points at x = 0, 1, ..., n-1 on the x axis (the longest extent, so every ORB cut is normal to x)."""
    x = np.zeros((n, dim))
    x[:, 0] = np.arange(n)
    return x


def both(x, w, n_ranks, axis=None):
    lo, hi = serial_boxes(x, w, n_ranks, axis)
    plo, phi = bisect_boxes(x, w, n_ranks, SerialReduce(), axis)
    assert np.array_equal(lo, plo) and np.array_equal(hi, phi)
    return lo, hi


def test_weighted_median_picks_the_closer_side():
    y = np.arange(5.0)
    # weight 14, half 7: left {0..3} has 4, left {0..4} 14; 4 is closer to 7 -> plane between 3 and 4
    assert split_sorted(y, np.array([1, 1, 1, 1, 10]), 1, 2) == 3.5
    # weight 9, half 4.5: {0} has 5, {} has 0 -> plane between 0 and 1
    assert split_sorted(y, np.array([5, 1, 1, 1, 1]), 1, 2) == 0.5
    # unsorted input, unit weights, even count: the median plane
    assert split_sorted(np.array([3.0, 0.0, 2.0, 1.0]), np.ones(4, dtype=np.int64), 1, 2) == 1.5


@pytest.mark.parametrize("n_ranks", [3, 5, 6, 7])
def test_odd_rank_counts_split_equal_shares(n_ranks):
    n = 420  # divisible by 3, 5, 6, 7: every rank gets exactly n / n_ranks points
    lo, hi = both(line(n), np.ones(n, dtype=np.int64), n_ranks)
    counts = np.bincount(owner_of(line(n), lo, hi), minlength=n_ranks)
    assert np.all(counts == n // n_ranks)
    k = np.arange(1, n_ranks)
    assert np.array_equal(hi[:-1, 0], k * (n // n_ranks) - 0.5)  # planes halfway between neighbours
    assert np.all(np.isinf(lo[:, 1:])) and np.all(np.isinf(hi[:, 1:]))


def test_weighted_three_way_split():
    w = np.array([3, 1, 1, 1] * 3, dtype=np.int64)  # total 18: 6 per rank with planes at 3.5 and 7.5
    lo, hi = both(line(12), w, 3)
    assert np.array_equal(hi[:2, 0], [3.5, 7.5])
    work = np.bincount(owner_of(line(12), lo, hi), weights=w, minlength=3)
    assert np.all(work == 6)


def test_axis_follows_the_longest_extent():
    gx, gy = np.meshgrid(np.arange(8.0), np.arange(6.0), indexing="ij")
    x = np.column_stack([gx.ravel(), gy.ravel()])  # 8 x 6 grid: cut x first, then the 4 x 6 halves along y
    lo, hi = both(x, np.ones(len(x), dtype=np.int64), 4)
    assert np.array_equal(hi[0], [3.5, 2.5]) and np.array_equal(lo[3], [3.5, 2.5])
    assert np.array_equal(lo[1], [-np.inf, 2.5]) and np.array_equal(hi[2], [np.inf, 2.5])


def cases():
    rng = np.random.default_rng(5)
    for trial in range(60):
        dim, n, n_ranks = int(rng.integers(2, 4)), int(rng.integers(0, 80)), int(rng.integers(1, 10))
        x = rng.normal(size=(n, dim))
        if trial % 3 == 0:
            x = np.round(x * 2) / 2  # many equal coordinates
        w = rng.integers(0, 6, n).astype(np.int64)
        if trial % 7 == 0:
            w[:] = 0  # all-zero work: split by count
        yield x, w, n_ranks


def test_parallel_engine_equals_sorted_definition_and_partitions_space():
    rng = np.random.default_rng(9)
    for x, w, n_ranks in cases():
        lo, hi = both(x, w, n_ranks)
        assert np.all(lo <= hi)
        # every point (the data, points on every plane, random points) lies in exactly one box
        planes = np.unique(np.concatenate([lo[np.isfinite(lo)], hi[np.isfinite(hi)]]))
        probes = np.concatenate([x, rng.normal(scale=3.0, size=(200, x.shape[1])),
                                 rng.choice(planes if len(planes) else [0.0], size=(200, x.shape[1]))])
        inside = (probes[:, None, :] >= lo[None]) & (probes[:, None, :] < hi[None])
        assert np.all(np.all(inside, axis=2).sum(axis=1) == 1)
        assert np.all(owner_of(probes, lo, hi) >= 0)


def test_balance_of_random_points_within_one_particle():
    rng = np.random.default_rng(2)
    x = rng.random((1000, 3))
    for n_ranks in (2, 3, 5, 6, 7):
        lo, hi = both(x, np.ones(1000, dtype=np.int64), n_ranks)
        counts = np.bincount(owner_of(x, lo, hi), minlength=n_ranks)
        # each bisection misses its share by at most half a particle; depth <= 3 for 7 ranks
        assert counts.max() - counts.min() <= 3


def test_degenerate_inputs():
    same = np.ones((5, 2))  # one distinct position: all points go to one side, boxes still cover space
    lo, hi = both(same, np.ones(5, dtype=np.int64), 2)
    assert sorted(np.bincount(owner_of(same, lo, hi), minlength=2)) == [0, 5]
    lo, hi = both(np.zeros((0, 3)), np.zeros(0, dtype=np.int64), 4)  # no points at all
    assert np.all(owner_of(np.random.default_rng(0).normal(size=(50, 3)), lo, hi) >= 0)
    lo, hi = both(line(2), np.ones(2, dtype=np.int64), 5)  # more ranks than points
    assert np.bincount(owner_of(line(2), lo, hi), minlength=5).sum() == 2


def test_float_key_preserves_order():
    y = np.array([-np.finfo(float).max, -1.0, -5e-324, -0.0, 0.0, 5e-324, 1e-300, 1.0, 2.0, np.finfo(float).max])
    k = float_key(y)
    assert np.all(np.diff(k) >= 0) and k[3] == k[4] == 0
    assert np.all(np.diff(np.delete(k, 3)) > 0)  # distinct values, distinct keys
    assert all(key_float(ki) == yi for ki, yi in zip(k, y))


def test_midpoint_is_strictly_above_the_lower_value():
    a = 1.0
    b = np.nextafter(a, 2.0)  # no float strictly between
    assert a < midpoint(a, b) <= b
    assert midpoint(1.0, 3.0) == 2.0
    big = np.finfo(float).max
    assert -big < midpoint(-big, big) <= big  # b - a overflows


def test_quantize_weights():
    w = np.array([0.0, 3.0, 7.0])
    assert np.array_equal(quantize_weights(w, 7.0, True), [0, 3, 7])  # integers kept exactly
    q = quantize_weights(np.array([0.5, 1.0, 0.25]), 1.0, False)
    assert np.array_equal(q, [2**19, 2**20, 2**18])  # the largest weight is 2^20 units
    assert np.array_equal(quantize_weights(np.zeros(2), 0.0, False), [0, 0])
