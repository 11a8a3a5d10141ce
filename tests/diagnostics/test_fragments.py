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
    from mpisph.solver import neighbours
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


def test_the_target_pieces_masses_velocities_and_contacts_are_reported_with_label_target():
    """Two projectile blocks of 8 (one on the first target block, one far away) and a target of two blocks of 8
    (the second moving at +0.5 in x): target pieces of 8 each, their velocities relative to the target's centre of
    mass (+-0.25), and one contact, projectile piece 0 on target piece 0."""
    proj = np.concatenate([block(2, [0, 0, DX]), block(2, [0, 0, 30 * DX])])
    t1, t2 = block(2, [0, 0, -2 * DX]), block(2, [20 * DX, 0, -2 * DX])
    tv = np.concatenate([np.zeros((8, 3)), np.tile([0.5, 0.0, 0.0], (8, 1))])
    target = BodyTarget(np.concatenate([t1, t2]), np.full(16, H), tv, np.ones(16))
    pc = fragments.pieces(proj, np.zeros_like(proj), np.ones(16), np.full(16, H), target, 1.0, label_target=True)
    assert pc.n_pieces == 2 and pc.target_mass.tolist() == [8.0, 8.0] and pc.target_count.tolist() == [8, 8]
    assert pc.target_vcm[:, 0] == pytest.approx([-0.25, 0.25])
    assert pc.contacts.tolist() == [[0, 0]]
    plain = fragments.pieces(proj, np.zeros_like(proj), np.ones(16), np.full(16, H), target, 1.0)
    assert len(plain.target_mass) == 0 and len(plain.contacts) == 0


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


def two_blocks(diagnostics: dict, contact: bool = False):
    """A 2D projectile block 0.5 spacing above a target block (no wall), moving down at 1 m/s: a Simulation."""
    from mpisph.scene import reader as scene
    from mpisph.solver.simulation import Simulation
    box = {"shape": "rectangle", "material": "gas", "size": [1.6e-3, 0.8e-3], "spacing": 2e-4}
    raw = {"scene": {"name": "t", "dim": 2}, "effects": {"solid_stress": False, "contact": contact},
           "materials": {"gas": {"eos": "linear", "K0": 1e4, "rho0": 1000.0}},
           "bodies": [{**box, "name": "target", "center": [0.0, 0.0]},
                      {**box, "name": "proj", "center": [0.0, 1.0e-3], "velocity": [0.0, -1.0]}],
           "diagnostics": diagnostics}
    return Simulation(scene.resolve(raw))


def test_the_fragmentation_diagnostic_on_a_body_target_uses_the_one_rule():
    """No wall: the target is the other body; the normal points from it to the projectile, v0 is the relative
    speed, and the projectile touching it at 1 m/s (20 times the stuck speed) is not stuck: it counts as sliding."""
    from mpisph.diagnostics.fragmentation import Fragmentation
    sim = two_blocks({"kind": "fragmentation", "projectile": "proj"})
    diag = Fragmentation(sim)
    assert diag.wall is None and diag.target.name == "target"
    assert diag.v0 == pytest.approx(1.0) and diag.normal == pytest.approx([0.0, 1.0])
    res = diag.result(sim)
    assert res["n_fragments"] == 1 and res["sticking_mass_fraction"] == 0.0
    assert res["sliding_mass_fraction"] == pytest.approx(1.0)  # touching (within 2 h_ij of a target particle), not stuck
    assert res["ejection_angles_deg"] == [pytest.approx(-90.0)]  # moving straight at the target
    with pytest.raises(ValueError, match="lacks normal"):  # a body target's normal is history: it must be stored
        diag.restore({"v0": 1.0})


def test_a_two_body_bounce_without_the_exporting_effect_is_refused():
    from mpisph.diagnostics.bounce import Bounce
    from mpisph.errors import ConfigError
    sim = two_blocks({"kind": "bounce", "projectile": "proj", "target": "target"})
    with pytest.raises(ConfigError, match="a two-body bounce needs effects.contact = true \\(its interface_pairs"):
        Bounce(sim)
