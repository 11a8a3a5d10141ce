"""Time integrators (docs/PHYSICS.md: time step). Both end with the committed Sirono update and plastic limiting.

predictor_corrector (explicit midpoint, 2 rate evaluations per step):
    k1 = f(y_n);  y* = y_n + dt/2 k1;  k2 = f(y*);  y_{n+1} = y_n + dt k2

leapfrog (drift-kick-drift, 1 full rate evaluation and 1 strain-rate pass per step):
    x* = x_n + dt/2 v_n;  a = f_v(x*, v_n, rho, S);  v_{n+1} = v_n + dt a;
    (rho, S) += dt f_(rho,S)(x*, v_{n+1});  x_{n+1} = x* + dt/2 (v_{n+1} + xsph)
  x and v form the usual Verlet pair. rho and S are staggered against v (the Yee / symplectic-Euler pairing):
  they are advanced with the strain rate of the *new* velocity, which keeps elastic oscillations neutrally
  stable (advancing them with the old velocity, as the acceleration is, is forward Euler for the wave: it
  grows every mode by sqrt(1 + (omega dt)^2) per step). In this reading rho and S after a step belong to
  t_{n+1} + dt/2; the first step starts them there with a half step from the initial rates. The strain pass
  reuses the neighbour lists of x*; it does not repeat the EOS, the momentum sum or the neighbour search.
  The time step comes from the previous evaluation. An effect's integrated fields (`Effect.rates`) are advanced
  with their rates at x*, as v is.

Both finish a step of every rigid body with an exact rigid motion (`mpisph.solver.rigid.rigidify`).
"""
from __future__ import annotations

import math
import time

import numpy as np
from numba import njit

from .rigid import rigidify


def _rate_of(k, name):
    """The rate of integrated field `name` in the evaluation `k`: the core's, else an effect's (`k.extra`)."""
    core = {"x": k.dxdt, "v": k.dvdt, "rho": k.drho, "S": k.dS}
    return core[name] if name in core else k.extra[name]


def _rate_rows(k, names, n):
    """The rates of the named fields as (n, w) views (as `Particles.float_row_views`)."""
    out = []
    for f in names:
        r = _rate_of(k, f)
        out.append(r.reshape(n, math.prod(r.shape[1:])))
    return tuple(out)


@njit(cache=True)
def _axpy_rows(outs, ys, ks, a):
    """outs[f][r] = ys[f][r] + a ks[f][r] for the rows of ys, field by field (the bits of numpy's `y + a * k`)."""
    for f in range(len(ys)):
        out, y, k = outs[f], ys[f], ks[f]
        for r in range(y.shape[0]):
            for c in range(y.shape[1]):
                out[r, c] = y[r, c] + a * k[r, c]


def predictor_corrector(sim) -> float:
    q = sim.halo()
    k1 = sim.evaluate(q)
    dt = sim.time_step(q, k1)
    names = tuple(sim.pl.integrated)
    n = q.n_local
    rows = q.float_row_views(names)  # x, v, rho, S and the effects' integrated fields: float64
    y0 = tuple(r[:n].copy() for r in rows)
    _axpy_rows(rows, y0, _rate_rows(k1, names, n), 0.5 * dt)
    k2 = sim.evaluate(q)  # it sends the ghosts their predicted x, v and prepared values
    _axpy_rows(rows, y0, _rate_rows(k2, names, n), dt)
    if sim.pl.rigid_bodies:
        rigidify(q, y0[names.index("x")], sim.domain, sim.pl.rigid_bodies)
    sim.commit(q, k2)
    return dt


def leapfrog(sim) -> float:
    q = sim.halo()
    n = q.n_local
    solid = "S" in sim.pl.integrated
    if sim.dt_next is None:  # first step: one extra evaluation for the time step and the staggered start
        k0 = sim.evaluate(q)
        sim.dt_next = sim.time_step(q, k0)
        q.rho[:n] += 0.5 * sim.dt_next * k0.drho
        if solid:
            q.S[:n] += 0.5 * sim.dt_next * k0.dS
    dt = sim.dt_next
    v0 = q.v[:n].copy()
    x0 = q.x[:n].copy()
    q.x[:n] += 0.5 * dt * v0
    k = sim.evaluate(q)  # it sends the ghosts x* and the values prepared from rho and S
    q.v[:n] += dt * k.dvdt
    for f, rate in k.extra.items():  # the effects' integrated fields: with their rates at x*
        q.arrays[f][:n] += dt * rate
    sim.refresh(q, ("v",))
    t0 = time.perf_counter()
    drho, dS = sim.solver.strain_rates(q)
    sim.timings["rates"] += time.perf_counter() - t0
    q.rho[:n] += dt * drho
    if solid:
        q.S[:n] += dt * dS
    q.x[:n] += 0.5 * dt * (k.dxdt - v0 + q.v[:n])
    if sim.pl.rigid_bodies:
        rigidify(q, x0, sim.domain, sim.pl.rigid_bodies)
    sim.dt_next = sim.time_step(q, k)
    sim.commit(q, k)
    return dt


INTEGRATORS = {"predictor_corrector": predictor_corrector, "leapfrog": leapfrog}
