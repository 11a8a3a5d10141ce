"""The seed's fragmentation case (5.1.2) at reduced resolution: a phi 0.35, 1 mm aggregate at 8.4 m/s onto a glass
plate (the glass target: a no-slip rigid plane under the contact effect), 5 particles per radius (485 particles),
through the run driver, with the project's parameter set (K0 = 10 kPa, weld pressure 3 kPa) and the seed's contact
viscosity (alpha = 1 on the dust touching the target). Neither calibrated value was set on these runs: both
outcomes are predictions.

Seed: with the calibrated parameter set "the predominant part of the dust sample sticks to the target"; only a few
chunks and single particles burst off. With the shifted unidirectional curve and Y = |T| it fragments as in the lab,
where ~10 % of the mass sticks and the rest leaves as power-law fragments at flat angles. Stuck: a piece within 2 h
of the target moving slower than 5 % of v0 in every direction. Asserted: the calibrated set keeps more than half
of the mass stuck, the shifted set the lab's 0.05-0.20 with many fragments, the runs stay finite and the impact is
inelastic. Measured at this resolution: stuck 0.84 (calibrated) and 0.165 (shifted, 174 fragments, largest 2 %).
"""
import json

import numpy as np
import pytest

from mpisph import jobs
from mpisph.scene import reader as scene
from mpisph.app.run import run_scene

pytestmark = pytest.mark.slow  # every test reads a module fixture that runs a whole impact


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    out = tmp_path_factory.mktemp("frag")
    sc = scene.load(jobs.path("fragmentation"), ["bodies.aggregate.spacing=1e-4", "output.every_time=0"])
    sim = run_scene(sc, out, quiet=True).simulation
    return json.loads((out / "summary.json").read_text()), sim, out


@pytest.fixture(scope="module")
def shifted(tmp_path_factory):
    out = tmp_path_factory.mktemp("frag_shifted")
    sc = scene.load(jobs.path("fragmentation_shifted"), ["bodies.aggregate.spacing=1e-4", "output.every_time=0"])
    run_scene(sc, out, quiet=True)
    return json.loads((out / "summary.json").read_text())["diagnostics"]


def test_shifted_set_fragments(shifted):
    # less than half of the mass stuck (seed SPH and lab: fragments; lab ~10 % sticks), the rest in many pieces,
    # none of which carries a fifth of the mass
    # the lab keeps ~10 % of the mass on the plate (seed 5.1.2); a prediction of the contact model, 0.05-0.20
    assert 0.05 <= shifted["sticking_mass_fraction"] <= 0.20, shifted["sticking_mass_fraction"]
    assert shifted["n_ejected_fragments"] >= 20
    assert shifted["largest_ejected_mass_fraction"] < 0.2


def test_calibrated_set_keeps_most_mass_on_the_target(calibrated):
    summary, _, _ = calibrated
    d = summary["diagnostics"]
    assert d["sticking_mass_fraction"] > 0.5, d["sticking_mass_fraction"]


def test_impact_is_inelastic_and_finite(calibrated):
    _, sim, _ = calibrated
    p = sim.p
    assert np.isfinite(p.x).all() and np.isfinite(p.v).all() and np.isfinite(p.rho).all()
    v0 = 8.4
    ke = 0.5 * np.sum(p.m * np.einsum("ij,ij->i", p.v, p.v))
    ke0 = 0.5 * np.sum(p.m) * v0 ** 2
    assert ke < 0.25 * ke0  # more dissipated than an e = 0.5 bounce would leave


def test_outputs_written(calibrated):
    _, _, out = calibrated
    assert (out / "fragments.csv").stat().st_size > 0 and (out / "fragmentation.png").stat().st_size > 0
