"""Scene checks (mpisph.scene.checks): overlapping bodies, bodies in or beyond a wall, diagnostics that cannot see
an impact, a kernel too short for its lattice; every shipped and test scene still validates without a warning."""
import re
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest

from mpisph import diagnostics, jobs
from mpisph.scene import reader as scene
from mpisph.app import cli
from mpisph.errors import ConfigError
from mpisph.physics.kernels import SUPPORT
from mpisph.scene.checks import H_OVER_DX_TESTED, SceneWarning
from mpisph.scene.shapes import Region, gap

ROOT = Path(__file__).resolve().parents[2]
DX = 1.0e-4  # m
R = 5.0e-4  # m: 5 spacings


def sphere(name, center, velocity=(0.0, 0.0, 0.0), radius=R):
    return {"name": name, "shape": "sphere", "material": "el", "radius": radius, "spacing": DX,
            "center": list(center), "velocity": list(velocity)}


def box(name, center, size):
    return {"name": name, "shape": "box", "material": "el", "spacing": DX, "center": list(center), "size": list(size)}


def raw(bodies, walls=(), diagnostics_=None, effects=None):
    r = {"scene": {"dim": 3}, "effects": effects or {},
         "materials": {"el": {"eos": "linear", "rho0": 1000.0, "K0": 1e6, "mu": 5e5}},
         "bodies": list(bodies), "walls": list(walls)}
    if diagnostics_:
        r["diagnostics"] = diagnostics_
    return r


def one_line_error(r, *parts):
    with pytest.raises(ConfigError) as e:
        scene.resolve(r)
    msg = str(e.value)
    assert "\n" not in msg
    for part in parts:
        assert part in msg, msg
    return msg


def resolves_quietly(r):
    with warnings.catch_warnings():
        warnings.simplefilter("error", SceneWarning)
        return scene.resolve(r)


def warns(r, *parts):
    with pytest.warns(SceneWarning) as rec:
        scene.resolve(r)
    msg = str(rec[0].message)
    assert "\n" not in msg
    for part in parts:
        assert part in msg, msg


# ---- geometry of the checks --------------------------------------------------------------------------------------
def test_gap_between_regions():
    ball = lambda c, r: Region("ball", np.array(c, float), radius=r)
    cube = lambda c, h: Region("box", np.array(c, float), half=np.full(3, h))
    ring = lambda c, r, ri: Region("ring", np.array(c, float), radius=r, inner=ri)
    assert gap(ball([0, 0, 0], 1), ball([3, 4, 0], 2)) == pytest.approx(2.0)
    assert gap(ball([0, 0, 0], 1), ball([0, 0, 0], 1)) == pytest.approx(-2.0)
    assert gap(cube([0, 0, 0], 1), ball([3, 0, 0], 1)) == pytest.approx(1.0)
    assert gap(cube([0, 0, 0], 1), ball([2, 2, 0], 1)) == pytest.approx(np.sqrt(2) - 1)  # edge, not face
    assert gap(cube([0, 0, 0], 1), cube([3, 3, 0], 1)) == pytest.approx(np.sqrt(2))
    assert gap(cube([0, 0, 0], 1), cube([1.5, 0, 0], 1)) == pytest.approx(-0.5)
    assert gap(ring([0, 0, 0], 3, 2), ball([0, 0, 0], 1)) == pytest.approx(1.0)  # in the hole, 1 from the rim
    assert gap(ball([0.5, 0, 0], 1), ring([0, 0, 0], 3, 2)) == pytest.approx(0.5)  # off-centre, still in the hole
    assert gap(ball([1.5, 0, 0], 1), ring([0, 0, 0], 3, 2)) == pytest.approx(-0.5)  # crosses the inner rim
    assert gap(ring([0, 0, 0], 3, 2), ring([7, 0, 0], 3, 2)) == pytest.approx(1.0)


# ---- bodies against each other ------------------------------------------------------------------------------------
def test_bodies_at_the_same_centre_are_an_error():
    one_line_error(raw([sphere("a", [0, 0, 0]), sphere("b", [0, 0, 0])]), "bodies.a and bodies.b overlap by 0.001 m")


def test_overlap_within_the_lattice_band_is_a_warning():
    # the material surface of a carved sphere lies within half a spacing of its radius: 0.5 dx of overlap may be meant
    warns(raw([sphere("a", [0, 0, 0]), sphere("b", [2 * R - 0.5 * DX, 0, 0])]), "bodies.a and bodies.b", "5e-05 m")
    one_line_error(raw([sphere("a", [0, 0, 0]), sphere("b", [2 * R - 1.5 * DX, 0, 0])]), "overlap by 0.00015 m")
    resolves_quietly(raw([sphere("a", [0, 0, 0]), sphere("b", [2 * R + 0.1 * DX, 0, 0])]))


