"""The contact effect (mpisph/effects/contact.py; docs/PHYSICS.md, "Contact between bodies").

Physical facts asserted:
- an interface between two bodies transmits compression and no tension until it has welded: two elastic blocks
  side by side, held in tension, exert no force on each other (each block's rates are those it has alone); in
  compression they push each other apart; welded, they hold each other in tension like one body;
- the interface decision is the pair's, so every pair term stays antisymmetric: the total force of a random
  two-body cloud in mixed tension and compression vanishes to round-off (momentum is exact);
- the gate leaves a single body alone: a scene of one body gives the same bits with the effect on or off;
- seed 5.1.1's symmetry: an aggregate on a free-slip wall under the contact effect (the symmetry plane of a head-on
  collision) follows the two-aggregate collision at twice the speed to 1e-3 of v0 in its whole velocity history.
"""
import json
import warnings

import numpy as np
import pytest
from solver.solver_helpers import elastic, make_sim, rates_now

from mpisph import jobs
from mpisph.scene import reader as scene
from mpisph.app.run import run_scene
from mpisph.errors import ConfigError
from mpisph.errors import SceneWarning

DX = 1.0e-3  # m


def blocks(contact: dict | None, rho: float, weld_pressure: float = float("inf"), p_peak: float = 0.0,
           only_a: bool = False):
    """Two 4 x 3 x 3 elastic blocks touching along x (gap one spacing) at uniform density rho (kg/m^3): rho < rho0
    is tension, rho > rho0 compression. Returns (sim, particles, rates)."""
    box = {"shape": "box", "material": "el", "spacing": DX, "size": [4 * DX * 0.999, 3 * DX * 0.999, 3 * DX * 0.999]}
    bodies = [{**box, "name": "a", "center": [-2.0 * DX, 0.0, 0.0]}]
    if not only_a:
        bodies.append({**box, "name": "b", "center": [2.0 * DX, 0.0, 0.0]})
    sections = {"contact": {"weld_pressure": weld_pressure}} if contact else {}
    sim = make_sim(3, bodies, materials={"el": elastic()}, effects=contact or {}, **sections)
    sim.p.rho[:] = rho
    if "p_peak" in sim.p:
        sim.p.p_peak[:] = p_peak
    q, k = rates_now(sim)
    return sim, q, k


def body_a_force(sim, k):
    n = sim.p.n_local
    a = sim.p.x[:n, 0] < 0.0
    return np.sum(sim.p.m[:n][a, None] * k.dvdt[a], axis=0)


ON = {"contact": True}


def same_to_round_off(a, b):
    """Equal to the last bits of the largest term: two compiled loops (with and without the gate) may contract
    their sums into fused multiply-adds differently."""
    return np.abs(a - b).max() <= 1e-12 * np.abs(b).max()


@pytest.mark.slow
def test_open_interface_transmits_no_tension():
    with pytest.warns(Warning):
        alone_sim, _, alone = blocks(ON, 990.0, only_a=True)
    sim, _, k = blocks(ON, 990.0)
    n_a = alone_sim.p.n_local
    # body a's rows come first (gid order); with b in tension across the interface, nothing reaches them
    assert np.array_equal(k.dvdt[:n_a], alone.dvdt)
    assert np.array_equal(k.drho[:n_a], alone.drho)
    assert np.array_equal(k.dS[:n_a], alone.dS)
    # without the effect the two blocks are one continuum, which pulls a towards b (+x)
    sim_off, _, k_off = blocks(None, 990.0)
    assert body_a_force(sim_off, k_off)[0] > 0.0


@pytest.mark.slow
def test_interface_in_compression_pushes_apart():
    sim, _, k = blocks(ON, 1010.0)
    f = body_a_force(sim, k)
    assert f[0] < 0.0  # a is pushed away from b (-x)
    sim_off, _, k_off = blocks(None, 1010.0)
    assert same_to_round_off(k.dvdt, k_off.dvdt)  # in compression the interface is the continuum's


def test_welded_interface_holds_in_tension():
    # both sides have been pressed beyond the weld pressure: the interface is the material's own
    sim, _, k = blocks(ON, 990.0, weld_pressure=1.0e3, p_peak=2.0e3)
    sim_off, _, k_off = blocks(None, 990.0)
    assert same_to_round_off(k.dvdt, k_off.dvdt)
    assert body_a_force(sim, k)[0] > 0.0
    # pressed below the weld pressure: open, as if b were not there
    with pytest.warns(Warning):
        alone_sim, _, alone = blocks(ON, 990.0, weld_pressure=1.0e3, p_peak=0.5e3, only_a=True)
    sim, _, k = blocks(ON, 990.0, weld_pressure=1.0e3, p_peak=0.5e3)
    assert np.array_equal(k.dvdt[:alone_sim.p.n_local], alone.dvdt)


