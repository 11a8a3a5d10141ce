"""`python -m mpisph map` (mpisph/app/collision_map.py): the grid syntax and its errors, the projectile keys, and a
small map end to end (serial, restarted after a lost case, and on 2 ranks), the map plot."""
import csv
import json

import numpy as np
import pytest

from mpisph import jobs
from mpisph.scene import reader as scene
from mpisph.scene import shapes
from mpisph.app.collision_map import axis_positions, colour_field, compare_statements, expand, main, parse_grid, plot
from mpisph.errors import ConfigError

# 3 particles per radius (123 particles), caps small enough for seconds per case
TINY = ["--set", "bodies.aggregate.spacing=1.6666666666666666e-4", "--check", "0.05", "--persist", "2"]


def test_ranges_expand_to_log_and_linear_values():
    (k1, v1), (k2, v2) = parse_grid(["impact_speed=log:0.1:10:3", "materials.dust.phi0=lin:0.15:0.35:3"])
    assert (k1, k2) == ("impact_speed", "materials.dust.phi0")
    assert np.allclose([float(v) for v in v1], [0.1, 1.0, 10.0])
    assert np.allclose([float(v) for v in v2], [0.15, 0.25, 0.35])
    assert parse_grid(["impact_speed=0.2,1"]) == [("impact_speed", ["0.2", "1"])]


@pytest.mark.parametrize("items, words", [
    (["impact_speed=log:0:10:3"], ["impact_speed", "log:0:10:3", "LO > 0"]),
    (["impact_speed=log:1:10:0"], ["impact_speed", "N >= 1"]),
    (["impact_speed=lin:1:x:3"], ["impact_speed", "lin:LO:HI:N"]),
    (["impact_speed=-1,2"], ["impact_speed=-1", "> 0"]),
    (["a.b=1", "c.d=2", "e.f=3"], ["3 times", "one or two"]),
    (["a.b=1", "a.b=2"], ["a.b", "twice"]),
    (["a.b"], ["a.b", "KEY=v1,v2"]),
])
def test_a_bad_grid_is_one_line_naming_key_value_and_what_is_allowed(items, words):
    one_line_naming(lambda: parse_grid(items), words)


def one_line_naming(call, words):
    """`call()` raises a one-line ConfigError holding every one of `words`."""
    with pytest.raises(ConfigError) as e:
        call()
    msg = str(e.value)
    assert "\n" not in msg and all(w in msg for w in words), msg


def test_an_unknown_scene_key_is_refused_before_any_case_runs(tmp_path):
    with pytest.raises(ConfigError, match="phi00") as e:
        main(["map_aggregate_wall", "--vary", "impact_speed=1", "--vary", "materials.dust.phi00=0.1,0.2",
              "--out", str(tmp_path / "m")])
    assert "allowed" in str(e.value) and not (tmp_path / "m").exists()
    with pytest.raises(ConfigError, match="--cap = 0"):
        main(["map_aggregate_wall", "--vary", "impact_speed=1", "--cap", "0", "--out", str(tmp_path / "m")])


def test_impact_speed_keeps_the_direction_and_projectile_radius_the_gap():
    base = scene.load(jobs.path("map_aggregate_wall"))
    sc = scene.load(jobs.path("map_aggregate_wall"), expand(base, ["impact_speed=3.5", "projectile_radius=2e-4"]))
    b = sc["bodies"][0]
    assert b["velocity"] == pytest.approx([0.0, 0.0, -3.5])
    assert b["radius"] == pytest.approx(2e-4)
    gap0 = base["bodies"][0]["center"][2] - base["bodies"][0]["radius"]
    assert b["center"][2] - b["radius"] == pytest.approx(gap0)


def test_statements_are_compared_where_the_map_has_cases():
    rows = [{"case": 0, "impact_speed": "0.2", "materials.dust.phi0": "0.15", "outcome": "bouncing",
             "provisional": "bouncing", "restitution": 0.21, "stuck_mass_fraction": 0.0, "n_fragments": 1},
            {"case": 1, "impact_speed": "5", "materials.dust.phi0": "0.35", "outcome": "fragmentation",
             "provisional": "fragmentation", "restitution": 0.1, "stuck_mass_fraction": 0.6, "n_fragments": 9}]
    checks = compare_statements(rows, ["impact_speed", "materials.dust.phi0"])
    assert [c["verdict"] for c in checks] == ["agrees", "disagrees", "placed only (another projectile)"]
    assert checks[1]["cases"] == [1]
    assert all(c["verdict"] == "not on this map" for c in compare_statements(rows, ["impact_speed", "x.y"]))


