"""Strength relations (seed eqs. 8, 10, 15; docs/PHYSICS.md: the Sirono model) against hand formulas and the values of eqs. 8, 10, 15."""
import math

import pytest

from mpisph.materials import PHI1, PHI2, PHI_CUT, material_table, resolve_material
from mpisph.physics.strength import (Y_PHI_MARGIN, bulk_modulus, compressive_strength, shear_modulus,
                                     shear_strength, tensile_strength)

RHO_S = 2000.0


def dust_row(**kw):
    return material_table([resolve_material("dust", {"eos": "sirono", **kw})])[0]


def sigma_hand(phi, phi1=0.12, phi2=0.58, pm=1.3e3, delta=0.58):
    return pm * math.pow((phi2 - phi1) / (phi2 - phi) - 1.0, delta * math.log(10.0))


def t_hand(phi):
    return -math.pow(10.0, 2.8 + 1.48 * phi)


def k_hand(phi):
    return max(3.0e5 * math.pow(phi * RHO_S / 300.0, 4), 2000.0)


@pytest.mark.parametrize("phi", [0.13, 0.15, 0.2, 0.3, 0.45, 0.55, 0.579])
def test_sigma_and_t_match_hand_formulas(phi):
    row = dust_row()
    # same formula evaluated by math.pow in double precision: only rounding differs
    assert compressive_strength(phi, row) == pytest.approx(sigma_hand(phi), rel=1e-12)
    assert tensile_strength(phi, row) == pytest.approx(t_hand(phi), rel=1e-12)
    assert tensile_strength(phi, row) < 0.0


@pytest.mark.parametrize("curve,params", [("omnidirectional", (0.12, 0.58, 13.0e3, 0.58)),
                                          ("unidirectional", (0.15, 0.33, 5.6e3, 0.33))])
def test_sigma_other_curves(curve, params):
    row = dust_row(sigma_curve=curve)
    for phi in (0.2, 0.25, 0.3):
        assert compressive_strength(phi, row) == pytest.approx(sigma_hand(phi, *params), rel=1e-12)


@pytest.mark.parametrize("curve,params", [("calibrated", (0.12, 0.58, 1.3e3, 0.58)),
                                          ("omnidirectional", (0.12, 0.58, 13.0e3, 0.58)),
                                          ("unidirectional", (0.15, 0.33, 5.6e3, 0.33))])
def test_sigma_inverts_the_seed_fit_eq9(curve, params):
    """The seed fits its compression measurements as phi(p) (eq. 9, Table 1's parameters); Sigma(phi) of eq. 10
    is that fit solved for p. The code's Sigma, put into the fit, gives back phi, along the whole curve."""
    from mpisph.calibration.compression import fermi_phi
    row = dust_row(**({} if curve == "calibrated" else {"sigma_curve": curve}))
    phi1, phi2 = params[:2]
    for phi in [phi1 + (phi2 - phi1) * f for f in (0.05, 0.2, 0.5, 0.8, 0.95, 0.999)]:
        assert float(fermi_phi(compressive_strength(phi, row), *params)) == pytest.approx(phi, rel=1e-12)


# docs/PHYSICS.md: the Sirono model reference values: phi, Sigma (Pa), |T| (Pa), Y (Pa), K (MPa, digits quoted)
REFERENCE = [(0.15, 37, 1052, 198, "0.30"), (0.23, 277, 1382, 619, "1.66"), (0.35, 1300, 2080, 1644, "8.9")]


@pytest.mark.parametrize("phi,sigma,t_abs,y,k_mpa", REFERENCE)
def test_spec_reference_table(phi, sigma, t_abs, y, k_mpa):
    row = dust_row()
    assert round(compressive_strength(phi, row)) == sigma
    assert round(-tensile_strength(phi, row)) == t_abs
    assert round(shear_strength(phi, row)) == y
    decimals = len(k_mpa.split(".")[1])
    assert f"{bulk_modulus(phi * RHO_S, row) / 1e6:.{decimals}f}" == k_mpa


def test_sigma_equals_pm_at_phi_035():
    row = dust_row()
    lo, hi = 0.2, 0.5  # Sigma is increasing: bisection on Sigma(phi) - pm
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if compressive_strength(mid, row) < 1.3e3:
            lo = mid
        else:
            hi = mid
    # (phi2 - phi1)/(phi2 - phi) = 2 gives phi = 0.35 exactly; bisection to machine precision
    assert 0.5 * (lo + hi) == pytest.approx(0.35, abs=1e-12)