@pytest.mark.slow
def test_pair_decisions_keep_momentum_exact():
    """A random two-body cloud (jittered, mixed tension and compression, random stresses and velocities): the
    gate takes each pair's decision once for both sides, so the total force still vanishes to round-off."""
    rng = np.random.default_rng(7)
    box = {"shape": "box", "material": "el", "spacing": DX, "size": [4 * DX * 1.001] * 3}
    bodies = [{**box, "name": "a", "center": [-2.0 * DX, 0.0, 0.0]}, {**box, "name": "b", "center": [3.0 * DX, 0, 0]}]
    sim = make_sim(3, bodies, materials={"el": elastic()}, effects={"contact": True, "tensorial_correction": True})
    p = sim.p
    n = len(p)
    p.x[:] += rng.uniform(-0.3, 0.3, size=p.x.shape) * DX
    p.v[:] = rng.normal(size=p.v.shape)
    p.rho[:] = 1000.0 * rng.uniform(0.97, 1.03, size=n)
    s = rng.normal(size=(n, 3, 3)) * 1e4
    s = s + np.transpose(s, (0, 2, 1))
    s -= np.eye(3) * (np.trace(s, axis1=1, axis2=2) / 3)[:, None, None]
    p.S[:] = s
    q, k = rates_now(sim)
    assert len(q) == q.n_local
    ev = sim.solver.last
    cross = ev.arrays["contact_pairs"][:n]
    assert cross.sum() > 20  # many interface pairs, some open and some closed
    f = p.m[:, None] * k.dvdt
    assert (np.abs(f.sum(axis=0)) < 1e-13 * np.abs(f).sum(axis=0)).all()


@pytest.mark.slow
def test_one_body_is_left_alone():
    box = {"shape": "box", "material": "el", "spacing": DX, "size": [4 * DX * 0.999] * 3, "name": "a"}
    wall = [{"axis": "x", "position": -3.0 * DX, "side": "below", "adhesion": True}]
    k = []
    for effects in ({}, ON):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # one body: the contact effect warns that it has nothing to touch
            sim = make_sim(3, [box], materials={"el": elastic()}, effects=effects, walls=wall)
        sim.p.rho[:] = 990.0
        sim.p.v[:, 0] = -0.1
        k.append(rates_now(sim)[1])
    assert same_to_round_off(k[1].dvdt, k[0].dvdt) and same_to_round_off(k[1].drho, k[0].drho)


def test_contact_with_nothing_to_touch_warns_and_bad_values_are_refused():
    box = {"shape": "box", "material": "el", "spacing": DX, "size": [3 * DX] * 3, "name": "a"}
    with pytest.warns(SceneWarning, match="effects.contact"):
        make_sim(3, [box], materials={"el": elastic()}, effects=ON)
    with pytest.raises(ConfigError, match="contact.weld_pressure = -1.0"):
        make_sim(3, [box, {**box, "name": "b", "center": [4 * DX, 0, 0]}], materials={"el": elastic()}, effects=ON,
                 contact={"weld_pressure": -1.0})
    wall = [{"axis": "x", "position": -3.0 * DX, "side": "below", "friction": 0.3, "slip": False}]
    with pytest.raises(ConfigError, match=r"walls\[0\].friction = 0.3"):
        make_sim(3, [box], materials={"el": elastic()}, effects=ON, walls=wall)
    # a welded contact's tangential hold: only on a free-slip, non-adhesive wall, under the contact effect, with a
    # weld pressure that can be reached
    held = {"axis": "x", "position": -3.0 * DX, "side": "below", "cohesion": 1e3}
    for wall, effects, contact, match in (
            ({**held, "slip": False}, ON, {}, r"walls\[0\].cohesion = 1000.0: .*free-slip"),
            ({**held, "cohesion": -1.0}, ON, {}, r"walls\[0\].cohesion = -1.0: allowed"),
            (held, {}, {}, r"walls\[0\].cohesion = 1000.0: .*needs effects.contact"),
            (held, ON, {"weld_pressure": float("inf")}, r"walls\[0\].cohesion = 1000.0: .*never welds")):
        with pytest.raises(ConfigError, match=match):
            make_sim(3, [box], materials={"el": elastic()}, effects=effects, walls=[wall], contact=contact)


def _bounce_history(tmp_path, job: str, sets: list[str]):
    sc = scene.load(jobs.path(job), ["bodies.0.spacing=1.25e-4", "scene.t_end=4.5e-3", "output.every_time=0",
                                     *sets])
    out = tmp_path / job
    run_scene(sc, out, quiet=True)
    t, vn = np.loadtxt(out / "bounce.csv", delimiter=",", comments="#", skiprows=2, unpack=True)
    return t, vn, json.loads((out / "summary.json").read_text())["diagnostics"]