@pytest.mark.slow
def test_a_small_map_decides_its_cases_and_a_restart_keeps_the_finished_ones(tmp_path, capsys):
    """2 cases of the map's scene at its 4 particles per radius (251 particles): the 0.2 m/s aggregate bounces
    with the lab's e (0.202 measured, the bounce diagnostic's value at this resolution), the 10 m/s one breaks up
    into many pieces; each case stops when decided, long before the cap. A map started again on the same folder
    runs nothing; with one outcome lost (a killed map) it runs that case only and finds the same outcome to the
    last bit."""
    out = tmp_path / "m"
    args = ["map_aggregate_wall", "--vary", "impact_speed=0.2,10", "--vary", "materials.dust.phi0=0.15",
            "--out", str(out)]
    assert main(args) == 0
    rows = list(csv.DictReader(open(out / "map.csv")))
    assert [r["impact_speed"] for r in rows] == ["0.2", "10"]
    assert rows[0]["outcome"] == "bouncing" and 0.15 < float(rows[0]["restitution"]) < 0.25
    assert rows[1]["outcome"] == "fragmentation" and int(rows[1]["n_fragments"]) > 20
    assert float(rows[1]["largest_fragment_mass_fraction"]) < 0.5
    for r in rows:
        assert r["decided"] == "True" and float(r["time_s"]) < float(r["cap_s"])
    assert (out / "map.png").stat().st_size > 10_000
    first = json.loads((out / "case_001" / "outcome.json").read_text())
    capsys.readouterr()
    assert main(args) == 0
    assert "2 already done" in capsys.readouterr().out
    (out / "case_001" / "outcome.json").unlink()
    assert main(args) == 0
    log = capsys.readouterr().out
    assert "1 already done" in log and "1 to run" in log and "case 1 (" in log and "case 0 (" not in log
    again = json.loads((out / "case_001" / "outcome.json").read_text())
    for k in ("outcome", "restitution", "stuck_mass_fraction", "fragment_mass_fractions", "steps", "time_s"):
        assert again[k] == first[k], k


def test_a_folder_holding_another_map_is_refused(tmp_path):
    """A finished case is kept only if it is this map's: same values, job, --set and stop options."""
    out = tmp_path / "m"
    (out / "case_000").mkdir(parents=True)
    (out / "case_000" / "outcome.json").write_text(json.dumps({"settings": ["impact_speed=9"]}))
    with pytest.raises(ConfigError, match="another case"):
        main(["map_aggregate_wall", "--vary", "impact_speed=1", "--out", str(out)])
    ident = {"settings": ["impact_speed=1"], "job": "map_aggregate_wall.toml", "set": [],
             "stop": {"check": 0.025, "persist": 3, "cap": 12.0, "t_max": None, "max_steps": None, "target": None}}
    (out / "case_000" / "outcome.json").write_text(json.dumps({"identity": ident}))
    with pytest.raises(ConfigError, match=r"cap.*20\.0"):
        main(["map_aggregate_wall", "--vary", "impact_speed=1", "--cap", "20", "--out", str(out)])
    with pytest.raises(ConfigError, match="set"):
        main(["map_aggregate_wall", "--vary", "impact_speed=1", "--set", "materials.dust.K0=2e4", "--out", str(out)])


@pytest.mark.slow
def test_map_on_two_ranks_runs_the_cases_side_by_side_with_the_serial_results(mpi, tmp_path):
    args = ["map", "map_aggregate_wall", "--vary", "impact_speed=0.5,4", "--vary", "materials.dust.phi0=0.25",
            *TINY, "--cap", "1.5"]
    mpi.checked(mpi.run_mpisph(*args, "--out", tmp_path / "a", timeout=600))
    res = mpi.checked(mpi.run_mpisph(*args, "--out", tmp_path / "b", ranks=2, timeout=600))
    assert "2 group(s)" in res.stdout
    a = json.loads((tmp_path / "a" / "map.json").read_text())["rows"]
    b = json.loads((tmp_path / "b" / "map.json").read_text())["rows"]
    for ra, rb in zip(a, b):
        assert rb["ranks"] == 1
        for k in ("outcome", "restitution", "stuck_mass_fraction", "steps", "time_s"):
            assert rb[k] == ra[k], k


