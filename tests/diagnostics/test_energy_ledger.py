"""The energy ledger (mpisph/diagnostics/energy_ledger.py, docs/PHYSICS.md "The energy ledger") closes where the
discretisation conserves energy and says where it does not.

Physical facts asserted:
- The momentum form (sigma_i + sigma_j)/(rho_i rho_j) is the energy conjugate of the volume-form continuity and
  velocity gradient (mpisph/solver/pair_loop.py): in an elastic collision the stress forces' work and the work
  the material receives cancel pair by pair, so their sum (the stress mismatch) is round-off: each step's power
  sums are exact and rounded once, ~1e-16 of the energy per step, < 1e-12 after 700 steps. The tensorial
  correction's consistent form keeps this; the kinematic form, which corrects the gradient alone, does not (it
  gained 9 % of the energy in tests/effects/test_tensorial_correction.py).
- What is left of the residual is the time integration: (K - K0) - W_forces, second order in dt per step
  (measured 1.1e-3 of the energy over this collision at courant 0.3; bound 5e-3).
- Artificial viscosity only dissipates: its work is negative and the ledger still closes with it.
- Free-slip wall images are pair-conjugate (the image system is the mirror image of the body), no-slip images
  (v' = -v with the stress reflected) are not: they shear the first layer without a tangential force.
- The ledger observes: the run's bits are those of the run without it.
"""
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from mpisph import jobs
from mpisph.app.run import run_scene
from mpisph.diagnostics.energy_ledger import EnergyLedger, state_columns
from mpisph.errors import ConfigError
from mpisph.physics import elastic_energy
from mpisph.scene import reader as scene

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "solver"))  # solver_helpers, the collision scene
from solver_helpers import make_sim, sliding_block_scene  # noqa: E402

ROUND_OFF = 1e-12  # of the initial energy, after 700 steps (module docstring)
INTEGRATION = 5e-3  # of the initial energy: the predictor-corrector's second-order error over the collision


def collision_ledger(steps=700, integrator="predictor_corrector", **sections) -> dict:
    """The ledger of the oblique collision of two elastic discs of tests/solver/test_collision_conservation.py (2D)
    after `steps` steps (through contact: they touch at ~100 and part at ~580)."""
    import test_collision_conservation as collision

    def with_ledger(dim, bodies, **kw):
        return make_sim(dim, bodies, diagnostics={"energy_ledger": True}, **{**kw, **sections})
    plain, collision.make_sim = collision.make_sim, with_ledger
    try:
        sim, _ = collision.colliding_pair(2, integrator)
    finally:
        collision.make_sim = plain
    ledger = EnergyLedger(sim)
    while sim.step < steps:
        sim.advance()
        ledger.update(sim)
    return ledger.result(sim)


@pytest.mark.slow
@pytest.mark.parametrize("sections", [{}, {"effects": {"solid_stress": True, "tensorial_correction": True},
                                           "tensorial_correction": {"form": "consistent"}}],
                         ids=["plain", "consistent"])
def test_elastic_collision_ledger_closes(sections):
    r = collision_ledger(**sections)  # the predictor-corrector
    parts = r["residual_parts_fraction"]
    assert abs(parts["stress_mismatch_J"]) < ROUND_OFF
    assert abs(parts["body_forces_J"]) < ROUND_OFF and parts["other_forces_J"] == 0.0
    assert abs(r["residual_fraction"]) < INTEGRATION
    assert r["residual_fraction"] == pytest.approx(parts["integration_J"], abs=ROUND_OFF)
    # elastic: what the material received it stores (the dissipation entries are the integration error, either sign)
    assert abs(r["dissipated_compaction_J"]) + abs(r["dissipated_shear_flow_J"]) < INTEGRATION * r["initial_kinetic_J"]
    assert r["elastic_J"] > 0.1 * r["initial_kinetic_J"]  # mid-collision: much of it is elastic (measured 0.33)


