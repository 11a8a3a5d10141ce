"""Adaptive time step (docs/PHYSICS.md: time step).

dt = min_i ( C h_i / c_i,  f_a sqrt(h_i / |a_i|),  dt_max,  (skin h_max / 2 - d) / v_max,  the effects' limits )
with c_i the P-wave speed (courant limit), the acceleration limit, and a term that keeps every particle within
skin h_max / 2 of its position at the last build of the halo and the lists (d: the largest displacement since
that build at the start of the step, 0 right after it; `mpisph.solver.simulation`). An enabled effect adds its own
limit through `Effect.dt_limit` (the viscosity's: h_i / (c_i + 1.2 (alpha_i c_i + beta_i max_j |mu_ij|))).
A step below `dt_min` stops the run with a message naming the limiting particle (by gid) and what limited it.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


#: the core's limits, in the order they are compared; the effects' limits (`Effect.dt_limit`) follow
LIMITS = ("sound speed", "acceleration", "dt_max", "halo skin")


class StepCollapse(RuntimeError):
    """The time step fell below numerics.dt_min."""


def candidate(p, rates, numerics: dict, h_max: float, skin: float, moved: float = 0.0, limits=()):
    """Local (dt, gid of the limiting particle, index into LIMITS + the effects' limits). `limits`: (name, fn) of
    the enabled effects' time-step limits, fn(p, rates) -> (dt, row of the limiting particle)."""
    n = p.n_local
    if n == 0:
        return np.inf, -1, 2
    lim = _particle_limits(p.h, rates.c, rates.dvdt, p.v, float(numerics["courant"]), float(numerics["accel_factor"]))
    (dt_c, i_c), (dt_a, i_a), (v2max, i_fast) = lim
    vmax = math.sqrt(v2max)
    halo = (0.5 * skin * h_max - moved) / vmax if vmax > 0 and skin > 0 else np.inf
    cands = [dt_c, dt_a, numerics["dt_max"], halo]
    rows = [i_c, i_a, i_fast, i_fast]
    for _, fn in limits:
        dt_e, i_e = fn(p, rates)
        cands.append(dt_e)
        rows.append(i_e)
    k = min(range(len(cands)), key=cands.__getitem__)  # the first smallest, as np.argmin of finite values
    return float(cands[k]), int(p.gid[rows[k]]), k


@njit(cache=True)
def _particle_limits(h, c, dvdt, v, courant, accel):
    """((min dt, first particle) of the sound-speed and acceleration limits, (max |v|^2, particle with the
    largest sum |v_a|)) over the rows of dvdt, in one pass; inf where a limit does not apply."""
    n, dim = dvdt.shape
    dtc, dta = np.inf, np.inf
    ic = ia = ifast = 0
    v2max, v1max = 0.0, -1.0
    for i in range(n):
        if c[i] > 0.0:
            t = courant * h[i] / c[i]
            if t < dtc:
                dtc, ic = t, i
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
    return (dtc, ic), (dta, ia), (v2max, ifast)


def global_step(p, rates, numerics: dict, h_max: float, skin: float, domain, step: int,
                moved: float = 0.0, limits=()) -> float:
    """Global dt (identical on all ranks); raises StepCollapse below numerics.dt_min. `moved` (m): d above;
    `limits`: the effects' time-step limits (see `candidate`)."""
    dt, gid, k = candidate(p, rates, numerics, h_max, skin, moved, limits)
    dt_g = domain.min(dt)
    if dt_g < numerics["dt_min"]:
        who = domain.max(float(gid) if dt == dt_g else -1.0)
        why = domain.max(float(k) if dt == dt_g else -1.0)
        names = LIMITS + tuple(name for name, _ in limits)
        raise StepCollapse(f"step {step}: time step {dt_g:.3e} s < numerics.dt_min = {numerics['dt_min']:.3e} s, "
                           f"limited by the {names[int(why)]} of particle gid {int(who)}")
    return dt_g
