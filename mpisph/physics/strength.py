"""Strength relations of porous dust and the moduli (docs/PHYSICS.md: the Sirono model), in Pa.

phi = rho / rho_s is the filling factor; `row` is one row of `mpisph.materials.material_table`.

- compressive strength (seed eq. 10): Sigma(phi) = pm ((phi2 - phi1)/(phi2 - phi) - 1)^(Delta ln 10);
  constant Sigma(phi1 + PHI_CUT) below phi1 + PHI_CUT (constant and continuous); +inf at phi >= phi2.
- tensile strength (seed eq. 8): T(phi) = -10^(T_A + T_B phi), negative (tension).
- bulk modulus (seed eq. 15 with the floor of docs/PHYSICS.md): K(rho) = max(K0 (rho/rho_i)^K_EXP, K_FLOOR).
- shear strength Y(phi) by SHEAR_MODEL: -1 none (+inf), 0 sqrt(Sigma |T|), 1 Sigma, 2 |T|,
  3 C Sigma^beta |T|^(1-beta) (seed's generalisation), 4 constant row[YIELD].
- damaged shear strength: Y_eff = f Y(phi) with f = 1 - D the strength factor of tensile damage (docs/PHYSICS.md:
  tensile damage); Y = +inf stays +inf (a material without a strength model has nothing to soften).
- shear modulus: row[MU] when >= 0 (dense solids), else MU_RATIO K (Sirono: mu = K/2).

Shear strength near phi2 (decision): Sigma diverges at phi2, but Y must stay finite for models 0, 1 and 3.
Y evaluates Sigma at min(phi, phi2 - Y_PHI_MARGIN) with Y_PHI_MARGIN = 1e-3 (filling-factor units): the Sigma
entering Y is capped at Sigma(phi2 - 1e-3) (calibrated curve: 4.66 MPa; model 0 Y = 1.455e5 Pa at phi 0.579,
1.457e5 Pa at phi2), so Y is finite and continuous in phi; |T| keeps following eq. 8. Only filling factors within
1e-3 of phi2 see the cap. The EOS itself keeps Sigma = +inf at phi >= phi2.
"""
import math

import numpy as np
from numba import njit

from mpisph.materials import (DELTA, K0, K_EXP, K_FLOOR, MU, MU_RATIO, PHI1, PHI2, PHI_CUT, PM, RHO_I, SHEAR_BETA,
                              SHEAR_C, SHEAR_MODEL, T_A, T_B, YIELD)

LN10 = math.log(10.0)
#: filling-factor distance below phi2 at which the shear strength stops following Sigma (see module docstring)
Y_PHI_MARGIN = 1.0e-3


@njit(cache=True)
def compressive_strength(phi, row):
    """Sigma(phi) in Pa (seed eq. 10), plateau below phi1 + PHI_CUT, +inf at phi >= phi2."""
    phi1 = row[PHI1]
    phi2 = row[PHI2]
    phi_c = phi1 + row[PHI_CUT]
    if phi < phi_c:
        phi = phi_c
    if phi >= phi2:
        return np.inf
    x = (phi2 - phi1) / (phi2 - phi) - 1.0
    if x <= 0.0:  # only at phi == phi1 with a zero plateau offset
        return 0.0
    return row[PM] * x ** (row[DELTA] * LN10)


@njit(cache=True)
def tensile_strength(phi, row):
    """T(phi) = -10^(T_A + T_B phi) in Pa (seed eq. 8); negative."""
    return -(10.0 ** (row[T_A] + row[T_B] * phi))


@njit(cache=True)
def bulk_modulus(rho, row):
    """K(rho) = max(K0 (rho/rho_i)^K_EXP, K_FLOOR) in Pa (seed eq. 15, the floor of docs/PHYSICS.md)."""
    k = row[K0] * (rho / row[RHO_I]) ** row[K_EXP]
    return max(k, row[K_FLOOR])


@njit(cache=True)
def shear_strength(phi, row):
    """Von Mises shear strength Y(phi) in Pa for the material's SHEAR_MODEL (finite near phi2, see module doc)."""
    model = int(row[SHEAR_MODEL])
    if model == -1:
        return np.inf
    if model == 4:
        return row[YIELD]
    t_abs = -tensile_strength(phi, row)
    if model == 2:
        return t_abs
    sig = compressive_strength(min(phi, row[PHI2] - Y_PHI_MARGIN), row)
    if model == 0:
        return math.sqrt(sig * t_abs)
    if model == 1:
        return sig
    beta = row[SHEAR_BETA]
    return row[SHEAR_C] * sig ** beta * t_abs ** (1.0 - beta)


@njit(cache=True)
def damaged_shear_strength(phi, row, f):
    """Y_eff = f Y(phi) in Pa, f in [0, 1] the strength factor; +inf where Y is +inf."""
    y = shear_strength(phi, row)
    if y == np.inf:
        return y
    return f * y


@njit(cache=True)
def shear_modulus(K, row):
    """mu in Pa: the fixed row[MU] when >= 0, else MU_RATIO * K (K the particle's stored bulk modulus)."""
    if row[MU] >= 0.0:
        return row[MU]
    return row[MU_RATIO] * K