def test_boxes_are_checked_by_their_lattice():
    # size 1.5 dx holds one lattice row, whose material is 1 dx thick: rows one spacing apart touch, no more
    thin = [1.5 * DX, 1.5 * DX, 1.5 * DX]
    resolves_quietly(raw([box("a", [0, 0, 0], thin), box("b", [DX, 0, 0], thin)]))
    one_line_error(raw([box("a", [0, 0, 0], thin), box("b", [0.9 * DX, 0, 0], thin)]), "bodies.a and bodies.b overlap")


def test_2d_ring_around_a_circle():
    mats = {"el": {"eos": "linear", "rho0": 1000.0, "K0": 1e6, "mu": 5e5}}
    ring = {"name": "ring", "shape": "ring", "material": "el", "radius": 1e-3, "inner_radius": 6e-4, "spacing": DX}
    core = {"name": "core", "shape": "circle", "material": "el", "radius": 3e-4, "spacing": DX}
    r = {"scene": {"dim": 2}, "materials": mats, "bodies": [ring, core]}
    resolves_quietly(r)  # the circle sits in the ring's hole
    core["center"] = [5e-4, 0.0]
    one_line_error(r, "bodies.ring and bodies.core overlap by 0.0002 m")


# ---- bodies against walls -----------------------------------------------------------------------------------------
def test_sphere_centred_on_the_wall_is_an_error():
    wall = {"axis": "z", "position": 0.0, "side": "below"}
    one_line_error(raw([sphere("agg", [0, 0, 0])], [wall]), "bodies.agg reaches 0.0005 m into walls[0]", "solid z < 0")


def test_body_wholly_beyond_a_wall_is_an_error():
    wall = {"axis": "x", "position": 1e-3, "side": "above"}
    one_line_error(raw([sphere("agg", [2e-3, 0, 0])], [wall]), "bodies.agg lies wholly inside walls[0]",
                   "solid x > 0.001 m", "0.0005 m inside")


def test_contact_with_a_wall_within_half_a_spacing_is_a_warning():
    wall = {"axis": "z", "position": 0.0, "side": "below"}
    warns(raw([sphere("agg", [0, 0, R - 0.5 * DX])], [wall]), "bodies.agg reaches 5e-05 m into walls[0]")
    resolves_quietly(raw([sphere("agg", [0, 0, R + DX])], [wall]))
    # a box's lattice is exact: its bottom row half a spacing above the plane touches it
    resolves_quietly(raw([box("blk", [0, 0, 2.5 * DX], [4 * DX] * 3)], [wall]))
    one_line_error(raw([box("blk", [0, 0, 2.4 * DX], [4 * DX] * 3)], [wall]), "bodies.blk reaches 1e-05 m")


# ---- the kernel against the lattice --------------------------------------------------------------------------------
def with_h(r, h_over_dx, kernel="cubic"):
    r["numerics"] = {"h_over_dx": h_over_dx, "kernel": kernel}
    return r


@pytest.mark.parametrize("kernel", ["cubic", "wendland_c2", "cubic_tc"])
def test_kernel_shorter_than_the_spacing_is_an_error(kernel):
    # the support 2 h must reach the nearest neighbours, one spacing away: h_over_dx > 1 / 2
    for h in (0.2, 0.5):
        msg = one_line_error(with_h(raw([sphere("a", [0, 0, 0])]), h, kernel), f"numerics.h_over_dx = {h!r}",
                             "allowed h_over_dx > 0.5", f"the {kernel} kernel's support 2 h",
                             "1 spacing away on the cubic lattice of bodies.a")
        assert msg.startswith("numerics.h_over_dx")


def test_kernel_bound_holds_on_the_triangular_lattice():
    mats = {"el": {"eos": "linear", "rho0": 1000.0, "K0": 1e6, "mu": 5e5}}
    disc = {"name": "disc", "shape": "circle", "material": "el", "radius": 5e-4, "spacing": DX, "lattice": "triangular"}
    r = {"scene": {"dim": 2}, "materials": mats, "bodies": [disc]}
    one_line_error(with_h(r, 0.45), "numerics.h_over_dx = 0.45", "triangular lattice of bodies.disc")
    warns(with_h(r, 0.55), "numerics.h_over_dx = 0.55", "outside 1.2-1.5")


def test_h_over_dx_outside_the_tested_range_is_a_warning():
    lo, hi = H_OVER_DX_TESTED
    assert lo * SUPPORT > 1.0  # the tested range is well above the refusal
    for h in (0.51, 1.0, 1.6, 3.0):
        warns(with_h(raw([sphere("a", [0, 0, 0])]), h), f"numerics.h_over_dx = {h!r}", "outside 1.2-1.5",
              "docs/ACCURACY.md")
    for h in (lo, 1.3, hi):
        resolves_quietly(with_h(raw([sphere("a", [0, 0, 0])]), h))


def test_tested_h_over_dx_range_is_the_one_docs_accuracy_measured():
    text = (ROOT / "docs" / "ACCURACY.md").read_text()
    measured = sorted({float(v) for v in re.findall(r"\| h_over_dx = ([0-9.]+) \|", text)})
    assert measured and (measured[0], measured[-1]) == H_OVER_DX_TESTED, measured


