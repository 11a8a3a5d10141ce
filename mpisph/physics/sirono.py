"""Modified Sirono equation of state (seed eq. 7) as a per-particle state machine (docs/PHYSICS.md: the Sirono model), in Pa.

State per particle: density rho, reference (stress-free) density rho0', stored bulk modulus K and the
diagnostics rho_c+ (largest density in compressive flow) and rho_c- (smallest in tensile flow).
Filling factor phi = rho / rho_s with rho_s = row[RHO0]. Pressure is positive in compression.

Committed update, once per accepted step (ungated rule):
  p_tr = K (rho/rho0' - 1);
  p_tr >= Sigma(phi): compressive flow, p = Sigma, K = K(rho), rho0' = rho / (1 + Sigma/K), rho_c+ = max;
  p_tr <= T(phi):     tensile flow,     p = T,     K = K(rho), rho0' = rho / (1 + T/K),     rho_c- = min;
  otherwise elastic, p = p_tr, state unchanged.
After flow, p = K (rho/rho0' - 1) is the elastic line through the last plastic point; unloading reaches p = 0 at
rho = rho0' (permanent filling factor rho0'/rho_s). At phi >= phi2 Sigma = +inf, so no compressive flow (no
further compaction: the particle is elastic in compression); tensile flow stays possible there.
Predictor stages use p = clip(K (rho/rho0' - 1), T, Sigma) and leave the state alone. After a commit that
clipping returns the committed pressure, so the solver can take p from `stage_pressure` at any time.

Strength factor (tensile damage, docs/PHYSICS.md: tensile damage): the `_f` variants take a per-particle factor
f = 1 - D in [0, 1] and use T_eff = f T(phi) in place of T; compression (Sigma) is untouched, a closed crack carries
it. f = 1 gives the undamaged model bit for bit (f T with f = 1.0 is T exactly); the undamaged entry points call
them with the constant 1.0. `commit_all_damaged` also accumulates each particle's volumetric work in tensile flow,
-p d eps_t with d eps_t = ln(rho0'_old / rho0'_new) the tensile plastic volumetric strain of the step (J/m^3).
"""
import math

import numpy as np
from numba import njit

from mpisph.materials import EOS, K0, PHI2, RHO0, RHO_FLOOR
from mpisph.physics.strength import bulk_modulus, compressive_strength, tensile_strength

SIRONO = 2  # EOS kind of mpisph.materials.EOS_KINDS["sirono"]
ELASTIC, COMPRESSIVE_FLOW, TENSILE_FLOW = 0, 1, 2


@njit(cache=True)
def stage_pressure_f(rho, rho0p, K, row, f):
    """p = clip(K (rho/rho0' - 1), f T(phi), Sigma(phi)) in Pa, phi = rho/rho_s, f the strength factor; no state
    change."""
    phi = rho / row[RHO0]
    p = K * (rho / rho0p - 1.0)
    sig = compressive_strength(phi, row)
    if p > sig:
        return sig
    t = f * tensile_strength(phi, row)
    if p < t:
        return t
    return p


@njit(cache=True)
def stage_pressure(rho, rho0p, K, row):
    """p = clip(K (rho/rho0' - 1), T(phi), Sigma(phi)) in Pa, phi = rho/rho_s; no state change."""
    return stage_pressure_f(rho, rho0p, K, row, 1.0)


@njit(cache=True)
def commit_particle(rho, rho0p, K, rho_cp, rho_cm, row):
    """One committed EOS update of one particle.

    Returns (p, rho0p_new, K_new, rho_cp_new, rho_cm_new, regime), regime 0 elastic, 1 compressive flow,
    2 tensile flow.
    """
    return commit_particle_f(rho, rho0p, K, rho_cp, rho_cm, row, 1.0)


