"""The collision-outcome classifier (mpisph/diagnostics/outcome.py) on hand-built particle sets whose outcome is
known by construction: blocks of particles on a simple-cubic lattice (spacing dx, h = 1.3 dx) placed against or
away from a wall at z = 0 (or a target block), with set velocities. v0 = 1 m/s throughout."""
import numpy as np
import pytest

from mpisph.diagnostics.outcome import (BodyTarget, StopRule, Wall, classify, contact_normal, mass_distribution,
                                        STUCK_SPEED)

DX = 1e-4
H = 1.3 * DX
V0 = 1.0
WALL = Wall(axis=2, plane=0.0, sign=1.0)
UP = [0.0, 0.0, 1.0]


def block(n, corner, v, dx=DX):
    """n^3 particles from `corner` (m), all with velocity v (m/s), mass 1 each."""
    g = np.arange(n) * dx
    x = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T + np.asarray(corner, dtype=float)
    return x, np.tile(np.asarray(v, dtype=float), (len(x), 1))


def join(*parts):
    x = np.concatenate([p[0] for p in parts])
    v = np.concatenate([p[1] for p in parts])
    return x, v, np.ones(len(x)), np.full(len(x), H)


def run(parts, target=WALL, collided=True):
    return classify(*join(*parts), target, UP, V0, collided)


def test_a_block_resting_on_the_wall_sticks():
    r = run([block(5, [0, 0, 0.5 * DX], [0.01, 0, -0.02])])  # slower than 5 % of v0, touching
    assert r["outcome"] == "sticking"
    assert r["stuck_mass_fraction"] == 1.0 and r["n_fragments"] == 1 and r["transferred_mass_fraction"] == 0.0


def test_a_block_leaving_the_wall_in_one_piece_bounces_with_its_restitution():
    r = run([block(5, [0, 0, 3 * DX], [0, 0, 0.2])])  # 3 dx > 2 h above the wall, moving away
    assert r["outcome"] == "bouncing"
    assert r["restitution"] == pytest.approx(0.2)
    assert r["stuck_mass_fraction"] == 0.0 and r["largest_receding_mass_fraction"] == 1.0


def test_a_block_beyond_the_walls_reach_moving_away_has_separated():
    """Lowest layer 1.5 h above the wall: within 2 h (fragmentation's touching) but beyond h, where a particle
    no longer feels its mirror image (bounce.py's separated): receding, a bounce; moving down it is in contact."""
    up = run([block(4, [0, 0, 1.5 * H], [0, 0, 0.1])])
    down = run([block(4, [0, 0, 1.5 * H], [0, 0, -0.1])])
    assert up["outcome"] == "bouncing" and up["restitution"] == pytest.approx(0.1)
    assert down["outcome"] == "undecided" and down["unsettled_mass_fraction"] == 1.0


def test_a_rebound_that_leaves_a_fifth_on_the_wall_is_mass_transfer():
    main = block(4, [0, 0, 10 * DX], [0, 0, 0.3])  # 64 particles leave
    left = block(2, [0, 0, 0.5 * DX], [0, 0, 0])  # 8 particles stay ... 8/72 = 11 %
    r = run([main, left])
    assert r["outcome"] == "mass_transfer"
    assert r["stuck_mass_fraction"] == pytest.approx(8 / 72)
    assert r["transferred_mass_fraction"] == pytest.approx(8 / 72)
    assert r["n_fragments"] == 2 and r["largest_fragment_mass_fraction"] == pytest.approx(64 / 72)


def test_many_pieces_with_a_tenth_stuck_is_fragmentation_with_partial_sticking():
    stuck = block(2, [0, 0, 0.5 * DX], [0, 0, 0])  # 8 particles
    pieces = [block(2, [10 * DX * (k + 1), 0, 5 * DX], [0.3, 0, 0.1]) for k in range(8)]  # 8 x 8, flying off
    singles = [block(1, [-10 * DX * (k + 1), 0, 5 * DX], [-0.3, 0, 0.05]) for k in range(8)]
    r = run([stuck, *pieces, *singles])
    total = 8 + 64 + 8
    assert r["outcome"] == "fragmentation"
    assert r["stuck_mass_fraction"] == pytest.approx(8 / total)
    assert r["n_fragments"] == 17 and r["n_ejected_fragments"] == 16 and r["ejected_single_particles"] == 8
    assert r["largest_fragment_mass_fraction"] == pytest.approx(8 / total)
    assert r["mass_distribution"] == {"1e-2..1e-1": 8, "1e-1..1e0": 8}


