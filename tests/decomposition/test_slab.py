"""Slab decomposition: planes at weighted quantiles along one axis, 'auto' axis, argument checks."""
import numpy as np
import pytest

from mpisph.decomposition.ghosts import owner_of
from mpisph.decomposition.orb import SerialReduce
from mpisph.decomposition.slab import longest_axis, parse_axis, serial_slab_boxes, slab_boxes, slab_planes


def test_uniform_slabs_have_equal_counts_and_midway_planes():
    rng = np.random.default_rng(0)
    x = np.column_stack([rng.random(40), rng.permutation(40).astype(float)])  # y is the longest axis
    lo, hi, axis = slab_boxes(x, np.ones(40, dtype=np.int64), 4, SerialReduce(), "y")
    assert axis == 1
    assert np.array_equal(slab_planes(lo, hi, 1), [9.5, 19.5, 29.5])
    assert np.all(np.isinf(lo[:, 0])) and np.all(np.isinf(hi[:, 0]))  # unbounded across the slabs
    assert np.array_equal(owner_of(x, lo, hi), (x[:, 1] // 10).astype(int))  # rank r is the r-th slab


@pytest.mark.parametrize("n_ranks", [3, 5, 7])
def test_weighted_slabs_share_work(n_ranks):
    n = 7 * 5 * 3 * 4
    x = np.zeros((n, 3))
    x[:, 2] = np.arange(n)
    w = np.where(np.arange(n) % 4 == 0, 5, 1).astype(np.int64)  # 8 units per 4 points
    lo, hi, _ = slab_boxes(x, w, n_ranks, SerialReduce(), 2)
    work = np.bincount(owner_of(x, lo, hi), weights=w, minlength=n_ranks)
    # a bisection misses its target by less than one heavy particle (5 units) per level (<= 3 levels)
    assert np.all(np.abs(work - w.sum() / n_ranks) <= 15)
    assert np.array_equal(lo, serial_slab_boxes(x, w, n_ranks, 2)[0])


def test_auto_axis_is_the_longest_extent():
    rng = np.random.default_rng(1)
    x = rng.random((100, 3)) * np.array([1.0, 3.0, 2.0])
    assert longest_axis(x, SerialReduce()) == 1
    lo, hi, axis = slab_boxes(x, np.ones(100, dtype=np.int64), 3, SerialReduce(), "auto")
    assert axis == 1 and np.all(np.isinf(lo[:, [0, 2]]))


def test_parse_axis():
    assert [parse_axis(a) for a in (0, 1, 2, "x", "y", "z", "auto")] == [0, 1, 2, 0, 1, 2, "auto"]
    for bad in (3, -1, "w", "xy", True, 1.0):
        with pytest.raises(ValueError, match="axis"):
            parse_axis(bad)
    with pytest.raises(ValueError, match="2D"):
        slab_boxes(np.zeros((3, 2)), np.ones(3, dtype=np.int64), 2, SerialReduce(), 2)