@njit(cache=True)
def commit_particle_f(rho, rho0p, K, rho_cp, rho_cm, row, f):
    """`commit_particle` with the tensile strength f T(phi) (f the strength factor)."""
    phi = rho / row[RHO0]
    p_tr = K * (rho / rho0p - 1.0)
    sig = compressive_strength(phi, row)  # +inf at phi >= phi2: never compressive flow there
    if p_tr >= sig:
        k_new = bulk_modulus(rho, row)
        return sig, rho / (1.0 + sig / k_new), k_new, max(rho_cp, rho), rho_cm, COMPRESSIVE_FLOW
    t = f * tensile_strength(phi, row)
    if p_tr <= t:
        k_new = bulk_modulus(rho, row)
        return t, rho / (1.0 + t / k_new), k_new, rho_cp, min(rho_cm, rho), TENSILE_FLOW
    return p_tr, rho0p, K, rho_cp, rho_cm, ELASTIC


@njit(cache=True)
def commit_all(n, mat, rho, rho0p, K, rho_cp, rho_cm, table, counts):
    """Committed update in place for particles 0..n-1 of Sirono materials (row[EOS] == 2).

    First clamps rho >= RHO_FLOOR * rho_s (in place). `counts` (int64, length 4) accumulates
    [n_compressive_flow, n_tensile_flow, n_density_floor_clamps, n_at_phi2].
    """
    for i in range(n):
        row = table[mat[i]]
        if row[EOS] != SIRONO:
            continue
        _floor(i, rho, row, counts)
        _, rho0p[i], K[i], rho_cp[i], rho_cm[i], regime = commit_particle(
            rho[i], rho0p[i], K[i], rho_cp[i], rho_cm[i], row)
        _count(regime, counts)


@njit(cache=True)
def _floor(i, rho, row, counts):
    """Clamp rho[i] >= RHO_FLOOR rho_s (counts[2]); count a particle at phi >= phi2 (counts[3])."""
    rho_min = row[RHO_FLOOR] * row[RHO0]
    if rho[i] < rho_min:
        rho[i] = rho_min
        counts[2] += 1
    if rho[i] >= row[PHI2] * row[RHO0]:
        counts[3] += 1


@njit(cache=True)
def _count(regime, counts):
    """Count a committed update's flow: compressive (counts[0]) or tensile (counts[1])."""
    if regime == COMPRESSIVE_FLOW:
        counts[0] += 1
    elif regime == TENSILE_FLOW:
        counts[1] += 1


@njit(cache=True)
def commit_all_damaged(n, mat, rho, rho0p, K, rho_cp, rho_cm, strength, work, table, counts):
    """`commit_all` with the tensile strength strength[i] T(phi) (the damage effect's strength factor); adds each
    particle's volumetric work in tensile flow, -p_new ln(rho0'_old / rho0'_new) >= 0 (J/m^3), to work[i]."""
    for i in range(n):
        row = table[mat[i]]
        if row[EOS] != SIRONO:
            continue
        _floor(i, rho, row, counts)
        old = rho0p[i]
        p, rho0p[i], K[i], rho_cp[i], rho_cm[i], regime = commit_particle_f(
            rho[i], old, K[i], rho_cp[i], rho_cm[i], row, strength[i])
        _count(regime, counts)
        if regime == TENSILE_FLOW:
            de = math.log(old / rho0p[i])
            if de > 0.0:
                work[i] -= p * de


@njit(cache=True)
def initial_state(n, mat, rho, table):
    """Initial (rho0p, K, rho_cp, rho_cm) arrays of length n: rho0' = rho_c+ = rho_c- = rho, K = K(rho).

    Non-Sirono particles get rho0' = rho_c+- = rho and K = row[K0] (unused by their equations of state).
    """
    rho0p = np.empty(n)
    k = np.empty(n)
    rho_cp = np.empty(n)
    rho_cm = np.empty(n)
    for i in range(n):
        row = table[mat[i]]
        rho0p[i] = rho[i]
        rho_cp[i] = rho[i]
        rho_cm[i] = rho[i]
        if row[EOS] == SIRONO:
            k[i] = bulk_modulus(rho[i], row)
        else:
            k[i] = row[K0]
    return rho0p, k, rho_cp, rho_cm
