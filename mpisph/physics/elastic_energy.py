"""Elastic energy stored in a particle, from the material's own moduli: the one definition that the integrator
benchmark (`mpisph.app.bench.energy`) and the bounce diagnostic (`mpisph.diagnostics.bounce`) sum.

Per unit volume of the current state (J/m^3), for an elastic branch linear in the density,
p = K (rho / rho_ref - 1) (the linear EOS: rho_ref = rho0, K = K0; the Sirono elastic branch, seed eq. 7:
rho_ref = rho0', K the particle's stored K(rho0')), and the deviatoric stress S = 2 mu dev(eps):

    w = w_bulk + w_shear
    w_bulk  = K [ (1 + x) ln(1 + x) - x ],   x = p / K = rho / rho_ref - 1
    w_shear = S:S / (4 mu)

w_bulk is rho times the work per unit mass int_{rho_ref}^{rho} p / rho'^2 drho' = (K / rho_ref)
(ln(rho / rho_ref) + rho_ref / rho - 1) done along the branch: what the branch gives back when it unloads to
p = 0. It depends on p and K only, and to second order in x it is p^2 / (2 K), the linear-elastic value. (The
exact integral, not p^2 / (2 K): the benchmark checks that the integrator conserves E_kin + E_el, which only the
exact integral of the EOS closes.) mu is the material's shear modulus as the stress rate uses it
(`mpisph.physics.strength.shear_modulus`: the fixed `mu` of a dense solid, MU_RATIO K for Sirono dust); mu <= 0
or K <= 0 stores nothing. A particle's elastic energy (J, in 2D J/m) is its volume m / rho times w.

Murnaghan (seed eq. 14), p = (K0 / n) ((rho / rho0)^n - 1), is not linear in the density; its w_bulk is the same
integral of its own branch, rho (K0 / n) [(rho^(n-1) - rho0^(n-1)) / ((n - 1) rho0^n) + 1 / rho - 1 / rho0]
(`murnaghan_bulk_density`).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .strength import shear_modulus


@njit(cache=True)
def bulk_density(p, K):
    """K ((1 + x) ln(1 + x) - x), x = p / K (J/m^3): the module docstring's w_bulk; 0 for K <= 0."""
    if not K > 0.0:
        return 0.0
    x = p / K
    return K * ((1.0 + x) * math.log1p(x) - x)


@njit(cache=True)
def murnaghan_bulk_density(rho, rho0, K0, n):
    """rho int_{rho0}^{rho} p / rho'^2 drho' (J/m^3) of the Murnaghan branch p = (K0 / n) ((rho / rho0)^n - 1),
    n != 1 (module docstring)."""
    return rho * K0 / n * ((rho ** (n - 1.0) - rho0 ** (n - 1.0)) / ((n - 1.0) * rho0 ** n) + 1.0 / rho - 1.0 / rho0)


@njit(cache=True)
def shear_density(S, mu):
    """S:S / (4 mu) (J/m^3) of one deviatoric stress S (d x d, Pa); 0 for mu <= 0."""
    if not mu > 0.0:
        return 0.0
    ss = 0.0
    for a in range(S.shape[0]):
        for b in range(S.shape[1]):
            ss += S[a, b] * S[a, b]
    return ss / (4.0 * mu)


@njit(cache=True)
def density(p, K, S, mu):
    """w = w_bulk(p, K) + w_shear(S, mu) (J/m^3); S of shape (0, 0) for a material without deviatoric stress."""
    return bulk_density(p, K) + shear_density(S, mu)


@njit(cache=True)
def particle_energies(m, rho, p, K, S, mat, table):
    """E_i = (m_i / rho_i) w(p_i, K_i, S_i, mu_i) (J; J/m in 2D) of each row, mu_i the material's shear modulus
    (`shear_modulus(K_i, table[mat_i])`); S of shape (0, d, d) for no deviatoric stress."""
    n = m.shape[0]
    out = np.empty(n)
    empty = np.zeros((0, 0))
    for i in range(n):
        s = S[i] if S.shape[0] > 0 else empty
        out[i] = m[i] / rho[i] * density(p[i], K[i], s, shear_modulus(K[i], table[mat[i]]))
    return out