def test_a_piece_sliding_along_the_wall_is_ejected_not_stuck():
    # touching, normal speed 0, tangential 0.5 v0: fragmentation.py counts it as not stuck
    r = run([block(4, [0, 0, 0.5 * DX], [0.5, 0, 0])])
    assert r["sliding_mass_fraction"] == 1.0 and r["stuck_mass_fraction"] == 0.0
    assert r["outcome"] == "fragmentation"  # nothing recedes in one piece, nothing sticks


@pytest.mark.parametrize("case", ["in contact", "approaching", "never collided"])
def test_unsettled_or_not_yet_collided_is_undecided(case):
    if case == "in contact":  # touching and still moving into the wall at half the impact speed
        r = run([block(4, [0, 0, 0.5 * DX], [0, 0, -0.5])])
    elif case == "approaching":  # above the wall, moving down, after a contact was seen
        r = run([block(4, [0, 0, 5 * DX], [0, 0, -0.3])])
    else:  # receding at the impact speed's magnitude without any contact: nothing has happened
        r = run([block(4, [0, 0, 5 * DX], [0, 0, -1.0])], collided=False)
    assert r["outcome"] == "undecided"
    if case == "in contact":
        assert r["unsettled_mass_fraction"] == 1.0 and r["provisional"] == "fragmentation"
    if case == "never collided":
        assert r["collided"] is False and r["provisional"] == "undecided"


def test_a_small_unsettled_debris_below_the_tolerance_does_not_block_the_decision():
    main = block(5, [0, 0, 0.5 * DX], [0, 0, 0])  # 125 stuck
    debris = block(1, [0, 0, 10 * DX], [0, 0, -0.5])  # one particle still falling: 0.8 %
    r = run([main, debris])
    assert r["outcome"] == "sticking" and r["unsettled_mass_fraction"] == pytest.approx(1 / 126)


def test_the_stuck_speed_threshold_is_the_fragmentation_diagnostics_one():
    from mpisph.diagnostics.fragmentation import Fragmentation
    assert STUCK_SPEED == Fragmentation.RECEDE_FRACTION == 0.05
    below = run([block(3, [0, 0, 0.5 * DX], [0.049, 0, 0])])
    above = run([block(3, [0, 0, 0.5 * DX], [0.051, 0, 0])])
    assert below["stuck_mass_fraction"] == 1.0 and above["stuck_mass_fraction"] == 0.0


def test_a_body_target_counts_velocities_relative_to_it_and_the_joined_mass_as_transferred():
    """A target block moving at +0.4 in x; a 1/9 part of the projectile rides along with it touching it (stuck,
    relative speed 0), the rest leaves upward: mass transfer onto the second body."""
    tx, tv = block(6, [0, 0, -6 * DX], [0.4, 0, 0])  # top layer at z = -DX
    target = BodyTarget(tx, np.full(len(tx), H), tv, np.ones(len(tx)))
    stays = block(2, [0, 0, 0.0], [0.4, 0, 0])  # 8 particles, DX above the target's top layer
    leaves = block(4, [0, 0, 10 * DX], [0.4, 0, 0.25])  # 64
    r = run([stays, leaves], target=target)
    assert r["outcome"] == "mass_transfer"
    assert r["transferred_mass_fraction"] == pytest.approx(8 / 72)
    assert r["restitution"] == pytest.approx(0.25 * 64 / 72)
    # the same projectile seen against a wall at rest: the riding part slides (0.4 v0 along it), nothing sticks
    r_wall = run([block(2, [0, 0, 0.5 * DX], [0.4, 0, 0]), leaves])
    assert r_wall["stuck_mass_fraction"] == 0.0 and r_wall["outcome"] == "bouncing"


def test_mass_distribution_counts_per_decade():
    assert mass_distribution([0.5, 0.05, 0.04, 0.003, 1.0]) == {"1e-3..1e-2": 1, "1e-2..1e-1": 2, "1e-1..1e0": 2}
    assert mass_distribution([]) == {}


def res(o, s=0.0, e=0.2, t=0.0, contact=0.0):
    return {"outcome": o, "stuck_mass_fraction": s, "restitution": e, "time_s": t, "first_contact_s": contact}