@pytest.mark.slow
def test_leapfrog_ledger_closes_to_round_off():
    """With the leapfrog the powers are taken at the step's mean velocity: the kinetic energy's change is the forces'
    work exactly, and the residual is the stress mismatch, round-off; the time integration's error is in the
    dissipation entries (the leapfrog's staggered rho and S: ~2 % of E over this collision,
    tests/solver/test_collision_conservation.py)."""
    r = collision_ledger(integrator="leapfrog")
    parts = r["residual_parts_fraction"]
    assert abs(parts["integration_J"]) < ROUND_OFF and abs(parts["stress_mismatch_J"]) < ROUND_OFF
    assert abs(r["residual_fraction"]) < ROUND_OFF
    assert abs(r["dissipated_compaction_J"]) + abs(r["dissipated_shear_flow_J"]) < 0.04 * r["initial_kinetic_J"]


@pytest.mark.slow
def test_viscous_dissipation_closes_the_ledger():
    r = collision_ledger(effects={"solid_stress": True, "viscosity": "all"},
                         materials={"el": {"eos": "linear", "rho0": 1000.0, "K0": 1e6, "mu": 5e5, "alpha": 1.0}})
    assert r["work_by_channel_J"]["viscosity"] < 0
    assert r["dissipated_viscous_J"] > 0.1 * r["initial_kinetic_J"]  # measured 0.80
    assert abs(r["residual_parts_fraction"]["stress_mismatch_J"]) < ROUND_OFF
    assert abs(r["residual_fraction"]) < INTEGRATION


@pytest.mark.slow
def test_kinematic_correction_work_is_the_stress_mismatch():
    r = collision_ledger(effects={"solid_stress": True, "tensorial_correction": True})
    parts = r["residual_parts_fraction"]
    assert parts["stress_mismatch_J"] > 0.01  # measured 0.054: the correction's energy
    assert abs(parts["integration_J"]) < INTEGRATION


def default_scene(out, *sets) -> dict:
    """The default scene at 4 particles per radius (251 particles) to 2 ms, through contact: summary.json."""
    sc = scene.load(jobs.path("default"), ["bodies.aggregate.spacing=1.25e-4", "scene.t_end=2e-3",
                                            "output.every_time=0", *sets])
    run_scene(sc, out, quiet=True)
    return json.loads((out / "summary.json").read_text())


@pytest.mark.slow
def test_ledger_leaves_the_run_as_it_is_and_finds_the_no_slip_images(tmp_path):
    plain = default_scene(tmp_path / "plain")
    noslip = default_scene(tmp_path / "noslip", "diagnostics.energy_ledger=true")
    slip = default_scene(tmp_path / "slip", "diagnostics.energy_ledger=true", "walls.0.slip=true",
                         "effects.tensorial_correction=false")
    assert "energy_ledger" not in plain
    assert noslip["diagnostics"]["normal_velocity_ratio_end"] == plain["diagnostics"]["normal_velocity_ratio_end"]
    assert noslip["diagnostics"]["max_filling_factor"] == plain["diagnostics"]["max_filling_factor"]
    assert (tmp_path / "noslip" / "energy.csv").exists() and (tmp_path / "noslip" / "energy.png").exists()
    led, free = noslip["energy_ledger"], slip["energy_ledger"]
    assert led["dissipated_viscous_J"] > 0 and led["dissipated_compaction_J"] > 0  # the contact alpha, Sirono flow
    # free slip (and no correction): the images are pair-conjugate, the ledger closes to the integration error
    assert abs(free["residual_parts_fraction"]["stress_mismatch_J"]) < 1e-3
    assert abs(free["residual_fraction"]) < INTEGRATION
    # no slip (the seed scenes' target): the images shear the first layer without a tangential force
    assert led["residual_parts_fraction"]["stress_mismatch_J"] > 0.02


