"""Von Mises limiting of the deviatoric stress S (docs/PHYSICS.md: the Sirono model), in Pa.

J2 = S_ab S_ab / 2 over the d x d components; the von Mises stress is sqrt(3 J2).
Limiter 0, Benz & Asphaug (default): S <- min(Y^2 / (3 J2), 1) S.
Limiter 1, radial return:             S <- min(Y / sqrt(3 J2), 1) S  (puts sqrt(3 J2) exactly on Y).
Y = +inf or J2 = 0 leave S unchanged. Y(phi) comes from mpisph.physics.strength.shear_strength.

With tensile damage (docs/PHYSICS.md: tensile damage) `limit_all_damaged` limits by Y_eff = (1 - D) Y and adds the
deviatoric elastic energy the limiting removes, (S:S_before - S:S_after) / (4 mu) (J/m^3), to the particle's
damage work while its pressure is tensile (p < 0): inelastic work in tension is what opens a crack.
"""
import math

import numpy as np
from numba import njit

from mpisph.materials import EOS, LIMITER, RHO0, SHEAR_MODEL
from mpisph.physics.sirono import SIRONO, stage_pressure_f
from mpisph.physics.strength import damaged_shear_strength, shear_modulus, shear_strength


@njit(cache=True)
def j2(S, i, dim):
    """J2 = S_ab S_ab / 2 of S[i] (Pa^2); S has shape (N, dim, dim)."""
    s = 0.0
    for a in range(dim):
        for b in range(dim):
            s += S[i, a, b] * S[i, a, b]
    return 0.5 * s


@njit(cache=True)
def limit_deviator(S, i, Y, limiter, dim):
    """Scale S[i] in place onto the yield surface; returns the factor applied (1 when inside or Y = inf)."""
    if Y == np.inf:
        return 1.0
    j = j2(S, i, dim)
    if j <= 0.0:
        return 1.0
    if limiter == 1:
        f = Y / math.sqrt(3.0 * j)
    else:
        f = Y * Y / (3.0 * j)
    if f >= 1.0:
        return 1.0
    for a in range(dim):
        for b in range(dim):
            S[i, a, b] *= f
    return f


@njit(cache=True)
def limit_all(n, mat, rho, S, table, dim):
    """Limit S of particles 0..n-1 whose material has SHEAR_MODEL != -1, with phi = rho/row[RHO0].

    Returns the number of particles whose S was scaled (factor < 1).
    """
    count = 0
    for i in range(n):
        row = table[mat[i]]
        if row[SHEAR_MODEL] == -1.0:
            continue
        y = shear_strength(rho[i] / row[RHO0], row)
        if limit_deviator(S, i, y, int(row[LIMITER]), dim) < 1.0:
            count += 1
    return count


@njit(cache=True)
def limit_all_damaged(n, mat, rho, rho0p, K, S, damage, work, table, dim):
    """`limit_all` with Y_eff = (1 - damage[i]) Y(phi); for Sirono particles whose pressure (with the damaged
    tensile strength) is < 0, adds the removed deviatoric energy (S:S_before - S:S_after) / (4 mu) (J/m^3) to
    work[i]. Returns the number of particles whose S was scaled."""
    count = 0
    for i in range(n):
        row = table[mat[i]]
        if row[SHEAR_MODEL] == -1.0:
            continue
        f = 1.0 - damage[i]
        y = damaged_shear_strength(rho[i] / row[RHO0], row, f)
        before = 2.0 * j2(S, i, dim)
        if limit_deviator(S, i, y, int(row[LIMITER]), dim) < 1.0:
            count += 1
            if row[EOS] == SIRONO and stage_pressure_f(rho[i], rho0p[i], K[i], row, f) < 0.0:
                mu = shear_modulus(K[i], row)
                if mu > 0.0:
                    work[i] += (before - 2.0 * j2(S, i, dim)) / (4.0 * mu)
    return count
