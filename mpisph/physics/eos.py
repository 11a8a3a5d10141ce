"""Equations of state by material kind, evaluated in right-hand-side stages (no state change).

linear elastic: p = K0 (rho/rho0 - 1); Murnaghan (seed eq. 14): p = (K0/n) ((rho/rho0)^n - 1);
Sirono (seed eq. 7): the clipped elastic branch of `sirono.stage_pressure`. Pressure in Pa, compression positive.
The bulk stiffness rho dp/drho sets the P-wave speed c_P = sqrt((K + 2 mu (1 - 1/d))/rho) (docs/PHYSICS.md: time step).

These small functions are not cached on their own (`@njit` without cache): they are compiled into the cached
loops that call them (the cache folder is keyed on all sources, see `mpisph/__init__.py`).
"""
import math

from numba import njit

from .. import materials as M
from .sirono import stage_pressure
from .strength import shear_modulus


@njit
def pressure(rho, rho0p, K, row):
    """Pressure (Pa) of a particle of material `row`; rho0p, K are the Sirono state (ignored otherwise)."""
    kind = row[M.EOS]
    if kind == 0.0:
        return row[M.K0] * (rho / row[M.RHO0] - 1.0)
    if kind == 1.0:
        n = row[M.N_MURN]
        return row[M.K0] / n * ((rho / row[M.RHO0]) ** n - 1.0)
    return stage_pressure(rho, rho0p, K, row)


@njit
def bulk_stiffness(rho, K, row):
    """rho dp/drho (Pa) on the elastic branch: K0, K0 (rho/rho0)^n, or the stored Sirono K."""
    kind = row[M.EOS]
    if kind == 0.0:
        return row[M.K0]
    if kind == 1.0:
        return row[M.K0] * (rho / row[M.RHO0]) ** row[M.N_MURN]
    return K


@njit
def p_wave_speed(rho, K, row, dim, solid):
    """c_P = sqrt((K + 2 mu (1 - 1/d)) / rho) in m/s; mu = 0 unless `solid` (docs/PHYSICS.md: time step)."""
    kb = bulk_stiffness(rho, K, row)
    mu = shear_modulus(kb, row) if solid else 0.0
    return math.sqrt(max(kb + 2.0 * mu * (1.0 - 1.0 / dim), 0.0) / rho)