def damaged_impact(ledger: bool):
    """The default scene at 4 per radius hit at 5 m/s with tensile damage (G_f = 1e-3 J/m^2) to 1 ms: the
    simulation, with `ledger` its energy ledger's result, and each particle's smallest and largest volume (by
    gid, m^3)."""
    from mpisph.solver.simulation import Simulation
    sc = scene.load(jobs.path("default"), ["bodies.aggregate.spacing=1.25e-4", "bodies.aggregate.velocity=[0,0,-5]",
                                            "effects.damage=true", "materials.dust.fracture_energy=1e-3",
                                            f"diagnostics.energy_ledger={str(ledger).lower()}"])
    sim = Simulation(sc)
    led = EnergyLedger(sim) if ledger else None
    vol = sim.p.m / sim.p.rho  # by gid: the smallest and largest volume each particle had after a step
    v_min, v_max = vol.copy(), vol.copy()
    while sim.t < 1e-3:
        sim.advance()
        if led is not None:
            led.update(sim)
        g, vol = sim.p.gid, sim.p.m / sim.p.rho
        v_min[g], v_max[g] = np.minimum(v_min[g], vol), np.maximum(v_max[g], vol)
    return sim, (led.result(sim) if led is not None else None), (v_min, v_max)


def test_ledger_books_the_tensile_damage_apart_and_leaves_the_run_as_it_is():
    plain, _, _ = damaged_impact(False)
    sim, led, (v_min, v_max) = damaged_impact(True)
    assert "damage_energy" not in plain.p and "damage_energy" in sim.p  # tallied only for the ledger
    assert np.array_equal(plain.p.x, sim.p.x) and np.array_equal(plain.p.damage, sim.p.damage)
    n_failed = int(np.sum(sim.p.damage >= 1.0))
    assert n_failed > 0 and led["dissipated_damage_J"] > 0
    # the damage's share of the plastic entries, apart: the rest is compaction and shear flow
    plastic = led["dissipated_compaction_J"] + led["dissipated_shear_flow_J"]
    assert led["dissipated_damage_J"] + led["dissipated_compaction_shear_flow_J"] == pytest.approx(plastic,
                                                                                                   rel=1e-12)
    # the tally is each particle's tensile work omega (J/m^3, never decreasing) at the volumes it did it at:
    # between its smallest and its largest volume times omega. V_end omega is no measure of it: a failed
    # particle carries no tension and expands as its neighbours leave (here to 15 times its volume)
    p = sim.p
    e, w, g = p.damage_energy, p.damage_work, p.gid
    assert np.all(e >= v_min[g] * w * (1 - 1e-12)) and np.all(e <= v_max[g] * w * (1 + 1e-12))
    assert led["dissipated_damage_J"] == pytest.approx(float(np.sum(e)), rel=1e-12)
    assert led["dissipated_damage_J"] < 0.2 * float(np.sum(p.m / p.rho * w))


def test_murnaghan_bulk_density_is_the_integral_of_its_branch():
    rho0, K0, n = 2540.0, 3.9e10, 4.0  # glass (the seed's Murnaghan target)
    w = lambda rho: elastic_energy.murnaghan_bulk_density(rho, rho0, K0, n)  # noqa: E731
    for rho in (0.97 * rho0, rho0, 1.02 * rho0):
        d = 1e-6 * rho0
        dudrho = (w(rho + d) / (rho + d) - w(rho - d) / (rho - d)) / (2 * d)  # d(w/rho)/drho = p/rho^2
        p = K0 / n * ((rho / rho0) ** n - 1.0)
        assert dudrho == pytest.approx(p / rho ** 2, rel=1e-5, abs=1e-6 * K0 / rho0 ** 2)
    assert w(rho0) == 0.0


