"""Box geometry and ghost selection against brute force (pure numpy)."""
import numpy as np
import pytest

from mpisph.decomposition.ghosts import box_box_distance, box_point_distance, ghost_send_lists, owner_of
from mpisph.decomposition.orb import serial_boxes

INF = np.inf


def test_owner_is_half_open():
    lo = np.array([[-INF, -INF], [1.0, -INF]])
    hi = np.array([[1.0, INF], [INF, INF]])
    x = np.array([[1.0, 0.0], [np.nextafter(1.0, 0.0), 5.0], [np.nan, 0.0]])
    assert list(owner_of(x, lo, hi)) == [1, 0, -1]


def test_distances_with_infinite_faces():
    lo, hi = np.array([0.0, -INF, 0.0]), np.array([1.0, 2.0, INF])
    x = np.array([[4.0, 6.0, 0.5], [0.5, -1e300, 7.0], [-3.0, 0.0, -4.0]])
    assert np.array_equal(box_point_distance(x, lo, hi), [5.0, 0.0, 5.0])  # 3-4-5 triangles
    assert box_box_distance(lo, hi, np.array([4.0, 6.0, -INF]), np.array([INF, INF, INF])) == 5.0
    assert box_box_distance(lo, hi, np.array([1.0, -INF, -INF]), np.array([INF, INF, INF])) == 0.0


def brute_force(x, owner, lo, hi, rank, reach):
    """Points of `rank` within reach of each other box, via the nearest point of the box's closure."""
    out = []
    for r in range(len(lo)):
        d = np.linalg.norm(x - np.clip(x, lo[r], hi[r]), axis=1)
        out.append(np.flatnonzero((owner == rank) & (d <= reach) & (r != rank)))
    return out


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("n_ranks", [2, 3, 5])
def test_send_lists_equal_brute_force(dim, n_ranks):
    rng = np.random.default_rng(dim * 10 + n_ranks)
    x = rng.random((600, dim))
    lo, hi = serial_boxes(x, np.ones(600, dtype=np.int64), n_ranks)
    owner = owner_of(x, lo, hi)
    total = 0
    for reach in (0.0, 0.05, 0.3, 2.0):
        for rank in range(n_ranks):
            mine = np.flatnonzero(owner == rank)
            got = ghost_send_lists(x[mine], lo, hi, rank, reach)
            want = brute_force(x, owner, lo, hi, rank, reach)
            for r in range(n_ranks):
                assert np.array_equal(mine[got[r]], want[r])
                total += len(want[r])
    assert total > 0


def test_points_outside_their_box_are_still_sent():
    """Stale positions (moved after decompose) must not be skipped by the shell shortcut."""
    lo = np.array([[-INF, -INF], [0.0, -INF], [1.0, -INF]])
    hi = np.array([[0.0, INF], [1.0, INF], [INF, INF]])
    x = np.array([[5.0, 0.0], [-0.5, 0.0]])  # "owned" by rank 0; x[0] lies in box 2, which is 1 from box 0
    got = ghost_send_lists(x, lo, hi, 0, 0.1)
    assert list(got[2]) == [0]
    assert list(got[1]) == []  # x[1] is 0.5 from box 1
