"""Porous box under imposed affine compression (docs/PHYSICS.md, check 2) with the full solver.

Interior particles (kernel support inside the box) of an affinely compressed box stay uniform, and the committed
Sirono pressure on the compressive branch is Sigma(phi) per particle. The checks are therefore on the
volume-averaged interior pressure against eq. 10 evaluated at the bulk filling factor <rho>/rho_s — which fails
if the interior stops being uniform (Sigma is convex: a spread in phi raises <p> above Sigma(<phi>)), if the
continuity equation drifts from the imposed kinematics, or if the state machine leaves the compressive branch.
Eq. 10 is evaluated here with numpy (`fermi_sigma`), independently of the solver's numba `compressive_strength`.
"""
import numpy as np
import pytest

from mpisph import jobs
from mpisph.scene import reader as scene
from mpisph.calibration.compression import (REFERENCE_CURVES, fermi_phi, fermi_sigma, max_phi_deviation,
                                            read_table1, run_compression)
from mpisph.materials import SIGMA_CURVES

MACH = 0.2  # face speed / c_P(0.15): the model is rate independent, a fast rate keeps the test short


def material_curve(sc):
    m = sc["materials"]["dust"]
    return m["phi1"], m["phi2"], m["pm"], m["Delta"]


@pytest.mark.slow
@pytest.mark.parametrize("curve", [pytest.param("dynamic_calibrated", marks=pytest.mark.slow), "omnidirectional"])
def test_isotropic_box_follows_sigma(curve):
    # 11^3 particles: at phi = 0.5 the support 2h spans 3.9 compressed spacings and 27 particles remain interior
    sc = scene.load(jobs.path("compression_isotropic"), ["bodies.box.size=[5e-4, 5e-4, 5e-4]",
                                                         f"materials.dust.sigma_curve={curve}"])
    res = run_compression(sc, "isotropic", mach=MACH, phi_end=0.5)
    phi, p = res.array("phi"), res.array("p_mean")
    assert phi[-1] >= 0.5 and res.array("n_interior").min() >= 27
    band = (phi >= 0.16) & (phi <= 0.5)
    assert band.sum() >= 30 and phi[band].min() < 0.175  # the band is sampled from just after yield
    rel = p[band] / fermi_sigma(phi[band], *material_curve(sc)) - 1.0
    # docs/PHYSICS.md, check 2: within 1 % once yielded (measured: |rel| < 1e-5, the interior is uniform)
    assert np.abs(rel).max() < 0.01
    # interior uniformity: spread of p over the interior. Its source is the midpoint stage, whose velocity
    # v + dt/2 a is not affine where the surface pressure gradient accelerates particles (a ~ p / (rho h)), so it
    # grows with p: measured at phi 0.5 1.2e-4 (pm 1.3 kPa) and 1.0e-3 (pm 13 kPa) of p
    spread = (res.array("p_max") - res.array("p_min"))[band] / p[band]
    assert spread.max() < 3e-3
    # continuity vs kinematics: <rho>/rho_s against phi0 / det F of the initially interior particles
    # (measured 1.2e-4 at phi 0.5: the O(dt) position error of the midpoint step with imposed velocities)
    assert np.abs(phi / res.array("phi_kinematic") - 1.0).max() < 1e-3
    # eq. 9 inverts eq. 10: the simulated (p, phi) lie on the Table 1 curve in phi as well
    dev, _ = max_phi_deviation(phi[band], p[band], material_curve(sc), p_lo=p[band].min(), p_hi=p[band].max())
    assert dev < 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("limiter", ["benz-asphaug", "radial"])
def test_uniaxial_strain_axial_stress_and_yield_bound(limiter):
    # 9 x 9 x 17 column compressed along z to half its height (phi 0.30)
    sc = scene.load(jobs.path("compression_uniaxial"), ["bodies.column.size=[4e-4, 4e-4, 8e-4]",
                                                        f"materials.dust.limiter={limiter}"])
    res = run_compression(sc, "uniaxial", mach=0.3, phi_end=0.3)
    phi, p, axial = res.array("phi"), res.array("p_mean"), res.array("axial")
    assert phi[-1] >= 0.3
    yielded = phi >= 0.16
    # confined compression shortens z only: S_zz <= 0 in every interior particle, so p - S_zz >= p
    assert np.all(res.array("szz_max")[yielded] < 0.0)
    assert np.all(axial >= p)
    assert np.all(axial[yielded] > p[yielded])  # and the deviator carries part of the load after yield
    # von Mises bound after every committed step, all particles (limiters leave sqrt(3 J2) <= Y up to round-off)
    assert res.array("vm_over_y_max").max() <= 1.0 + 1e-9
    # the volumetric response is the isotropic one: p = Sigma(<phi>)
    rel = p[yielded] / fermi_sigma(phi[yielded], *material_curve(sc)) - 1.0
    assert np.abs(rel).max() < 0.01
    dev_over_y = res.array("deviatoric")[yielded] / res.array("y_of_mean_phi")[yielded]
    if limiter == "radial":
        # S = diag(a, a, -2a) put on the yield surface: sqrt(3 J2) = 3|a| = Y, so -S_zz = 2Y/3 exactly
        assert np.abs(dev_over_y - 2.0 / 3.0).max() < 1e-6
    else:
        # Benz-Asphaug scaling S Y^2/(3 J2) of a trial 2 mu edot dt beyond the surface settles below it
        # (fixed point s = (sqrt(D^2 + 4Y^2) - D)/2, D = 2 mu edot dt ~ 10 Y here): measured -S_zz/Y 0.06-0.10
        assert np.all(dev_over_y > 0.0) and np.all(dev_over_y < 2.0 / 3.0)


def test_table1_reference_matches_material_curves():
    curves = read_table1(REFERENCE_CURVES)
    for name, params in SIGMA_CURVES.items():
        assert curves[name] == pytest.approx(params, rel=1e-12)
    # eq. 9 and eq. 10 are inverses; phi(pm) is the midpoint (phi1 + phi2)/2
    for params in curves.values():
        phi = np.linspace(params[0] + 0.01, params[1] - 0.01, 50)
        assert fermi_phi(fermi_sigma(phi, *params), *params) == pytest.approx(phi, abs=1e-12)
        assert fermi_phi(params[2], *params) == pytest.approx(0.5 * (params[0] + params[1]), abs=1e-15)
