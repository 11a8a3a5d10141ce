"""Adaptive time step (SPEC section 5).

dt = min_i ( C h_i / c_i,  h_i / (c_i + 1.2 (alpha_i c_i + beta_i max_j |mu_ij|)),  f_a sqrt(h_i / |a_i|),
             dt_max,  (skin h_max / 2 - d) / v_max )
with c_i the P-wave speed (courant limit), the viscosity limit of the SPEC (no Courant factor: with alpha = 1 it
is 0.45 h/c and the courant limit 0.3 h/c rules), the acceleration limit, and a last term that keeps every
particle within skin h_max / 2 of its position at the last build of the halo and the lists (d: the largest
displacement since that build at the start of the step, 0 right after it; `mpisph.simulation`).
A step below `dt_min` stops the run with a message naming the limiting particle (by gid) and what limited it.
"""
from __future__ import annotations

import numpy as np

from .materials import ALPHA, BETA

LIMITS = ("sound speed", "acceleration", "dt_max", "halo skin", "viscosity")


class StepCollapse(RuntimeError):
    """The time step fell below numerics.dt_min."""


def candidate(p, rates, table, numerics: dict, h_max: float, skin: float, moved: float = 0.0):
    """Local (dt, gid of the limiting particle, index into LIMITS)."""
    n = p.n_local
    if n == 0:
        return np.inf, -1, 2
    h = p.h[:n]
    mat = p.mat[:n]
    alpha = rates.alpha if rates.alpha is not None else table[mat, ALPHA]
    c = rates.c
    sig = c + 1.2 * (alpha * c + table[mat, BETA] * rates.mu_max)
    with np.errstate(divide="ignore"):
        dt_c = np.where(c > 0, numerics["courant"] * h / np.where(c > 0, c, 1.0), np.inf)
        dt_v = np.where(sig > 0, h / np.where(sig > 0, sig, 1.0), np.inf)
        amag = np.sqrt(np.einsum("ij,ij->i", rates.dvdt, rates.dvdt))
        dt_a = np.where(amag > 0, numerics["accel_factor"] * np.sqrt(h / np.where(amag > 0, amag, 1.0)), np.inf)
    vmax = float(np.sqrt(np.max(np.einsum("ij,ij->i", p.v[:n], p.v[:n]))))
    halo = (0.5 * skin * h_max - moved) / vmax if vmax > 0 and skin > 0 else np.inf
    cands = [dt_c.min(), dt_a.min(), numerics["dt_max"], halo, dt_v.min()]
    k = int(np.argmin(cands))
    per_particle = {0: dt_c, 1: dt_a, 4: dt_v}
    i = int(np.argmin(per_particle[k])) if k in per_particle else int(np.argmax(np.abs(p.v[:n]).sum(1)))
    return float(cands[k]), int(p.gid[i]), k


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
