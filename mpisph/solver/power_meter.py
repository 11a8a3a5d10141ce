"""The pair loop's power meter: what the energy ledger (`mpisph.diagnostics.energy_ledger`) integrates, compiled
into the loops only when a scene asks for the ledger (`[diagnostics] energy_ledger = true`; `Options.ledger`).

Per owned row i of an evaluation, into the array `ledger_power` (rows, sinks, channels), in W (W/m in 2D):
- channel "forces": the power of everything that accelerates it, m_i a_i . v_i (a_i the row's dv/dt as the
  integrator takes it: pair terms, wall images, finishing terms such as gravity);
- "bulk": the work rate of the pressure on its material, V_i p_i (d rho_i/dt) / rho_i (J/s; V = m/rho, p
  compression positive): what the volume change stores or dissipates;
- "shear": the work rate of the deviatoric stress, V_i S_i : G_i (G_i = dv/dx, the velocity gradient the stress
  rate takes, corrections applied; S the stage deviator the momentum terms read);
- one channel per momentum pair term: "pressure" (the core's, where no effect absorbs it), each effect's
  `pair` term by the effect's name, and the interface term (`<effect>.interface`). A pair term's power on row i
  is m_i (change of i's acceleration sum) . v_i, measured around the term, and likewise on its partner j.
A pair's terms act on both its rows with opposite signs, so a channel's total over the rows is the pair forces'
power m_i F_ij . (v_i - v_j). For the stress channels this is minus the work rate on the material: the momentum
form (sigma_i + sigma_j)/(rho_i rho_j) is the energy conjugate of the volume-form continuity and velocity gradient
(`mpisph.solver.pair_loop`), so pressure + solid_stress + bulk + shear sums to round-off where nothing breaks that
pairing; what does (a correction of the gradient alone, a contact gate that lets a pair compress without a
force) shows up in that sum. The meter reads the sums before and after each term and changes none of them, and the
loop is the same code with and without it (the metered terms are chosen when the loop is composed; the three
row channels are numpy after the loop, `finish`): the run's bits are those of the run without the ledger.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..effects import M, P, V
from ..effects.compose import _ident, stable, term


def channels(core_pressure: bool, pair_effects: list, interface_effects: list) -> tuple:
    """The channel names, in the order of the `ledger_power` columns (module docstring)."""
    out = ["forces", "bulk", "shear"]
    if core_pressure:
        out.append("pressure")
    out += list(pair_effects)
    out += [f"{n}.interface" for n in interface_effects]
    return tuple(out)


@njit(inline="always")
def dots(Ai, sk, Aj, v, i, j, dim):
    """(Ai[sk] . v_i, Aj . v_j): the two rows' acceleration sums against their velocities (m^2/s^3)."""
    pi = 0.0
    pj = 0.0
    for a in range(dim):
        pi += Ai[sk, a] * v[i, a]
        pj += Aj[a] * v[j, a]
    return pi, pj


@njit(inline="always")
def add(pw, Ai, sk, Aj, v, m, i, j, ch, p0i, p0j, dim):
    """Add to channel `ch` of rows i (sink sk) and j (sink 0) the power of what a term added to their sums since
    `dots` gave (p0i, p0j): m (A_after - A_before) . v (W)."""
    p1i, p1j = dots(Ai, sk, Aj, v, i, j, dim)
    pw[i, sk, ch] += m[i] * (p1i - p0i)
    pw[j, 0, ch] += m[j] * (p1j - p0j)


stable(dots, "power_meter.dots")
stable(add, "power_meter.add")


def metered_pair(f, ch: int, b):
    """The pair term `f` with its power metered on channel `ch` (module docstring)."""
    DIM, LP = b.dim, b.at["ledger_power"]

    @term
    def h(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sci, sc, accsi, accs):
        v, m = st[V], st[M]
        aj = accs[j, 0]
        p0i, p0j = dots(accsi, sk, aj, v, i, j, DIM)
        f(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sci, sc, accsi, accs)
        add(st[LP], accsi, sk, aj, v, m, i, j, ch, p0i, p0j, DIM)
    return stable(h, f"power_meter.pair:{ch}:d{DIM}:lp{LP}({_ident(f)})")


def core_pressure_term(b):
    """The core's pressure force, -m_j (p_i + p_j)/(rho_i rho_j) grad W_ij on i and its opposite on j, as a pair
    term (the same operations as the loop's own, `mpisph.solver.pair_loop`), so that the meter can wrap it."""
    DIM = b.dim

    @term
    def pressure_pair(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sci, sc, accsi, accs):
        pres, m = st[P], st[M]
        s = (pres[i] + pres[j]) * inv_rr
        si, sj = m[j] * s, m[i] * s
        for a in range(DIM):
            accsi[sk, a] -= si * gw[a]
            accs[j, 0, a] += sj * gw[a]
    return stable(pressure_pair, f"power_meter.pressure_pair:d{DIM}")


def metered_interface(f, ch: int, b):
    """The interface pair term `f` (its sink is 0) with its power metered on channel `ch`."""
    DIM, LP = b.dim, b.at["ledger_power"]

    @term
    def h(i, j, r, hij, dx, st, accsi, accs):
        v, m = st[V], st[M]
        aj = accs[j, 0]
        p0i, p0j = dots(accsi, 0, aj, v, i, j, DIM)
        f(i, j, r, hij, dx, st, accsi, accs)
        add(st[LP], accsi, 0, aj, v, m, i, j, ch, p0i, p0j, DIM)
    return stable(h, f"power_meter.interface:{ch}:d{DIM}:lp{LP}({_ident(f)})")


def finish(pw, n, m, v, dvdt, vol, p, drho, rho, G, Slim, wall_an):
    """After the pair loop, on the owned rows 0..n-1 of `pw` (rows, sinks, channels): the sinks of the walls in
    contact (wall_an > 0) joined to sink 0 as the loop joins their sums, then the channels "forces" m a . v,
    "bulk" V p (d rho/dt)/rho and "shear" V S : G (G the rows' corrected velocity gradients, sink 0 of the loop's
    sums; Slim None without solid stress). numpy row by row: the same bits on any decomposition."""
    if wall_an is not None and pw.shape[1] > 1:
        for k in range(wall_an.shape[1]):
            on = wall_an[:n, k] > 0.0
            pw[:n, 0][on] += pw[:n, 1 + k][on]
    own = pw[:n, 0]
    own[:, 0] = m[:n] * np.einsum("ia,ia->i", dvdt, v[:n])
    own[:, 1] = vol[:n] * p[:n] * (drho / rho[:n])
    own[:, 2] = vol[:n] * np.einsum("iab,iab->i", Slim[:n], G[:n]) if Slim is not None else 0.0
