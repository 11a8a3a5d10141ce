"""A porous bar pulled apart at its ends (jobs/tension_bar.toml, coarsened) with the full solver.

A free bar in uniaxial tension has p = -sigma/3 and sqrt(3 J2) = sigma, so it fails at min(Y, 3|T|): with
Y = |T| (the job's shear_model 'tensile') at |T(phi0)| of seed eq. 8, with the calibrated Y = sqrt(Sigma |T|)
in shear at Y(phi0) ~ 0.19 |T|.

Resolution error, measured (radial return, quasi-static edot = 30/s, 0.3 x 0.3 x 1.5 mm bar): the peak grip
stress over the lattice cross-section A0 = (n dx)^2 is 0.819, 0.866 and 0.884 |T| for n = 5, 7, 9 particles
across: a deficit of about dx/W (1/n) — the SPH bar carries load over a cross-section ~0.25 dx narrower on each
free face (kernel deficiency of the surface). First-order Richardson extrapolation of the pairs (5, 7) and
(7, 9) gives 0.98 and 0.95 |T|. Faster pulling adds an inertial overshoot (+2 % at edot = 100/s, +8 % at
300/s for n = 5), as does the Benz-Asphaug limiter at this rate (-1 % against radial return).
"""
import numpy as np
import pytest

from mpisph import jobs
from mpisph.scene import reader as scene
from mpisph.calibration.tension import run_tension

DX = 7.5e-5  # m: 5 particles across the 0.3 mm bar, 21 along 1.5 mm (525 particles)
N_ACROSS = 5
EDOT = 100.0  # 1/s: nominal strain rate (grips at +-0.07 m/s)


def t_abs_eq8(phi: float) -> float:
    """|T(phi)| = 10^(2.8 + 1.48 phi) Pa, seed eq. 8 (independent of the solver's strength module)."""
    return 10.0 ** (2.8 + 1.48 * phi)


def pull(shear_model: str, strain_end: float):
    sc = scene.load(jobs.path("tension_bar"), [f"bodies.bar.spacing={DX}", f"materials.dust.shear_model={shear_model}"])
    return run_tension(sc, strain_rate=EDOT, stop_drop=0.5, strain_end=strain_end)


@pytest.mark.slow
def test_bar_fails_at_tensile_strength():
    res = pull("tensile", 0.2)
    assert res.n_particles == N_ACROSS ** 2 * 21
    t_abs = t_abs_eq8(res.phi0)
    assert res.prediction["sigma_f"] == pytest.approx(t_abs, rel=1e-12)
    stress = res.array("stress")
    # the peak lies within the resolution error 1/n of |T| (measured 0.838 |T| at this rate), and not above |T|
    # beyond the inertial overshoot
    assert 1.0 - 1.0 / N_ACROSS - 0.05 < res.peak_stress / t_abs < 1.03
    # it failed: the load fell to half its peak after necking, before 20 % strain (measured ~6 %)
    assert stress[-1] < 0.5 * res.peak_stress and res.columns["strain"][-1] < 0.2
    assert res.array("necking")[-1] < 0.99  # the narrowest layer contracted
    # the peak sits at the end of the elastic range: strain |T|/E, E = 9 K mu/(3K + mu) = 1.286 K0 (mu = K/2)
    e_yield = t_abs / (9 * 0.5 / 3.5 * 3.0e5)
    assert e_yield < res.strain_at_peak < 2.0 * e_yield


def test_bar_with_calibrated_shear_strength_fails_in_shear():
    res = pull("sqrt", 0.02)
    y, t_abs = res.prediction["Y"], t_abs_eq8(res.phi0)
    assert y == pytest.approx(np.sqrt(37.12 * t_abs), rel=2e-3)  # Y = sqrt(Sigma |T|), Sigma(0.15) = 37.12 Pa
    # yields at the shear strength (~0.19 |T|; measured 0.96 Y at this rate, i.e. Y (1 - 1/n) + ~27 Pa of
    # inertial overshoot) and does not harden towards |T| afterwards (2 % strain = 20 yield strains)
    assert 1.0 - 1.0 / N_ACROSS - 0.1 < res.peak_stress / y < 1.1
    assert res.peak_stress < 0.3 * t_abs
    assert res.columns["strain"][-1] >= 0.02 and res.array("stress")[-1] < res.peak_stress
