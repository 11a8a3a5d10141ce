"""The damage effect (docs/PHYSICS.md: tensile damage): off unless named, absent when off, the same bits as the
undamaged model while nothing is in tension, its fields in snapshots and VTU, its checks, and a notched strip
that dissipates G_f per crack length."""
import math

import numpy as np
import pytest

from mpisph import jobs
from mpisph.scene import reader as scene
from mpisph.solver import pipeline
from mpisph.errors import ConfigError
from mpisph.solver.particles import FIELDS
from mpisph.solver.simulation import Simulation


def default(*sets):
    return scene.load(jobs.path("default"), list(sets))


def test_off_by_default_and_absent():
    off = pipeline.build(default())
    assert "damage" not in off.options.names and "damage" not in off.fields and "damage_work" not in off.fields
    assert off.options.get("porosity") == (True,) and off.options.get("plasticity") == (True,)
    on = pipeline.build(default("effects.damage=true", "materials.dust.fracture_energy=0.27"))
    assert "damage" in on.options.names and {"damage", "damage_work"} <= set(on.fields)
    assert on.options.get("porosity") == (True, "damage") and on.options.get("plasticity") == (True, "damage")
    assert FIELDS["damage"].unit == "1" and FIELDS["damage_work"].unit == "J/m^3"


@pytest.mark.parametrize("sets, match", [
    (("effects.damage=true",), "materials.dust.fracture_energy"),
    (("effects.damage=true", "materials.dust.fracture_energy=0.1", "effects.plasticity=false"), "plasticity"),
    (("effects.damage=true", "materials.dust.fracture_energy=0.1", "materials.dust.shear_model=none"),
     "shear_model"),
    (("effects.damage=true", "materials.dust.fracture_energy=-1.0"), "fracture_energy"),
    (("effects.damage=true", "materials.dust.fracture_energy=0.1", "damage.snap_back_margin=0.5"),
     "snap_back_margin"),
    (("effects.damage=true", "materials.dust.fracture_energy=0.1", "damage.band_width=0.0"), "band_width"),
    (("effects.damage=true", "materials.dust.fracture_energy=0.1", "damage.criterion=rankine"), "criterion"),
    (("materials.dust.work_of_separation=1e-3",), "effects.damage = true"),
    (("effects.damage=true", "materials.dust.fracture_energy=0.1", "materials.dust.work_of_separation=1e-3",
      "effects.contact=false"), "effects.contact = true"),
    (("effects.damage=true", "materials.dust.fracture_energy=0.1", "materials.dust.work_of_separation=0.0",
      "effects.contact=true"), "work_of_separation"),
    (("effects.damage=true", "materials.dust.fracture_energy=0.1", "damage.interface_strength=1.5"),
     "interface_strength"),
])
def test_bad_input_names_the_key(sets, match):
    with pytest.raises(ConfigError, match=match):
        pipeline.build(default(*sets))


def run(sc, steps):
    sim = Simulation(sc)
    for _ in range(steps):
        sim.advance()
    return sim


@pytest.mark.slow
def test_no_tension_same_bits_as_off_and_fields_in_snapshots(tmp_path):
    """The falling aggregate before contact is nowhere in tensile flow: D stays 0 and the run is the undamaged one
    to the bit (f = 1 - 0 = 1 exactly); the fields travel in snapshots and VTU."""
    a = run(default(), 30)
    b = run(default("effects.damage=true", "materials.dust.fracture_energy=0.27"), 30)
    assert np.all(b.p.damage == 0.0) and np.all(b.p.damage_work == 0.0)
    for k in ("x", "v", "rho", "S", "rho0p", "K"):
        assert np.array_equal(a.p.arrays[k], b.p.arrays[k]), k
    assert b.counters()["effects"]["damage"] == [0, 0, 0]
    from mpisph.io import read_snapshot, write_snapshot
    from mpisph.io.vtu import point_data
    meta = dict(time=b.t, step=b.step, dt=b.dt, n_ranks=1, decomposition="serial", scene_toml="",
                code_version="test", solid_density_by_material=[2000.0, math.nan])
    path = write_snapshot(tmp_path, 0, b.snapshot_particles(), meta)
    arrays, _ = read_snapshot(path)
    assert np.array_equal(arrays["damage"], b.p.damage) and "damage_work" in arrays and "strength" in arrays
    _, data = point_data(arrays, meta)
    assert "damage" in data