# ---- the two-body keys (jobs/map_two_bodies.toml: projectile R1 = 0.5 mm at z = 1.05 mm moving -z at 1 m/s,
# target R2 = 0.5 mm at the origin at rest: the surface gap g = 0.05 mm) ------------------------------------------
R1, GAP = 0.5e-3, 0.05e-3


def two_body(settings):
    base = scene.load(jobs.path("map_two_bodies"))
    sc = scene.load(jobs.path("map_two_bodies"), expand(base, settings))
    return {b["name"]: b for b in sc["bodies"]}, sc


def test_size_ratio_and_impact_parameter_place_the_projectile_at_the_touching_distance_plus_the_gap():
    """Ratio 4, b = 0.5: R2 = 2 mm, b = 0.5 (R1 + R2) = 1.25 mm along x (the axis normal to the velocity); the
    projectile's centre at sqrt((R1 + R2)^2 - b^2) + g above the target's: after travelling g along -z it touches
    (centre distance R1 + R2). The target is at rest, the projectile has the relative speed."""
    b, _ = two_body(["size_ratio=4", "impact_parameter=0.5", "relative_speed=2.5"])
    p, t = b["projectile"], b["target"]
    assert t["radius"] == pytest.approx(4 * R1) and t["shape"] == "sphere" and t["center"] == [0.0, 0.0, 0.0]
    bb = 0.5 * 5 * R1
    assert p["center"] == pytest.approx([bb, 0.0, np.sqrt((5 * R1) ** 2 - bb ** 2) + GAP], rel=1e-10)
    assert p["velocity"] == pytest.approx([0.0, 0.0, -2.5]) and t["velocity"] == [0.0, 0.0, 0.0]
    touch = np.array(p["center"]) - [0, 0, GAP]
    assert np.linalg.norm(touch) == pytest.approx(5 * R1, rel=1e-10)
    head_on, _ = two_body(["target_radius=1e-3"])
    assert head_on["projectile"]["center"] == pytest.approx([0.0, 0.0, R1 + 1e-3 + GAP], rel=1e-10)
    assert head_on["projectile"]["velocity"] == pytest.approx([0.0, 0.0, -1.0])  # the job's relative speed
    big, _ = two_body(["size_ratio=2", "projectile_radius=2.5e-4"])  # the ratio is to the projectile's radius
    assert big["target"]["radius"] == pytest.approx(5e-4) and big["projectile"]["radius"] == pytest.approx(2.5e-4)


def test_the_flat_target_is_a_wide_box_and_the_impact_parameter_turns_the_velocity():
    """flat: a box 4 x 4 x 2 projectile diameters (4 x 4 x 2 mm) of the target's dust, its top face g below the
    projectile; b / (R1 + R2) = sin(theta) turns the velocity by theta from the face normal."""
    b, sc = two_body(["size_ratio=flat", "impact_parameter=0.5", "relative_speed=2"])
    p, t = b["projectile"], b["target"]
    assert t["shape"] == "box" and t["size"] == pytest.approx([4e-3, 4e-3, 2e-3])
    top = shapes.extent(t, 2)[1]
    assert p["center"][2] - R1 - top == pytest.approx(GAP, rel=1e-9) and p["center"][:2] == [0.0, 0.0]
    assert p["velocity"] == pytest.approx([2 * 0.5, 0.0, -2 * np.sqrt(0.75)])
    assert b == two_body(["target_radius=flat", "impact_parameter=0.5", "relative_speed=2"])[0]


