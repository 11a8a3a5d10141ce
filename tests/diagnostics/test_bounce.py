"""The seed's bouncing aggregate (5.1.1) at reduced resolution: a 1 mm, phi 0.15 aggregate at 0.2 m/s onto the glass
target, 4 particles per radius (251 particles), through the full run driver (summary.json diagnostics), with the
project's parameter set (jobs/bouncing_aggregate.toml; docs/VALIDATION.md).
What is a calibration and what is not: K0 = 10 kPa was chosen so that this bounce's restitution lies in the lab's
band (e ~ 0.2: Blum & Muench 1993 and the seed; 0.15-0.25). `test_calibration_keeps_the_wall_bounce_in_the_lab_band`
therefore checks that the calibration still holds on today's code (a regression check of the calibration, not a
prediction); the predictions are the two-aggregate collision (tests/effects/test_contact.py), the bead drop and the
fragmentation outcomes. Physical facts asserted besides: the aggregate leaves the target (contact ends), most of the
impact energy is dissipated, and the dust compacts near the contact only (Sirono plastic branch: the contact
pressure exceeds Sigma(0.15) = 37 Pa, while the far side stays near phi0).
The seed-literal set (K0 = 300 kPa, a target that holds like the aggregate's mirror image) sticks: that
disagreement with the seed is recorded as a strict xfail.
"""
import json

import pytest

from mpisph import jobs
from mpisph.scene import reader as scene
from mpisph.app.run import run_scene

pytestmark = pytest.mark.slow  # the module fixtures run whole bounces (6 ms of simulated time)


def run_bounce(out, job: str, t_end: float) -> dict:
    """`job` at 4 particles per radius, started 0.05 mm above the wall, to t_end (s): its diagnostics."""
    sc = scene.load(jobs.path(job), ["bodies.aggregate.spacing=1.25e-4", "bodies.aggregate.center=[0,0,0.55e-3]",
                                     f"scene.t_end={t_end}", "output.every_time=0"])
    run_scene(sc, out, quiet=True)
    return json.loads((out / "summary.json").read_text())["diagnostics"]


@pytest.fixture(scope="module")
def bounce(tmp_path_factory):
    out = tmp_path_factory.mktemp("bounce")
    return run_bounce(out, "bouncing_aggregate", 6e-3), out  # contact ends at ~3.4 ms


def test_calibration_keeps_the_wall_bounce_in_the_lab_band(bounce):
    d, _ = bounce
    assert d["contact_started_s"] is not None
    assert d["separated"], d  # no particle within h of the wall at the end: it has left the target
    assert 0.15 <= d["coefficient_of_restitution"] <= 0.25, d["coefficient_of_restitution"]
    # most of the impact energy is dissipated in compaction (e^2 ~ 4 % left as translation)
    assert d["kinetic_energy_fraction_end"] < 0.1


def test_dust_compacts_at_the_contact_only(bounce):
    d, _ = bounce
    assert d["max_filling_factor"] > 1.2 * d["initial_filling_factor"]  # plastic compaction under ~1 kPa
    assert d["max_filling_factor"] < 0.58  # below phi2 of the calibrated curve
    assert 0.0 < d["compacted_mass_fraction"] < 0.5  # local to the contact: most of the aggregate stays at phi0
    assert d["min_filling_factor_end"] > 0.9 * d["initial_filling_factor"]  # no tensile blow-up


def test_outputs_written(bounce):
    _, out = bounce
    for name in ("bounce.csv", "bounce_velocity.png", "bounce_compaction.png"):
        assert (out / name).stat().st_size > 0


@pytest.fixture(scope="module")
def seed_literal(tmp_path_factory):
    return run_bounce(tmp_path_factory.mktemp("bounce_literal"), "bouncing_aggregate_seed_literal", 2.5e-3)


@pytest.mark.xfail(strict=True, reason="seed 5.1.1 reports e ~ 0.2 with K0 = 300 kPa; with that K0 and a target "
                                       "that holds, the aggregate sticks here (e = -0.007 at 2.5 ms, peak rebound "
                                       "0.023 v0; docs/VALIDATION.md)")
def test_seed_literal_set_bounces(seed_literal):
    assert seed_literal["separated"] and seed_literal["coefficient_of_restitution"] >= 0.15


def test_batched_reductions_give_the_per_step_series(tmp_path, monkeypatch):
    """The diagnostic reduces its exact sums FLUSH_STEPS steps at a time: the velocity series, the contact times
    and the restitution are the bits of a reduction per step (a run of 301 steps, not a multiple of 32, through
    the first contact)."""
    from mpisph.diagnostics import bounce as mod
    runs = {}
    for every in (1, mod.FLUSH_STEPS):
        monkeypatch.setattr(mod, "FLUSH_STEPS", every)
        out = tmp_path / f"every_{every}"
        sc = scene.load(jobs.path("bouncing_aggregate"), ["bodies.aggregate.spacing=1.25e-4",
                                                          "bodies.aggregate.center=[0,0,0.55e-3]",
                                                          "scene.max_steps=301", "output.every_time=0"])
        run_scene(sc, out, quiet=True)
        runs[every] = (json.loads((out / "summary.json").read_text())["diagnostics"],
                       (out / "bounce.csv").read_bytes())
    (d1, csv1), (d32, csv32) = runs[1], runs[mod.FLUSH_STEPS]
    assert d1["contact_started_s"] is not None  # the series crosses the first contact
    assert csv1.count(b"\n") > 300 and csv1 == csv32
    assert d1 == d32
