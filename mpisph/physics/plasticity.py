"""Von Mises limiting of the deviatoric stress S (docs/PHYSICS.md: the Sirono model), in Pa.

J2 = S_ab S_ab / 2 over the d x d components; the von Mises stress is sqrt(3 J2).
Limiter 0, Benz & Asphaug (default): S <- min(Y^2 / (3 J2), 1) S.
Limiter 1, radial return:             S <- min(Y / sqrt(3 J2), 1) S  (puts sqrt(3 J2) exactly on Y).
Y = +inf or J2 = 0 leave S unchanged. Y(phi) comes from mpisph.physics.strength.shear_strength.
"""
import math

import numpy as np
from numba import njit

from mpisph.materials import LIMITER, RHO0, SHEAR_MODEL
from mpisph.physics.strength import shear_strength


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