@pytest.fixture(scope="module")
def two_body_and_plane(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("contact")
    two = _bounce_history(tmp, "two_aggregates", ["bodies.1.spacing=1.25e-4"])
    plane = _bounce_history(tmp, "two_aggregates_plane", [])
    return two, plane


@pytest.mark.slow
def test_symmetry_plane_equals_the_two_body_collision(two_body_and_plane):
    (t2, v2, d2), (tp, vp, dp) = two_body_and_plane
    assert len(t2) == len(tp) and np.array_equal(t2, tp)  # the same time steps
    # v_rel / (2 v0) of the two bodies against v_n / v0 on the plane, over the whole history
    assert np.abs(v2 / 0.4 - vp / 0.2).max() < 1e-3
    assert d2["separated"] and dp["separated"]


@pytest.mark.slow
def test_two_aggregates_bounce_off_each_other(two_body_and_plane):
    """A prediction (nothing was tuned on the two-body collision): two phi = 0.15 aggregates at 0.4 m/s
    separate with the lab's e ~ 0.2 (Blum & Muench 1993, seed 5.1.1; band 0.15-0.25), at 4 per radius."""
    (_, _, d), _ = two_body_and_plane
    assert d["separated"], d
    assert d["contact_time_s"] is not None and d["contact_time_s"] > 0.0
    assert 0.15 <= d["coefficient_of_restitution"] <= 0.25, d["coefficient_of_restitution"]


# ---- the surface attraction (contact.adhesion = "potential"; docs/PHYSICS.md, "The surface attraction") ----------
W_DUST = 5.0e-5  # J/m^2


def dust_blocks(work: float | None, shift: float = 0.0, adhesion: str = "potential"):
    """Two 4 x 3 x 3 blocks of unstressed dust (the Sirono EOS at its reference density: p = 0, S = 0) touching
    along x, block a moved by `shift` (m) along x. Returns the Simulation."""
    box = {"shape": "box", "material": "dust", "spacing": DX, "size": [4 * DX * 0.999, 3 * DX * 0.999, 3 * DX * 0.999]}
    bodies = [{**box, "name": "a", "center": [-2.0 * DX + shift, 0.0, 0.0]},
              {**box, "name": "b", "center": [2.0 * DX, 0.0, 0.0]}]
    dust = {"eos": "sirono", "K0": 1.0e4, **({"work_of_separation": work} if work is not None else {})}
    return make_sim(3, bodies, materials={"dust": dust}, effects={"porosity": True, "contact": True},
                    contact={"weld_pressure": float("inf"), "adhesion": adhesion})


def interface_energy_of(sim) -> float:
    """Sum of the pair potential over the interface pairs of a serial simulation, lists by brute force (J)."""
    from mpisph.effects.contact import potential_normalisation
    from mpisph.physics import adhesion
    p, n = sim.p, sim.p.n_local
    x = p.x[:n]
    offsets, index = [0], []
    for i in range(n):
        d = np.linalg.norm(x - x[i], axis=1)
        index += list(np.where((d < 2.0 * p.h[i]) & (d > 0.0))[0])
        offsets.append(len(index))
    w = adhesion.pair_work(list(sim.scene["materials"].values()))
    return adhesion.interface_energy(x, p.m[:n], p.rho[:n], p.h[:n], p.piece[:n].astype(np.int64), p.mat[:n], w,
                                     np.array(offsets, np.int64), np.array(index, np.int64), 3,
                                     potential_normalisation(sim.scene))


def test_the_surface_attraction_is_the_gradient_of_its_energy():
    """Two unstressed dust blocks that touch pull each other together with the force -dE/dx of the interface
    energy `adhesion.interface_energy` sums (a central difference: the force is conservative), the two forces
    cancel to round-off, and without a work of separation there is no force at all."""
    sim = dust_blocks(W_DUST)
    _, k = rates_now(sim)
    f_a = body_a_force(sim, k)
    n = sim.p.n_local
    total = np.sum(sim.p.m[:n, None] * k.dvdt, axis=0)
    assert f_a[0] > 0.0  # block a is pulled towards block b
    assert np.abs(total).max() <= 1e-12 * abs(f_a[0])
    assert np.abs(f_a[1:]).max() <= 1e-12 * abs(f_a[0])
    d = 1.0e-3 * DX
    e_plus, e_minus = (interface_energy_of(dust_blocks(W_DUST, s)) for s in (d, -d))
    assert interface_energy_of(sim) < 0.0
    assert f_a[0] == pytest.approx(-(e_plus - e_minus) / (2.0 * d), rel=1e-5)
    assert np.abs(rates_now(dust_blocks(None, adhesion="bond"))[1].dvdt).max() == 0.0


def test_the_surface_attraction_scales_with_w_and_its_bad_values_are_refused():
    f = [body_a_force(s, rates_now(s)[1])[0] for s in (dust_blocks(W_DUST), dust_blocks(2.0 * W_DUST))]
    assert f[1] == pytest.approx(2.0 * f[0], rel=1e-12)
    with pytest.raises(ConfigError, match="contact.adhesion = 'glue'"):
        dust_blocks(W_DUST, adhesion="glue")
    with pytest.raises(ConfigError, match="contact.adhesion = 'potential': needs a material with work_of_separation"):
        dust_blocks(None)
    with pytest.raises(ConfigError, match="materials.dust.work_of_separation = 5e-05: needs effects.damage = true"):
        dust_blocks(W_DUST, adhesion="bond")


def _slow_pair(tmp_path, radius: float, speed: float) -> dict:
    """Two equal phi 0.15 aggregates of the two-body scene (6 per radius, W = 5e-5 J/m^2, the surface attraction,
    no tensorial correction: docs/VALIDATION.md) head-on at `speed`; the bounce diagnostics and the stop rule
    that ended the run (t_end, 1000 R / v, is far beyond either outcome: it must not be what ends it)."""
    import mpisph
    from mpisph import stop
    dx = radius / 6
    s = mpisph.Scene.load("two_aggregates")
    for key, value in (("contact.weld_pressure", float("inf")), ("contact.adhesion", "potential"),
                       ("materials.dust.work_of_separation", W_DUST), ("effects.tensorial_correction", False),
                       ("output.every_time", 0.0), ("scene.t_end", 1000 * radius / speed)):
        s.set(key, value)
    for name, sign in (("upper", 1.0), ("lower", -1.0)):
        s.set(f"bodies.{name}.radius", radius)
        s.set(f"bodies.{name}.spacing", dx)
        s.set(f"bodies.{name}.center", [0.0, 0.0, sign * (radius + 0.5 * dx)])
        s.set(f"bodies.{name}.velocity", [0.0, 0.0, -sign * 0.5 * speed])
    res = mpisph.run(s, tmp_path / f"pair_{radius:g}", stop=stop.recaptured() | stop.separated(hold=0.3), quiet=True)
    return {**res.summary["diagnostics"], "stopped_by": res.summary["stopped_by"]}


@pytest.mark.slow
def test_with_the_surface_attraction_small_bodies_stick_where_large_ones_bounce(tmp_path):
    """A prediction of a material with a length: at one speed (5 mm/s) two 0.125 mm aggregates stick and two 2 mm
    ones bounce, all else equal (the same particles per radius). W A over the impact energy falls as 1/R; without
    W the two collisions are the same scaled (e is the same at every size, docs/VALIDATION.md). Measured: the
    small pair is turned back in contact, the large one parts with e = 0.69."""
    small = _slow_pair(tmp_path, 0.125e-3, 0.005)
    large = _slow_pair(tmp_path, 2e-3, 0.005)
    assert small["stopped_by"] == "recaptured" and small["max_rebound_velocity_m_s"] > 0.0  # rebounded, pulled back
    assert large["stopped_by"] == "separated" and large["coefficient_of_restitution"] > 0.3


@pytest.mark.slow
def test_an_elastic_sphere_with_a_round_surface_meets_hertz(tmp_path):
    """The contact's elastic limit, Hertz (1882): a linear-elastic sphere (E 10 MPa, nu 0.3, R 1 cm) on the
    frictionless target at 1.25 m/s, the symmetry plane of two twins at 2.5 m/s (jobs/studies/hertz_contact.py),
    built on concentric shells at 8 per radius (lattice = 'shells'; the carved cubic lattice's polar facet, a
    flat punch ~sqrt(2 R dx) wide, makes the same sphere 35 % shorter and stiffer: docs/VALIDATION.md). Within
    10 %: the pulse's duration above 2 % of its peak (Hertz's own pulse by that measure: 0.950 t_c), its peak
    force and the approach from the contact's start to the peak."""
    import sys
    from pathlib import Path

    import mpisph
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "jobs" / "studies"))
    import hertz_contact as hz
    res = mpisph.run(hz.scene(8, "wall", "shells"), tmp_path / "hertz", overwrite=True, quiet=True)
    t, vn = res.series["t_s"], res.series["v_normal_m_s"]
    force = res.particles()["m"].sum() * np.gradient(vn, t)
    on = t[force > 0.02 * force.max()]
    t_c, f_max = hz.hertz()
    assert (on[-1] - on[0]) / (0.950 * t_c) == pytest.approx(1.0, abs=0.1)
    assert force.max() / f_max == pytest.approx(1.0, abs=0.1)
    approach, _ = hz.indentation(t, vn, force)
    assert approach / hz.hertz_indentation("wall") == pytest.approx(1.0, abs=0.1)