def test_state_columns_of_a_linear_solid():
    from mpisph.materials import material_table, resolve_material
    table = material_table([resolve_material("el", {"eos": "linear", "rho0": 1000.0, "K0": 1e6, "mu": 5e5})])
    S = np.zeros((1, 2, 2))
    S[0, 0, 1] = S[0, 1, 0] = 1e3
    cols = state_columns(np.array([2.0]), np.array([[3.0, 4.0]]), np.array([[0.0, 5.0]]), np.array([1010.0]),
                         np.zeros(1, dtype=np.int64), table, np.zeros(0), np.zeros(0), S, np.array([0.0, -9.81]))
    vol = 2.0 / 1010.0
    assert cols[0, 0] == 25.0  # m v^2 / 2
    assert cols[0, 1] == pytest.approx(vol * elastic_energy.bulk_density(1e6 * 0.01, 1e6), rel=1e-14)
    assert cols[0, 2] == pytest.approx(vol * 2e6 / (4 * 5e5), rel=1e-14)  # S:S / (4 mu)
    assert cols[0, 3] == pytest.approx(2.0 * 9.81 * 5.0, rel=1e-14)  # -m g . x


def test_ledger_refuses_rigid_bodies():
    with pytest.raises(ConfigError, match=r"diagnostics.energy_ledger = true: bodies.bead is rigid.*allowed"):
        scene.load(jobs.path("bead_drop_2d"), ["diagnostics.energy_ledger=true", "materials.glass.rigid=true"])


@pytest.mark.slow
def test_resumed_run_keeps_the_whole_ledger(tmp_path):
    sets = ["bodies.aggregate.spacing=1.25e-4", "scene.t_end=1.5e-3", "output.every_time=2e-4",
            "diagnostics.energy_ledger=true"]
    straight, cut = tmp_path / "straight", tmp_path / "cut"
    run_scene(scene.load(jobs.path("default"), sets), straight, quiet=True)
    run_scene(scene.load(jobs.path("default"), sets), cut, quiet=True, max_steps=300)
    run_scene(None, cut, quiet=True, resume=cut)
    a, b = (json.loads((d / "summary.json").read_text()) for d in (straight, cut))
    assert b["resumed_from"] is not None and a["steps"] == b["steps"]
    assert a["energy_ledger"] == b["energy_ledger"]  # JSON floats: the same bits
    assert (straight / "energy.csv").read_bytes() == (cut / "energy.csv").read_bytes()  # the history from t = 0


@pytest.mark.slow
def test_wall_friction_is_a_ledger_entry_and_decelerates_at_mu_g():
    """A 2D elastic block (8 x 2 mm, 85 particles) sliding at 0.5 m/s on a free-slip wall with Coulomb friction
    mu_f = 0.3 under gravity and the contact effect (the wall's push from its image pairs): it decelerates at
    mu_f g while it slides, and the friction's energy is the ledger's, which closes. Artificial viscosity settles the
    block's ringing after it lands (undamped, the per-particle push oscillates through 0 and the friction, which
    acts only where the wall pushes, takes 3x mu_f g on average)."""
    from mpisph.scene import reader as scene_mod
    from mpisph.solver.simulation import Simulation
    mu = 0.3
    sim = Simulation(scene_mod.resolve(sliding_block_scene({"friction": mu})))
    ledger = EnergyLedger(sim)
    t, v = [], []
    while sim.t < 0.04:  # 0.04 s, ~7,900 steps: it slows from 0.5 to 0.38 m/s
        sim.advance()
        ledger.update(sim)
        t.append(sim.t)
        v.append(np.sum(sim.p.m * sim.p.v[:, 0]) / np.sum(sim.p.m))
    t, v = np.array(t), np.array(v)
    after = t > 5e-3  # once it has landed
    slope = np.polyfit(t[after], v[after], 1)[0]
    assert slope == pytest.approx(-mu * 9.81, rel=1e-3)  # measured: 1 + 4e-8
    r = ledger.result(sim)
    assert r["dissipated_friction_J"] > 0.3 * r["initial_kinetic_J"]  # measured 0.415
    assert abs(r["residual_fraction"]) < 1e-4  # measured 2.5e-7