def test_a_truncated_target_keeps_the_region_around_the_first_contact_and_holds_its_cut():
    """target_truncation=3, ratio 4, b = 0.5: the target is built only within 3 R1 of the point the projectile
    first touches (on the line of centres at contact, R2 from the target's centre), and its particles within one
    kernel support 2 h of the cut are boundary particles (held fixed); `none` is the whole sphere. The same on the
    flat target, about its face's point under the projectile."""
    from mpisph.scene import geometry
    b, sc = two_body(["size_ratio=4", "impact_parameter=0.5", "target_truncation=3"])
    p, t = b["projectile"], b["target"]
    touch = np.array(p["center"]) - [0, 0, GAP]  # the projectile's centre at contact
    contact = touch * 4 * R1 / (5 * R1)
    assert t["keep_center"] == pytest.approx(list(contact), rel=1e-10) and t["keep_radius"] == pytest.approx(3 * R1)
    rim = 2 * sc["numerics"]["h_over_dx"] * t["spacing"]
    assert t["keep_rim"] == pytest.approx(rim)
    d = geometry.build_bodies(sc)
    tgt = d["piece"] == 1
    dist = np.linalg.norm(d["x"][tgt] - contact, axis=1)
    assert dist.max() <= 3 * R1 and np.linalg.norm(d["x"][tgt], axis=1).max() <= 4 * R1 + 1e-12
    assert np.array_equal(d["boundary"][tgt] == 1, dist > 3 * R1 - rim)
    assert not d["boundary"][~tgt].any()  # the projectile is free
    _, whole = two_body(["size_ratio=4", "impact_parameter=0.5", "target_truncation=none"])
    full = geometry.build_bodies(whole)
    assert (full["piece"] == 1).sum() > 4 * tgt.sum() and not full["boundary"].any()
    near = np.linalg.norm(full["x"][full["piece"] == 1] - contact, axis=1) <= 3 * R1  # the same lattice points
    assert np.array_equal(full["x"][full["piece"] == 1][near], d["x"][tgt])
    b, _ = two_body(["size_ratio=flat", "target_truncation=2"])
    top = shapes.extent(b["target"], 2)[1]
    assert b["target"]["keep_center"] == pytest.approx([0.0, 0.0, top], abs=1e-15)


@pytest.mark.slow
def test_the_held_rim_of_a_truncated_target_stays_put_while_the_impact_loads_the_rest():
    """Ratio 4 at 2 m/s, the target cut at L = 2 R1 (1,111 particles): over the first 0.2 ms (the contact and its
    wave, ~1 mm at the dust's sound speed) the rim particles keep v = 0 and their positions to the bit, while the
    target particles inside the rim are set moving."""
    import math
    from mpisph.solver.simulation import Simulation
    _, sc = two_body(["size_ratio=4", "relative_speed=2", "target_truncation=2"])
    sim = Simulation(sc)
    tgt = sim.p.piece == 1
    rim = tgt & (sim.p.boundary == 1)
    x0 = {int(g): x.copy() for g, x in zip(sim.p.gid[rim], sim.p.x[rim])}
    sim.run(t_end=2e-4, max_steps=100000)
    p = sim.p
    rim = (p.piece == 1) & (p.boundary == 1)
    assert rim.sum() == len(x0) > 0
    assert np.all(p.v[rim] == 0.0)
    assert all(np.array_equal(x, x0[int(g)]) for g, x in zip(p.gid[rim], p.x[rim]))
    inner = (p.piece == 1) & (p.boundary == 0)
    assert np.abs(p.v[inner]).max() > 0.05  # m/s: the impact reached the target's free part
    assert math.isclose(sim.t, 2e-4, rel_tol=0.05)


def test_the_sponge_lines_the_rim_with_a_damping_rate_rising_as_the_square_of_the_depth():
    """target_sponge=1 (w = R1) at L = 4 R1: the particles between L - rim - w and the rim damp at gamma = 6 (c / w)
    s^2, s their depth into the layer over w, c = sqrt(K0 / rho); none elsewhere (the rim itself is held)."""
    from mpisph.scene import geometry
    b, sc = two_body(["size_ratio=4", "target_truncation=4", "target_sponge=1"])
    t = b["target"]
    assert t["keep_sponge"] == pytest.approx(R1)
    d = geometry.build_bodies(sc)
    tgt = d["piece"] == 1
    dist = np.linalg.norm(d["x"][tgt] - np.asarray(t["keep_center"]), axis=1)
    inner = t["keep_radius"] - t["keep_rim"] - R1
    s = np.clip((dist - inner) / R1, 0, 1)
    c = np.sqrt(sc["materials"]["target_dust"]["K0"] / d["rho"][tgt])
    assert d["sponge_rate"][tgt] == pytest.approx(geometry.SPONGE_STRENGTH * c / R1 * s ** 2, rel=1e-12)
    assert (d["sponge_rate"][tgt][dist < inner] == 0).all() and (d["sponge_rate"][~tgt] == 0).all()
    assert (d["sponge_rate"][tgt] > 0).sum() > 100


