"""Time integrators (SPEC section 5). Both end with the committed Sirono update and plastic limiting.

predictor_corrector (explicit midpoint, 2 rate evaluations per step):
    k1 = f(y_n);  y* = y_n + dt/2 k1;  k2 = f(y*);  y_{n+1} = y_n + dt k2
leapfrog (drift-kick-drift, 1 rate evaluation per step; dt from the previous evaluation):
    x* = x_n + dt/2 v_n;  k = f(x*, v_n, rho_n, S_n);  v, rho, S += dt k;  x_{n+1} = x* + dt/2 (v_{n+1} + xsph)
"""
from __future__ import annotations


def _saved(q, names):
    return {k: q.arrays[k][: q.n_local].copy() for k in names}


def _rate_of(k, name):
    return {"x": k.dxdt, "v": k.dvdt, "rho": k.drho, "S": k.dS}[name]


def predictor_corrector(sim) -> float:
    q = sim.halo()
    k1 = sim.evaluate(q)
    dt = sim.time_step(q, k1)
    names = sim.pl.integrated
    y0 = _saved(q, names)
    n = q.n_local
    for f in names:
        q.arrays[f][:n] = y0[f] + 0.5 * dt * _rate_of(k1, f)
    sim.refresh(q, names)
    k2 = sim.evaluate(q)
    for f in names:
        q.arrays[f][:n] = y0[f] + dt * _rate_of(k2, f)
    sim.commit(q, k2)
    return dt


def leapfrog(sim) -> float:
    q = sim.halo()
    n = q.n_local
    if sim.dt_next is None:  # first step: one extra evaluation to know the time step
        sim.dt_next = sim.time_step(q, sim.evaluate(q))
    dt = sim.dt_next
    v0 = q.v[:n].copy()
    q.x[:n] += 0.5 * dt * v0
    sim.refresh(q, ("x",))
    k = sim.evaluate(q)
    q.v[:n] += dt * k.dvdt
    q.rho[:n] += dt * k.drho
    if k.dS is not None:
        q.S[:n] += dt * k.dS
    q.x[:n] += 0.5 * dt * (k.dxdt - v0 + q.v[:n])
    sim.dt_next = sim.time_step(q, k)
    sim.commit(q, k)
    return dt


INTEGRATORS = {"predictor_corrector": predictor_corrector, "leapfrog": leapfrog}