def test_plateau_below_phi_cut_constant_and_continuous():
    row = dust_row()
    phi_cut = row[PHI1] + row[PHI_CUT]
    assert phi_cut == pytest.approx(0.125, abs=1e-15)
    s_cut = compressive_strength(phi_cut, row)
    assert s_cut == pytest.approx(sigma_hand(0.125), rel=1e-12)
    for phi in (0.0, 0.01, 0.05, 0.119, 0.12, 0.124, phi_cut - 1e-12):
        assert compressive_strength(phi, row) == s_cut
    # d ln Sigma / d phi ~ 270 at phi_cut: a 1e-9 step changes Sigma by ~3e-7 relative
    above = compressive_strength(phi_cut + 1e-9, row)
    assert above > s_cut
    assert above / s_cut - 1.0 < 1e-6


def test_sigma_infinite_at_and_above_phi2():
    row = dust_row()
    assert compressive_strength(row[PHI2], row) == math.inf
    assert compressive_strength(0.7, row) == math.inf
    below = compressive_strength(row[PHI2] - 1e-9, row)
    assert math.isfinite(below) and below > 1e12


def test_bulk_modulus_power_law_and_floor():
    row = dust_row()
    for phi in (0.1, 0.15, 0.3, 0.5):
        assert bulk_modulus(phi * RHO_S, row) == pytest.approx(k_hand(phi), rel=1e-12)
    rho_x = 300.0 * (2000.0 / 3.0e5) ** 0.25  # where K0 (rho/rho_i)^4 = 2000 Pa: 85.8 kg/m^3
    for rho in (1.0, 20.0, 50.0, rho_x * (1 - 1e-9)):
        assert bulk_modulus(rho, row) == 2000.0
    assert bulk_modulus(rho_x * (1 + 1e-9), row) == pytest.approx(2000.0, rel=1e-8)
    assert bulk_modulus(rho_x * 1.1, row) > 2000.0


def test_shear_strength_models_at_fixed_phi():
    phi = 0.23
    s, t = sigma_hand(phi), -t_hand(phi)
    assert shear_strength(phi, dust_row(shear_model="sqrt")) == pytest.approx(math.sqrt(s * t), rel=1e-12)
    assert shear_strength(phi, dust_row(shear_model="sigma")) == pytest.approx(s, rel=1e-12)
    assert shear_strength(phi, dust_row(shear_model="tensile")) == pytest.approx(t, rel=1e-12)
    gen = dust_row(shear_model="general", shear_C=2.0, shear_beta=0.3)
    assert shear_strength(phi, gen) == pytest.approx(2.0 * s ** 0.3 * t ** 0.7, rel=1e-12)
    half = dust_row(shear_model="general", shear_C=1.0, shear_beta=0.5)
    assert shear_strength(phi, half) == pytest.approx(math.sqrt(s * t), rel=1e-12)
    assert shear_strength(phi, dust_row(shear_model="constant", yield_strength=500.0)) == 500.0
    assert shear_strength(phi, dust_row(shear_model="none")) == math.inf


@pytest.mark.parametrize("model", ["sqrt", "sigma", "general"])
def test_shear_strength_finite_and_continuous_near_phi2(model):
    row = dust_row(shear_model=model, shear_beta=0.3)
    phi_y = 0.58 - Y_PHI_MARGIN
    sig_cap = sigma_hand(phi_y)
    for phi in (0.58, 0.6, 0.9):
        y = shear_strength(phi, row)
        assert math.isfinite(y)
        t = -t_hand(phi)
        expect = {"sqrt": math.sqrt(sig_cap * t), "sigma": sig_cap, "general": sig_cap ** 0.3 * t ** 0.7}[model]
        assert y == pytest.approx(expect, rel=1e-12)
    # continuous across the cap point (T varies by ~1e-9 relative over 1e-9 in phi)
    assert shear_strength(phi_y + 1e-9, row) == pytest.approx(shear_strength(phi_y - 1e-9, row), rel=1e-5)


def test_shear_modulus_ratio_and_fixed():
    row = dust_row()
    assert shear_modulus(3.0e5, row) == 1.5e5
    glass = material_table([resolve_material("glass", {"eos": "murnaghan"})])[0]
    assert shear_modulus(123.0, glass) == 2.5e9
    assert shear_modulus(2000.0, row) == 1000.0  # at the K floor