@pytest.mark.parametrize("settings, words", [
    (["size_ratio=4", "target_truncation=0.5"], ["target_truncation=0.5", "kernel support", "k > 0.65"]),
    (["size_ratio=4", "target_truncation=wide"], ["target_truncation=wide", "> 0", "none"]),
    (["bodies.target.keep_rim=1e-4"], ["bodies.target.keep_rim", "keep_radius > 0"]),
    (["bodies.target.keep_radius=1e-3", "bodies.target.keep_rim=2e-3"], ["keep_rim", "< keep_radius"]),
    (["bodies.target.keep_radius=1e-3", "bodies.target.keep_rim=3e-4", "bodies.target.keep_sponge=8e-4"],
     ["keep_rim + keep_sponge", "< keep_radius"]),
    (["size_ratio=4", "target_sponge=1"], ["target_sponge=1", "needs target_truncation"]),
    (["size_ratio=4", "target_truncation=1.5", "target_sponge=1"], ["target_truncation=1.5", "sponge", "k > 1.65"]),
    (["size_ratio=4", "target_truncation=4", "target_sponge=1", "diagnostics.energy_ledger=true"],
     ["energy_ledger", "keep_sponge", "allowed"]),
])
def test_bad_truncations_are_refused_in_one_line(settings, words):
    one_line_naming(lambda: two_body(settings), words)


def test_filling_factors_set_each_bodys_material():
    _, sc = two_body(["projectile_phi=0.35", "target_phi=0.2"])
    assert sc["materials"]["dust"]["phi0"] == 0.35 and sc["materials"]["target_dust"]["phi0"] == 0.2
    _, sc = two_body(["phi=0.3"])
    assert sc["materials"]["dust"]["phi0"] == sc["materials"]["target_dust"]["phi0"] == 0.3
    b, _ = two_body(["phi=0.3"])  # no geometry key: the job's geometry as it is
    assert b["projectile"]["center"] == [0.0, 0.0, 1.05e-3]


@pytest.mark.parametrize("settings, words", [
    (["target_phi=0.6"], ["target_phi=0.6", "compressive strength curve", "0.12 <= phi < 0.58"]),
    (["projectile_phi=0.1"], ["projectile_phi=0.1", "0.12 <= phi < 0.58"]),
    (["phi=0.3", "target_phi=0.2"], ["phi=0.3", "either"]),
    (["size_ratio=2", "target_radius=1e-3"], ["target_radius", "size_ratio", "one of"]),
    (["impact_parameter=1"], ["impact_parameter=1", "0 <= b / (R1 + R2) < 1"]),
    (["size_ratio=big"], ["size_ratio=big", "> 0", "flat"]),
    (["relative_speed=0"], ["relative_speed=0", "> 0"]),
])
def test_bad_two_body_values_are_refused_in_one_line(settings, words):
    one_line_naming(lambda: two_body(settings), words)


def test_two_body_keys_need_a_body_target_and_shared_materials_one_filling_factor():
    base = scene.load(jobs.path("map_aggregate_wall"))
    with pytest.raises(ConfigError, match="size_ratio=2.*needs a body target"):
        expand(base, ["size_ratio=2"])
    assert expand(base, ["phi=0.3"]) == ["materials.dust.phi0=0.3"]  # the wall scene's projectile only
    shared = scene.load(jobs.path("two_aggregates"))  # both bodies of materials.dust
    with pytest.raises(ConfigError, match="share materials.dust"):
        expand(shared, ["projectile_phi=0.3", "target_phi=0.2"])
    with pytest.raises(ConfigError, match="--vary impact_parameter=1.5"):
        parse_grid(["impact_parameter=1.5"])


def test_derived_keys_in_set_apply_to_every_case(tmp_path):
    """`--set size_ratio=2` with `--vary relative_speed=...`: refused values named before any case runs."""
    with pytest.raises(ConfigError, match="--set size_ratio=-2"):
        main(["map_two_bodies", "--vary", "relative_speed=1", "--set", "size_ratio=-2", "--out", str(tmp_path / "m")])
    with pytest.raises(ConfigError, match="target_phi=0.7"):
        main(["map_two_bodies", "--vary", "relative_speed=1", "--set", "size_ratio=2", "--vary", "target_phi=0.2,0.7",
              "--out", str(tmp_path / "m")])
    assert not (tmp_path / "m").exists()


