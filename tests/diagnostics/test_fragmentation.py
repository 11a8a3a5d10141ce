"""The seed's fragmentation case (5.1.2) at reduced resolution: a phi 0.35, 1 mm aggregate at 8.4 m/s onto the
target, 5 particles per radius (485 particles), through the run driver, with the job's shock viscosity on the dust
(the compaction front is supersonic with respect to the plastic wave speed, ~3 m/s at phi 0.35).

Seed: with the calibrated parameter set "the predominant part of the dust sample sticks to the target"; only a few
chunks and single particles burst off. Asserted: more than half of the projectile mass ends stuck (in contact and
not receding), the run stays finite and the aggregate loses most of its kinetic energy (inelastic impact).
"""
import json

import numpy as np
import pytest

from mpisph import jobs, scene
from mpisph.run import run_scene


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    out = tmp_path_factory.mktemp("frag")
    sc = scene.load(jobs.path("fragmentation"), ["bodies.aggregate.spacing=1e-4", "output.every_time=0"])
    s = run_scene(sc, out, quiet=True)
    return json.loads((out / "summary.json").read_text()), s["_simulation"], out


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