#: measured at n = 5 (jobs/notched_bar_2d.toml: the principal criterion, b = 1.2; docs/ACCURACY.md): G / G_f
N5_RATIO, N5_TOL = 1.09, 0.05
N5_MEAN = 1.02  # the same strip with damage.criterion = "mean" (it misses the target at n = 10: 1.31)


def test_notched_strip_dissipates_the_fracture_energy_per_crack_length():
    from mpisph.calibration.tension import run_notched
    sc = scene.load(jobs.path("notched_bar_2d"), [])
    assert sc["damage"]["criterion"] == "principal"
    r = run_notched(sc, 5)
    assert r.failed and r.n_failed >= 5 and r.rows_failed == 1  # every ligament column failed, in one row
    assert r.safeguards["damage_failed"] == r.n_failed  # counted once each
    assert r.g_measured / r.g_f == pytest.approx(N5_RATIO, abs=N5_TOL)
    assert r.g_damage / r.g_f == pytest.approx(r.g_measured / r.g_f, abs=0.05)  # the damage took what was dissipated
    assert r.peak_stress < 1.1 * r.t_abs  # Rankine: the ligament fails at |T| (the mean criterion needs more)
    assert r.l_ch / r.h > 1.0 and r.safeguards["damage_snap_back_guarded"] == 0


def test_notched_strip_with_the_mean_criterion():
    """The Sirono mean-stress branch softening (the option): it fails at a higher load, as measured."""
    from mpisph.calibration.tension import run_notched
    sc = scene.load(jobs.path("notched_bar_2d"), ["damage.criterion=mean"])
    r = run_notched(sc, 5)
    assert r.failed and r.safeguards["damage_failed"] == r.n_failed
    assert r.peak_stress > 1.2 * r.t_abs
    assert r.g_measured / r.g_f == pytest.approx(N5_MEAN, abs=N5_TOL)


def test_the_interface_bond_is_absent_without_a_work_of_separation_and_built_with_one():
    plain = pipeline.build(default("effects.damage=true", "materials.dust.fracture_energy=0.27"))
    assert "bond_damage" not in plain.fields and plain.options.get("damage") == (True,)
    bond = pipeline.build(default("effects.damage=true", "materials.dust.fracture_energy=0.27",
                                  "materials.dust.work_of_separation=1e-4", "contact.weld_pressure=inf"))
    assert {"bond_damage", "bond_open", "bond_work", "damage_mark", "strength"} <= set(bond.fields)
    assert bond.options.get("damage") == (True, "bond") and "bond" in bond.options.get("contact")
    assert {"bond_damage", "bond_open"} <= set(bond.ghost_fields)


#: measured (jobs/interface_bar_2d.toml, docs/ACCURACY.md: the interface bond): the bond's work per interface
#: length over W at n = 10 across (0.85; 1.33 at n = 5, where the band's two layers fail together, 0.82 at 20)
BAR10_BOND = 0.85


@pytest.mark.slow
def test_a_bonded_interface_opens_where_it_is_and_takes_about_w_per_area():
    from mpisph.calibration.tension import run_notched
    sc = scene.load(jobs.path("interface_bar_2d"), [])
    r = run_notched(sc, 10, notch_depth=0.0, interface=True)
    assert r.failed and r.safeguards["interface_bonds_opened"] > 0  # every column open
    assert r.rows_failed == 1 and r.safeguards["damage_failed"] == 0  # one band layer fails; the bulk does not
    assert r.g_damage / r.g_f == pytest.approx(BAR10_BOND, abs=0.05)
    assert r.peak_stress < 0.85 * r.t_abs  # the interface's peak, 0.8 |T|, not the material's
