"""The seed's bouncing aggregate (5.1.1) at reduced resolution: a 1 mm, phi 0.15 aggregate at 0.2 m/s onto a rigid
wall, 4 particles per radius (251 particles), through the full run driver (summary.json diagnostics).

Physical facts asserted: the impact is strongly inelastic (lab: restitution ~0.2, i.e. ~96 % of the kinetic energy
dissipated; we accept anything up to e = 0.5), the centre of mass does not keep moving into the wall (the wall
stops it), and the dust compacts near the contact only (Sirono plastic branch: the contact pressure rho v0 c ~ 1 kPa
exceeds Sigma(0.15) = 37 Pa, while the far side stays near phi0).
The seed's e ~ 0.2 itself is not reached at this resolution (measured e = 0.011 at 4, ~0.02 at 6, ~0.03 at 8
particles per radius; docs/VALIDATION.md): that disagreement is recorded as a strict xfail, so that it is noticed
the day the model or the resolution changes it.
"""
import json

import pytest

from mpisph import jobs, scene
from mpisph.run import run_scene


@pytest.fixture(scope="module")
def bounce(tmp_path_factory):
    out = tmp_path_factory.mktemp("bounce")
    sc = scene.load(jobs.path("bouncing_aggregate"), [
        "bodies.aggregate.spacing=1.25e-4", "bodies.aggregate.center=[0,0,0.55e-3]", "scene.t_end=1.2e-3",
        "output.every_time=0"])
    run_scene(sc, out, quiet=True)
    return json.loads((out / "summary.json").read_text())["diagnostics"], out


def test_bounce_is_strongly_inelastic_and_stopped_by_the_wall(bounce):
    d, _ = bounce
    e = d["coefficient_of_restitution"]
    assert d["contact_started_s"] is not None
    assert -0.05 < e < 0.5, e  # -0.05: still approaching at < 1 cm/s, i.e. the wall has stopped the aggregate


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


@pytest.mark.xfail(strict=True, reason="seed 5.1.1: e ~ 0.2 at 33,377 particles; at 4 per radius we get e ~ 0.01 "
                                       "(docs/VALIDATION.md, resolution study)")
def test_restitution_reaches_the_lab_range(bounce):
    d, _ = bounce
    assert 0.05 <= d["coefficient_of_restitution"] <= 0.5