def test_stop_rule_needs_the_same_stable_decided_outcome_at_consecutive_checks():
    rule = StopRule(persist=3)
    seq = [res("undecided"), res("bouncing"), res("bouncing"), res("bouncing", e=0.25), res("bouncing", e=0.25),
           res("bouncing", e=0.25)]
    assert [rule.update(r) for r in seq] == [False, False, False, False, False, True]
    rule = StopRule(persist=2, hold=0.0)
    assert [rule.update(r) for r in [res("sticking", 1.0), res("fragmentation", 0.3), res("fragmentation", 0.31)]] \
        == [False, False, True]
    rule = StopRule(persist=2, hold=0.0)  # a stuck body's e jitters within +-5 % of v0: not a reason to wait
    assert [rule.update(res("sticking", 1.0, e=e)) for e in (0.04, -0.04)] == [False, True]
    with pytest.raises(ValueError, match="persist"):
        StopRule(0)


def test_stop_rule_holds_a_stuck_outcome_as_long_as_the_contact_before_it():
    """Contact at t = 1; the aggregate first looks stuck at t = 3 (its deepest compression, say): sticking is
    final only at t >= 5, and a rebound at t = 4 restarts the count; a bounce needs no hold."""
    rule = StopRule(persist=2, hold=1.0)
    seq = [res("sticking", 1.0, t=t, contact=1.0) for t in (3.0, 3.5, 4.5)] + [res("sticking", 1.0, t=5.0, contact=1.0)]
    assert [rule.update(r) for r in seq] == [False, False, False, True]
    rule = StopRule(persist=2, hold=1.0)
    seq = [res("sticking", 1.0, t=3.0, contact=1.0), res("sticking", 1.0, t=3.5, contact=1.0),
           res("bouncing", 0.0, t=4.0, contact=1.0), res("bouncing", 0.0, t=4.5, contact=1.0)]
    assert [rule.update(r) for r in seq] == [False, False, False, True]
    rule = StopRule(persist=2, hold=1.0)  # broken up with nothing on the target: nothing to hold
    assert [rule.update(res("fragmentation", 0.0, t=t, contact=1.0)) for t in (3.0, 3.5)] == [False, True]
    rule = StopRule(persist=2, hold=1.0)  # pieces still sliding on the target: they may yet stop there
    sliding = [{**res("fragmentation", 0.0, t=t, contact=1.0), "sliding_mass_fraction": 0.3} for t in (3.0, 3.5, 5.0)]
    assert [rule.update(r) for r in sliding] == [False, False, True]


def test_a_projectile_not_moving_toward_the_target_is_refused():
    with pytest.raises(ValueError, match="v0"):
        classify(*join(block(2, [0, 0, DX], [0, 0, 0])), WALL, UP, 0.0)


# ---- two bodies: the classifier over both bodies' particles ---------------------------------------------------
def body_target(*parts, phi=None, phi_initial=None):
    x = np.concatenate([p[0] for p in parts])
    v = np.concatenate([p[1] for p in parts])
    return BodyTarget(x, np.full(len(x), H), v, np.ones(len(x)), phi, phi_initial)


TARGET = block(6, [0, 0, -6 * DX], [0, 0, 0])  # 216 particles, top layer at z = -DX


def test_two_separated_bodies_moving_apart_bounce_with_both_intact():
    """The 64-particle projectile 11 dx above the 216-particle target (beyond 2 h), leaving at 0.2 v0: two pieces,
    the projectile's whole: bouncing, e = 0.2, Table 3's B1 (m1 = m_t, m2 = m_p)."""
    r = run([block(4, [0, 0, 10 * DX], [0, 0, 0.2])], target=body_target(TARGET))
    assert r["outcome"] == "bouncing" and r["target_kind"] == "body"
    assert r["restitution"] == pytest.approx(0.2) and r["n_pieces"] == 2
    assert r["outcome_type"] == "B1"
    assert r["populations"]["largest"] == pytest.approx(216 / 64) and r["populations"]["second"] == 1.0
    assert r["populations"]["power_law"] == 0.0 and r["populations"]["single"] == 0.0
    assert r["transferred_mass_fraction"] == 0.0 and r["eroded_mass_fraction"] == 0.0
    # the same bodies still closing in: approaching, undecided
    r = run([block(4, [0, 0, 10 * DX], [0, 0, -0.2])], target=body_target(TARGET))
    assert r["outcome"] == "undecided" and r["unsettled_mass_fraction"] == 1.0


