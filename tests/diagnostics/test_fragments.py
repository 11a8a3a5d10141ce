"""The one fragment finder and target rule (mpisph/diagnostics/fragments.py), on point sets whose pieces are known:
random clouds checked against a brute-force search of the pair rule |x_i - x_j| < 2 h_ij, blocks of different
bodies side by side, and a body target beside a piece (the pair rule, not a plane at the target's top)."""
import numpy as np
import pytest

from mpisph.diagnostics import fragments
from mpisph.diagnostics.fragments import STUCK_SPEED, BodyTarget, Wall

DX = 1e-4
H = 1.3 * DX


def brute_force(x, h):
    """Labels of the connected sets of the pair rule r_ij < h_i + h_j (2 h_ij), by breadth-first search over all
    pairs, numbered in the order of each set's smallest row."""
    n = len(x)
    r = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    linked = r < (h[:, None] + h[None, :])
    lab = np.full(n, -1)
    k = 0
    for s in range(n):
        if lab[s] >= 0:
            continue
        lab[s] = k
        todo = [s]
        while todo:
            i = todo.pop()
            for j in np.flatnonzero(linked[i] & (lab < 0)):
                lab[j] = k
                todo.append(j)
        k += 1
    return lab


def block(n, corner, dx=DX):
    g = np.arange(n) * dx
    return np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T + np.asarray(corner, dtype=float)


def test_the_finder_links_the_pairs_within_the_kernel_support():
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 2.4e-3, (500, 3))  # sparse enough for many pieces (94), dense enough for large ones (126)
    h = rng.uniform(0.6, 1.4, 500) * H  # unequal h: the pair's mean decides
    labels = fragments.find(x, h)[0]
    ref = brute_force(x, h)
    assert 10 < labels.max() < 490 and np.bincount(labels).max() > 50 and np.array_equal(labels, ref)


def test_the_outcome_classifiers_components_are_the_finders():
    from mpisph import neighbours
    from mpisph.diagnostics.outcome import components
    rng = np.random.default_rng(7)
    x = rng.uniform(0, 2e-3, (600, 3))
    off, idx = neighbours.build(x, np.full(600, H), np.arange(600), 600)
    assert np.array_equal(components(600, off, idx), fragments.find(x, np.full(600, H))[0])


def test_particles_of_different_bodies_are_never_one_piece():
    a, b = block(3, [0, 0, 0]), block(3, [3 * DX, 0, 0])  # touching blocks: one piece as one body
    x = np.concatenate([a, b])
    h = np.full(len(x), H)
    one = fragments.find(x, h)[0]
    two = fragments.find(x, h, body=np.repeat([0, 1], 27))[0]
    assert one.max() == 0
    assert np.array_equal(two, np.repeat([0, 1], 27))


def test_the_target_bodys_pieces_are_labelled_on_request():
    """A projectile block resting on a target made of two separate blocks: the projectile is piece 0; with
    label_target the target's rows get pieces 1 and 2 (each its own block), without it -1."""
    proj = block(2, [0, 0, DX])
    t1, t2 = block(2, [0, 0, -2 * DX]), block(2, [20 * DX, 0, -2 * DX])
    tx = np.concatenate([t1, t2])
    target = BodyTarget(tx, np.full(len(tx), H), np.zeros_like(tx), np.ones(len(tx)))
    args = (proj, np.zeros_like(proj), np.ones(len(proj)), np.full(len(proj), H), target, 1.0)
    plain = fragments.pieces(*args)
    labelled = fragments.pieces(*args, label_target=True)
    assert plain.n_pieces == labelled.n_pieces == 1 and plain.stuck.all()
    assert (plain.labels[8:] == -1).all() and np.array_equal(plain.body, np.repeat([0, 1], [8, 16]))
    assert np.array_equal(labelled.labels, np.repeat([0, 1, 2], 8))


def test_a_piece_beside_a_body_target_below_its_top_is_not_touching():
    """The target rule against a body is the pair distance: a piece at rest 5 spacings beside a target block, lower
    than the block's top, does not touch it (the old fragmentation diagnostic's plane at the highest target point
    counted it as stuck); one on top of it does."""
    tx = block(6, [0, 0, 0])  # top layer at z = 5 DX
    target = BodyTarget(tx, np.full(len(tx), H), np.zeros_like(tx), np.ones(len(tx)))
    beside = block(2, [10 * DX, 0, 2 * DX])
    on_top = block(2, [0, 0, 6 * DX])
    x = np.concatenate([beside, on_top])
    pc = fragments.pieces(x, np.zeros_like(x), np.ones(len(x)), np.full(len(x), H), target, 1.0)
    assert pc.n_pieces == 2
    assert pc.touching.tolist() == [False, True] and pc.stuck.tolist() == [False, True]


@pytest.mark.parametrize("speed, stuck", [(0.9 * STUCK_SPEED, True), (1.1 * STUCK_SPEED, False)])
def test_stuck_is_slower_than_the_threshold_relative_to_the_target(speed, stuck):
    """A piece touching a wall, or riding on a target body moving at 0.4 v0 at the same relative speed."""
    x = block(2, [0, 0, 0.5 * DX])
    v = np.tile([speed, 0.0, 0.0], (len(x), 1))
    wall = fragments.pieces(x, v, np.ones(8), np.full(8, H), Wall(2, 0.0), 1.0)
    tx = block(4, [0, 0, -4 * DX])
    target = BodyTarget(tx, np.full(len(tx), H), np.tile([0.4, 0.0, 0.0], (len(tx), 1)), np.ones(len(tx)))
    riding = fragments.pieces(x, v + [0.4, 0.0, 0.0], np.ones(8), np.full(8, H), target, 1.0)
    assert wall.stuck.tolist() == riding.stuck.tolist() == [stuck]
    assert riding.vcm[0] == pytest.approx([speed, 0.0, 0.0])