@pytest.mark.slow
def test_a_tiny_two_body_map_is_decided_over_both_bodies(tmp_path, capsys):
    """Two equal aggregates at 3 particles per radius (93 + 93 particles), 0.3 and 2 m/s relative, each decided
    before its cap (~12 CPU-s for both): at 0.3 m/s they bounce as two whole bodies (B1, e ~ 0.25); at 2 m/s they
    fuse into one piece (as the issue found at 4 per radius): the whole projectile on the target, nothing eroded,
    the piece compacted (S3, sticking by penetration). With the 2 m/s case lost (a killed map), the same command
    runs that case only and finds it again to the last bit."""
    out = tmp_path / "m"
    sp = "1.6666666666666666e-4"
    args = ["map_two_bodies", "--vary", "relative_speed=0.3,2", "--set", f"bodies.projectile.spacing={sp}",
            "--set", f"bodies.target.spacing={sp}", "--check", "0.05", "--persist", "2", "--out", str(out)]
    assert main(args) == 0
    slow, fast = json.loads((out / "map.json").read_text())["rows"]
    for r in (slow, fast):
        assert r["decided"] and r["time_s"] < r["cap_s"] and r["particles"] == 186 and r["target_kind"] == "body"
        assert r["eroded_mass_fraction"] == pytest.approx(0.0, abs=1e-12)
    assert slow["outcome"] == "bouncing" and slow["outcome_type"] == "B1" and slow["n_pieces"] == 2
    assert 0.15 < slow["restitution"] < 0.35 and slow["transferred_mass_fraction"] == 0.0
    assert slow["populations"]["largest"] == pytest.approx(1.0) == slow["populations"]["second"]
    assert fast["outcome"] == "sticking" and fast["n_pieces"] == 1 and fast["outcome_type"] == "S3"
    assert fast["transferred_mass_fraction"] == pytest.approx(1.0)
    assert fast["populations"]["largest"] == pytest.approx(2.0) and fast["populations"]["largest_compaction"] > 0.01
    rows = list(csv.DictReader(open(out / "map.csv")))
    assert [r["outcome_type"] for r in rows] == ["B1", "S3"]
    (out / "case_001" / "outcome.json").unlink()
    capsys.readouterr()
    assert main(args) == 0
    log = capsys.readouterr().out
    assert "1 already done" in log and "1 to run" in log and "case 1 (" in log and "case 0 (" not in log
    again = json.loads((out / "map.json").read_text())["rows"]
    assert again[0] == slow
    for k in ("outcome", "outcome_type", "transferred_mass_fraction", "populations", "steps", "time_s"):
        assert again[1][k] == fast[k], k


def _row(case, x, y, outcome, kind="body", e=0.0, transferred=0.0):
    return {"case": case, "size_ratio": x, "relative_speed": y, "outcome": outcome, "provisional": outcome,
            "outcome_type": "B1" if outcome == "bouncing" else "S3", "restitution": e, "n_fragments": 1,
            "stuck_mass_fraction": transferred, "transferred_mass_fraction": transferred,
            "eroded_mass_fraction": 0.0, "target_kind": kind, "failed": ""}


def test_the_map_plot_draws_a_flat_axis_by_index_and_a_body_targets_transferred_mass(tmp_path):
    """A size-ratio axis with `flat` is drawn by index with each value its tick; numeric axes sit at their values
    (log where they span a decade); the second panel's colour is the transferred mass against a body target and
    the stuck mass against a wall."""
    pos, ticks, log = axis_positions(["1", "8", "flat"])
    assert pos.tolist() == [0.0, 1.0, 2.0] and ticks == ["1", "8", "flat"] and not log
    pos, ticks, log = axis_positions(["0.2", "1", "3"])
    assert pos.tolist() == [0.2, 1.0, 3.0] and ticks is None and log
    assert not axis_positions(["0.2", "1"])[2]
    rows = [_row(0, "1", "0.2", "bouncing", e=0.3), _row(1, "flat", "0.2", "bouncing", e=0.2),
            _row(2, "1", "3", "sticking", transferred=1.0), _row(3, "flat", "3", "mass_transfer", e=0.05,
                                                                   transferred=0.4)]
    assert colour_field(rows)[0] == "transferred_mass_fraction"
    assert colour_field([{**r, "target_kind": "wall"} for r in rows])[0] == "stuck_mass_fraction"
    png = tmp_path / "map.png"
    plot(rows, [("size_ratio", ["1", "flat"]), ("relative_speed", ["0.2", "3"])], png, title="t")
    assert png.stat().st_size > 10_000