# ---- diagnostics -------------------------------------------------------------------------------------------------
def test_only_existing_diagnostics_are_accepted():
    assert set(scene.CHOICES[("diagnostics", "kind")]) == {"none", *diagnostics.KINDS}
    for kind in ("wave", "rings"):
        one_line_error(raw([sphere("a", [0, 0, 0])], diagnostics_={"kind": kind}),
                       f"diagnostics.kind = {kind!r}: allowed none, bounce, penetration, fragmentation")
    for key in ("wall_axis", "wall_position"):
        one_line_error(raw([sphere("a", [0, 0, 0])], diagnostics_={"kind": "none", key: 0}), f"unknown key {key!r}")


def test_diagnostics_keys_must_be_read():
    a, b = sphere("a", [0, 0, 0]), sphere("b", [0, 0, 3 * R], [0, 0, -1])
    wall = {"axis": "z", "position": -R - DX, "side": "below"}
    one_line_error(raw([a], diagnostics_={"projectile": "a"}), "diagnostics.projectile = 'a'", "kind = 'none'")
    one_line_error(raw([a, b], [wall], {"kind": "bounce", "projectile": "c"}), "diagnostics.projectile = 'c': allowed a, b")
    one_line_error(raw([a, b], [wall], {"kind": "fragmentation", "projectile": "b", "target": "a"}),
                   "diagnostics.target = 'a': read only by kind = 'penetration' or 'bounce'")
    one_line_error(raw([a], diagnostics_={"kind": "bounce"}), "needs a [[walls]] target or diagnostics.target")
    one_line_error(raw([a, b], diagnostics_={"kind": "bounce", "projectile": "b", "target": "b"}),
                   "projectile and target are both bodies.b")
    one_line_error(raw([a, b], diagnostics_={"kind": "penetration", "projectile": "a", "target": "a"}),
                   "projectile and target are both bodies.a")


def test_projectile_moving_away_is_a_warning():
    wall = {"axis": "z", "position": 0.0, "side": "below"}
    away = sphere("agg", [0, 0, R + DX], [0, 0, 0.2])
    warns(raw([away], [wall], {"kind": "bounce", "projectile": "agg"}), "bodies.agg does not approach walls[0]",
          "+0.2 m/s")
    towards = sphere("agg", [0, 0, R + DX], [0, 0, -0.2])
    resolves_quietly(raw([towards], [wall], {"kind": "bounce", "projectile": "agg"}))
    at_rest = sphere("agg", [0, 0, R + DX])
    warns(raw([at_rest], [wall], {"kind": "fragmentation", "projectile": "agg"}), "+0 m/s")
    resolves_quietly(raw([at_rest], [wall], {"kind": "bounce", "projectile": "agg"}, {"gravity": True}))
    # two bodies: relative velocity along the line of centres
    t, p = box("dust", [0, 0, -R], [2e-3, 2e-3, 2 * R]), sphere("bead", [0, 0, R + DX], [0, 0, 0.1])
    t["velocity"] = [0.0, 0.0, 0.3]  # the target catches up with the projectile
    resolves_quietly(raw([t, p], diagnostics_={"kind": "penetration", "projectile": "bead", "target": "dust"}))
    t["velocity"] = [0.0, 0.0, 0.0]
    warns(raw([t, p], diagnostics_={"kind": "penetration", "projectile": "bead", "target": "dust"}),
          "bodies.bead does not approach bodies.dust")


def test_cli_prints_scene_warnings_as_one_line(monkeypatch, capsys):
    monkeypatch.setattr(warnings, "showwarning", warnings.showwarning)  # restored after the test
    cli._show_scene_warnings(None)
    warnings.warn_explicit("bodies.a reaches 1 m into walls[0]", SceneWarning, "x.py", 1)
    assert capsys.readouterr().err == "mpisph: warning: bodies.a reaches 1 m into walls[0]\n"


# ---- every scene shipped or used by the tests still validates --------------------------------------------------------
SCENES = sorted(jobs.DIR.glob("*.toml")) + sorted((ROOT / "tests").rglob("*.toml"))


#: the warnings a shipped scene is meant to give: the seed's shifted curve puts phi2 = 0.33 below phi0 = 0.35; the
#: interface bar is one body whose second piece its driver makes (mpisph.calibration.tension, interface = True)
EXPECTED = {"fragmentation_shifted": "phi0 = 0.35 >= phi2 = 0.33", "interface_bar_2d": "one body and no wall"}


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_shipped_scenes_validate_without_warnings(path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SceneWarning)
        scene.resolve(tomllib.loads(path.read_text()), str(path))
    got = [str(w.message) for w in caught if issubclass(w.category, SceneWarning)]
    want = EXPECTED.get(path.stem)
    assert (len(got) == 1 and want in got[0]) if want else not got, got
