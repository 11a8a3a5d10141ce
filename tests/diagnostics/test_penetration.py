"""Glass bead dropped into phi = 0.15 dust (seed 4.1-4.4), 2D, rigid bead, at 6x the seed's lattice spacing
(160.8 um; bead R = 0.55 mm = 37 particles, dust block 4 x 2.5 mm = 417 particles): the bead stops, its
intrusion depth grows with the impact velocity; its normalised deceleration curve against the sine law of eq. 11
within the scatter of the lab curves (Table 2) is checked at 3x spacing (2,788 particles), where it is a recorded
disagreement (strict xfail). Each run stops once the bead has stopped; the runs are shared by the tests of this
module. The job's parameter set: K0 = 10 kPa, a rigid bead, no artificial viscosity (docs/VALIDATION.md)."""
import math

import numpy as np
import pytest

from mpisph import jobs
from mpisph.scene import reader as scene
from mpisph.diagnostics.penetration import (Penetration, constant_deceleration_rms, momentum_per_area_3d,
                                            sine_law_rms)
from mpisph.diagnostics.penetration_plots import table2
from mpisph.scene.geometry import lattice_points
from mpisph.solver.simulation import Simulation

DX = 160.8e-6  # m: 6x the seed's spacing
H = 1.3 * DX  # m: smoothing length (h_over_dx of the job)
T_END = 4.0e-3  # s: upper limit; the lab's 1 mm beads stop within 2.5-3.3 ms (Table 2)


def coarse_scene(v0: float) -> dict:
    """jobs/bead_drop_2d_reduced at 6x spacing, 4 x 2.5 mm block; the bead's lowest particles start 2 h + 0.1 dx
    above the dust's top row (no SPH force at t = 0)."""
    over = [f"bodies.dust.spacing={DX}", f"bodies.bead.spacing={DX}", "bodies.dust.size=[4.0e-3,2.5e-3]",
            "bodies.dust.center=[0.0,-1.25e-3]", f"bodies.bead.velocity=[0.0,{-v0}]", f"scene.t_end={T_END}"]
    sc = scene.load(jobs.path("bead_drop_2d_reduced"), over)
    dust, bead = sc["bodies"]
    top = lattice_points(dust, 2)[0][:, 1].max() + dust["center"][1]
    low = lattice_points(bead, 2)[0][:, 1].min()
    y = top + 2 * H + 0.1 * DX - low  # m: the bead's centre
    return scene.load(jobs.path("bead_drop_2d_reduced"), over + [f"bodies.bead.center=[0.0,{y}]"])


_RUNS: dict[float, tuple[dict, Penetration, Simulation]] = {}


def drop(v0: float):
    """Run until the bead has stopped (the diagnostic's gravity-corrected velocity turns upward) or T_END."""
    if v0 not in _RUNS:
        sim = Simulation(coarse_scene(v0))
        diag = Penetration(sim)
        while sim.t < T_END and diag.t_stop is None:
            sim.advance()
            diag.update(sim)
        _RUNS[v0] = (diag.result(sim), diag, sim)
    return _RUNS[v0]


def test_sine_law_and_eq16_helpers():
    # an exact sine-law curve has zero deviation; a curve scaled by 1.1 deviates by 0.1 * rms(sin) = 0.1/sqrt(2)
    T, D = 3e-3, 1e-3
    t = np.linspace(0.0, T, 20001)
    h = -D * np.sin(0.5 * math.pi * t / T)
    assert sine_law_rms(t, h, T, D) < 1e-12
    assert abs(sine_law_rms(t, 1.1 * h, T, D) - 0.1 / math.sqrt(2)) < 1e-3
    assert constant_deceleration_rms(t, -D * (2 * t / T - (t / T) ** 2), T, D) < 1e-12
    # eq. 16 is the identity (m v / A) of a sphere = 8/(3 pi) (m v / A) of the disc of the same radius and density
    R, rho, v = 0.55e-3, 2540.0, 0.65
    assert math.isclose(momentum_per_area_3d(math.pi * R ** 2 * rho, v, R),
                        4 / 3 * math.pi * R ** 3 * rho * v / (math.pi * R ** 2), rel_tol=1e-12)


@pytest.mark.slow
def test_bead_stops():
    res, diag, sim = drop(0.8)
    assert res["contact_time_s"] is not None and res["contact_time_s"] > 0  # it started in free fall
    assert res["stopped"] and sim.t < T_END
    # at the turn the raw velocity is what gravity adds over T (|v| <= g T ~ 0.03 m/s): < 5 % of v0
    assert abs(res["final_velocity_m_s"]) < 0.05 * 0.8
    # a stopping time of the order of the lab's 1 mm beads (Table 2: 2.5-3.3 ms); 2D vs 3D and the coarse
    # resolution allow a factor 2 either way, not more
    assert 1.2e-3 < res["stopping_time_s"] < 6.6e-3


@pytest.mark.slow
def test_depth_grows_with_impact_velocity():
    slow, _, _ = drop(0.3)
    fast, _, _ = drop(0.8)
    assert slow["stopped"] and fast["stopped"]
    # Resolution noise of a depth: the dust surface and the bead's outline are each resolved to about one lattice
    # spacing, so two depths at the same resolution differ by noise < 2 dx = 0.32 mm. The lab fit eq. 12
    # (D ~ v0^0.89) predicts D(0.8)/D(0.3) = 2.4, i.e. a difference of ~0.5 mm for D(0.8) ~ 0.9 mm.
    assert fast["penetration_depth_m"] - slow["penetration_depth_m"] > 2 * DX


@pytest.fixture(scope="module")
def drop_3x():
    """jobs/bead_drop_2d_reduced at 3x the seed's spacing (80.4 um, 2,788 particles), 0.65 m/s, to 3.5 ms."""
    sc = scene.load(jobs.path("bead_drop_2d_reduced"), ["bodies.dust.spacing=80.4e-6", "bodies.bead.spacing=80.4e-6"])
    sim = Simulation(sc)
    diag = Penetration(sim)
    while sim.t < sc["scene"]["t_end"] and diag.t_stop is None:
        sim.advance()
        diag.update(sim)
    return diag.result(sim)


@pytest.mark.xfail(strict=True, reason="measured rms 0.040 of D at 3x spacing (0.028 at 4x, 0.024 at 6x, all at "
                   "0.65-0.8 m/s without viscosity): the finer the run, the further from the sine law; the lab curves "
                   "follow it to <= 0.026 D. See docs/VALIDATION.md")
@pytest.mark.slow
def test_deceleration_curve_within_lab_scatter(drop_3x):
    # the seed's scatter: the largest rms deviation of a lab curve from the sine law, in units of its depth
    # (Table 2: sigma_sine / D, largest 0.026 for experiment 10, a 1 mm bead at 0.67 m/s)
    scatter = max(e["sigma_sine_m"] / e["depth_m"] for e in table2())
    assert drop_3x["stopped"]
    assert drop_3x["deceleration_rms_vs_sine_law"] <= scatter