def test_the_contact_normal_of_two_spheres_is_their_line_of_centres_at_first_touch():
    """Straight-line approach at the relative velocity: head-on along the axis; at b = 0.5 (the offset half of
    R1 + R2) the line of centres is 30 degrees off it; a projectile that misses, or a box, has none."""
    sphere = {"shape": "sphere", "radius": 0.5e-3, "center": [0.0, 0.0, 0.0]}
    up = {**sphere, "center": [0.0, 0.0, 1.05e-3]}
    np.testing.assert_allclose(contact_normal(up, sphere, [0.0, 0.0, -2.0]), [0.0, 0.0, 1.0], atol=1e-15)
    oblique = {**sphere, "center": [0.5e-3, 0.0, 1.05e-3]}
    np.testing.assert_allclose(contact_normal(oblique, sphere, [0.0, 0.0, -2.0]), [0.5, 0.0, np.sqrt(0.75)],
                               atol=1e-12)
    assert contact_normal({**sphere, "center": [1.1e-3, 0.0, 1.05e-3]}, sphere, [0.0, 0.0, -2.0]) is None
    assert contact_normal(up, sphere, [0.0, 0.0, 2.0]) is None  # moving apart
    assert contact_normal(up, {"shape": "box", "size": [4e-3] * 3, "center": [0.0, 0.0, -1e-3]}, [0, 0, -2]) is None


def test_an_oblique_rebound_has_its_restitution_along_the_contact_normal():
    """The projectile met the target at 30 degrees off the impact axis (b = 0.5) and leaves at (0.6, 0, 0.1) v0:
    along the axis e = 0.1; along the contact normal e_n = (0.6 sin 30 + 0.1 cos 30) / cos 30 (the approach's
    normal speed is v0 cos 30)."""
    n_c = [0.5, 0.0, np.sqrt(0.75)]
    x, v, m, h = join(block(4, [0, 0, 10 * DX], [0.6, 0, 0.1]))
    r = classify(x, v, m, h, body_target(TARGET), UP, 1.0, contact_normal=n_c)
    assert r["outcome"] == "bouncing" and r["restitution"] == pytest.approx(0.1)
    assert r["normal_restitution"] == pytest.approx((0.3 + 0.1 * np.sqrt(0.75)) / np.sqrt(0.75), rel=1e-12)
    head_on = classify(x, v, m, h, body_target(TARGET), UP, 1.0)  # no contact normal: e_n is e
    assert head_on["normal_restitution"] == head_on["restitution"]


def test_two_bodies_touching_at_rest_are_one_piece_sticking_and_compaction_tells_penetration():
    proj = block(4, [0, 0, 0.0], [0, 0, 0.01])  # dx above the target's top layer, moving together with it
    n_t = len(TARGET[0])
    flat = dict(phi=np.full(n_t, 0.15), phi_initial=np.full(n_t, 0.15))
    r = classify(*join(proj), body_target(TARGET, **flat), UP, V0, True, np.full(64, 0.15), np.full(64, 0.15))
    assert r["outcome"] == "sticking" and r["n_pieces"] == 1 and r["transferred_mass_fraction"] == 1.0
    assert r["outcome_type"] == "S1" and r["populations"]["largest"] == pytest.approx(280 / 64)
    dense = dict(phi=np.full(n_t, 0.18), phi_initial=np.full(n_t, 0.15))  # compacted by 0.03 > COMPACTED
    r = classify(*join(proj), body_target(TARGET, **dense), UP, V0, True, np.full(64, 0.2), np.full(64, 0.15))
    assert r["outcome"] == "sticking" and r["outcome_type"] == "S3"
    # touching but the projectile moving off at 0.3 v0: two pieces, still in contact: undecided
    r = run([block(4, [0, 0, 0.0], [0, 0, 0.3])], target=body_target(TARGET))
    assert r["outcome"] == "undecided" and r["n_pieces"] == 2 and r["unsettled_mass_fraction"] == 1.0


def test_both_bodies_in_single_particles_flying_apart_is_fragmentation():
    """Every particle of both bodies alone (5 dx apart), moving away from the origin at v = x / (1 ms): the
    largest piece (one particle) is far below half the larger body: fragmentation, all in the sub-resolution
    population."""
    g = np.arange(8) * 5 * DX
    pts = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T - 17.5 * DX  # 512 points
    proj, targ = pts[:64], pts[64:]
    t = BodyTarget(targ, np.full(448, H), targ / 1e-3, np.ones(448))
    r = classify(proj, proj / 1e-3, np.ones(64), np.full(64, H), t, UP, V0)
    assert r["outcome"] == "fragmentation" and r["n_pieces"] == 512 and r["outcome_type"] == "F1"
    assert r["populations"]["largest"] == r["populations"]["second"] == pytest.approx(1 / 64)
    assert r["populations"]["power_law"] == 0.0 and r["populations"]["single"] == pytest.approx(510 / 64)


