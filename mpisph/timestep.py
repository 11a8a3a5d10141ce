"""Adaptive time step (docs/PHYSICS.md: time step).

dt = min_i ( C h_i / c_i,  h_i / (c_i + 1.2 (alpha_i c_i + beta_i max_j |mu_ij|)),  f_a sqrt(h_i / |a_i|),
             dt_max,  (skin h_max / 2 - d) / v_max )
with c_i the P-wave speed (courant limit), the viscosity limit (no Courant factor: with alpha = 1 it
is 0.45 h/c and the courant limit 0.3 h/c rules), the acceleration limit, and a last term that keeps every
particle within skin h_max / 2 of its position at the last build of the halo and the lists (d: the largest
displacement since that build at the start of the step, 0 right after it; `mpisph.simulation`).
A step below `dt_min` stops the run with a message naming the limiting particle (by gid) and what limited it.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .materials import ALPHA, BETA

LIMITS = ("sound speed", "acceleration", "dt_max", "halo skin", "viscosity")


class StepCollapse(RuntimeError):
    """The time step fell below numerics.dt_min."""


def candidate(p, rates, table, numerics: dict, h_max: float, skin: float, moved: float = 0.0):
    """Local (dt, gid of the limiting particle, index into LIMITS)."""
    n = p.n_local
    if n == 0:
        return np.inf, -1, 2
    alpha = rates.alpha if rates.alpha is not None else _NO_ALPHA
    lim = _particle_limits(p.h, rates.c, alpha, p.mat, table, rates.mu_max, rates.dvdt, p.v,
                           float(numerics["courant"]), float(numerics["accel_factor"]))
    (dt_c, i_c), (dt_a, i_a), (dt_v, i_v), (v2max, i_fast) = lim
    vmax = math.sqrt(v2max)
    halo = (0.5 * skin * h_max - moved) / vmax if vmax > 0 and skin > 0 else np.inf
    cands = (dt_c, dt_a, numerics["dt_max"], halo, dt_v)
    k = min(range(5), key=cands.__getitem__)  # the first smallest, as np.argmin of finite values
    i = {0: i_c, 1: i_a, 4: i_v}.get(k, i_fast)
    return float(cands[k]), int(p.gid[i]), k


_NO_ALPHA = np.zeros(0)  # `_particle_limits`: take alpha from the material table


@njit(cache=True)
def _particle_limits(h, c, alpha, mat, table, mu_max, dvdt, v, courant, accel):
    """((min dt, first particle) of the sound-speed, acceleration and viscosity limits, (max |v|^2, particle
    with the largest sum |v_a|)) over the rows of dvdt, in one pass; inf where a limit does not apply. alpha and
    beta are the material table's (ALPHA, BETA) unless `alpha` has a row per particle."""
    n, dim = dvdt.shape
    own_alpha = alpha.shape[0] > 0
    dtc, dta, dtv = np.inf, np.inf, np.inf
    ic = ia = iv = ifast = 0
    v2max, v1max = 0.0, -1.0
    for i in range(n):
        if c[i] > 0.0:
            t = courant * h[i] / c[i]
            if t < dtc:
                dtc, ic = t, i
        a_i = alpha[i] if own_alpha else table[mat[i], ALPHA]
        sig = c[i] + 1.2 * (a_i * c[i] + table[mat[i], BETA] * mu_max[i])
        if sig > 0.0:
            t = h[i] / sig
            if t < dtv:
                dtv, iv = t, i
        a2 = 0.0
        v2 = 0.0
        v1 = 0.0
        for a in range(dim):
            a2 += dvdt[i, a] * dvdt[i, a]
            v2 += v[i, a] * v[i, a]
            v1 += abs(v[i, a])
        if a2 > 0.0:
            t = accel * math.sqrt(h[i] / math.sqrt(a2))
            if t < dta:
                dta, ia = t, i
        if v2 > v2max:
            v2max = v2
        if v1 > v1max:
            v1max, ifast = v1, i
    return (dtc, ic), (dta, ia), (dtv, iv), (v2max, ifast)


def global_step(p, rates, table, numerics: dict, h_max: float, skin: float, domain, step: int,
                moved: float = 0.0) -> float:
    """Global dt (identical on all ranks); raises StepCollapse below numerics.dt_min. `moved` (m): d above."""
    dt, gid, k = candidate(p, rates, table, numerics, h_max, skin, moved)
    dt_g = domain.min(dt)
    if dt_g < numerics["dt_min"]:
        who = domain.max(float(gid) if dt == dt_g else -1.0)
        why = domain.max(float(k) if dt == dt_g else -1.0)
        raise StepCollapse(f"step {step}: time step {dt_g:.3e} s < numerics.dt_min = {numerics['dt_min']:.3e} s, "
                           f"limited by the {LIMITS[int(why)]} of particle gid {int(who)}")
    return dt_g