def test_a_piece_of_the_target_carried_away_is_erosion():
    """The projectile leaves as 64 single particles; a 27-particle block of the target flies off too: the target's
    piece lost 27 particles (0.42 projectile masses), nothing of the projectile stays: erosion (F2)."""
    g = np.arange(4) * 5 * DX
    singles = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T + [0, 0, 40 * DX]
    chunk = block(3, [0, 0, 10 * DX], [0, 0, 0.3])
    r = classify(singles, np.tile([0, 0, 0.5], (64, 1)), np.ones(64), np.full(64, H), body_target(TARGET, chunk),
                 UP, V0)
    assert r["outcome"] == "erosion" and r["outcome_type"] == "F2"
    assert r["eroded_mass_fraction"] == pytest.approx(27 / 64) and r["transferred_mass_fraction"] == 0.0
    assert r["populations"]["largest"] == pytest.approx(216 / 64) and r["populations"]["second"] == pytest.approx(27 / 64)
    assert r["populations"]["single"] == pytest.approx(1.0)
    # the same target piece leaving beside a rebounding, whole projectile: bouncing with mass transfer (B2)
    r = run([block(4, [20 * DX, 0, 20 * DX], [0, 0, 0.2])], target=body_target(TARGET, chunk))
    assert r["outcome"] == "bouncing" and r["outcome_type"] == "B2" and r["eroded_mass_fraction"] == pytest.approx(27 / 64)


def test_the_bounce_share_is_half_the_smaller_body():
    """A rebounding piece of 32 of the 64 projectile particles (the rest in singles flying off) still bounces; 27
    of them do not: the projectile broke on the intact target, which keeps none of it (fragmentation, F1)."""
    def case(k):
        piece = block(4, [0, 0, 10 * DX], [0, 0, 0.2])
        piece = (piece[0][:k], piece[1][:k])
        xs = np.array([[(j + 1) * 5 * DX, 30 * DX, 20 * DX] for j in range(64 - k)])
        return run([piece, (xs, np.tile([0.0, 0.3, 0.3], (len(xs), 1)))], target=body_target(TARGET))
    assert case(32)["outcome"] == "bouncing"
    r = case(27)
    assert r["outcome"] == "fragmentation" and r["outcome_type"] == "F1"


def test_the_wall_piece_is_one_of_the_four_populations():
    """The wall fragmentation case above (8 stuck, 8 flying pieces of 8, 8 singles): the stuck mass is the wall's
    piece; the target gained 8 of 80 (> 5 %): Table 3's S4, mass transfer."""
    stuck = block(2, [0, 0, 0.5 * DX], [0, 0, 0])
    pieces = [block(2, [10 * DX * (k + 1), 0, 5 * DX], [0.3, 0, 0.1]) for k in range(8)]
    singles = [block(1, [-10 * DX * (k + 1), 0, 5 * DX], [-0.3, 0, 0.05]) for k in range(8)]
    r = run([stuck, *pieces, *singles])
    pop = r["populations"]
    assert pop["largest"] == pytest.approx(0.1) and pop["second"] == pytest.approx(0.1)
    assert pop["power_law"] == pytest.approx(0.7) and pop["single"] == pytest.approx(0.1)
    assert r["outcome_type"] == "S4" and r["target_kind"] == "wall"
    bounce = run([block(5, [0, 0, 3 * DX], [0, 0, 0.2])])
    assert bounce["outcome_type"] == "B1" and bounce["populations"]["largest"] == 1.0


def test_a_runs_summary_carries_the_classifier_over_both_bodies(tmp_path):
    """`run` of the two-body map scene (the fragmentation diagnostic) for 5 steps: its summary holds the outcome
    classifier's result over both bodies -- still approaching, so undecided, with the four populations (the two
    whole bodies, 251 particles each at 4 per radius)."""
    from mpisph import jobs
    from mpisph.app.run import run_scene
    from mpisph.scene import reader
    run = run_scene(reader.load(jobs.path("map_two_bodies")), tmp_path / "r", max_steps=5, quiet=True)
    res = run.summary["diagnostics"]["outcome"]
    assert res["target_kind"] == "body" and res["outcome"] == "undecided" and res["n_pieces"] == 2
    assert res["unsettled_mass_fraction"] == pytest.approx(1.0) and res["impact_speed_m_s"] == pytest.approx(1.0)
    pop = res["populations"]
    assert pop["largest"] == pytest.approx(1.0) == pop["second"] and pop["largest_particles"] == 251
