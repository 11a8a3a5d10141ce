"""The pair loop's power meter: what the energy ledger (`mpisph.diagnostics.energy_ledger`) integrates, compiled
into the loops only when a scene asks for the ledger (`[diagnostics] energy_ledger = true`; `Options.ledger`).

Per owned row i of an evaluation, in W (W/m in 2D):
- channel "forces": the power of everything that accelerates it, m_i a_i . v_i (a_i the row's dv/dt as the
  integrator takes it: pair terms, wall images, finishing terms such as gravity);
- "bulk": the work rate of the pressure on its material, V_i p_i (d rho_i/dt) / rho_i (J/s; V = m/rho, p
  compression positive): what the volume change stores or dissipates;
- "shear": the work rate of the deviatoric stress, V_i S_i : G_i (G_i = dv/dx, the velocity gradient the stress
  rate takes, corrections applied; S the stage deviator the momentum terms read);
- one channel per momentum pair term: "pressure" (the core's, where no effect absorbs it), each effect's
  `pair` term by the effect's name, and the interface term (`<effect>.interface`). What a term adds to row i's
  acceleration sum is added to that channel's acceleration a_c,i (the array `ledger_acc`, rows x sinks x channels
  x d: minus the sum before the term, plus the sum after it), and likewise on its partner j; its power is
  m_i a_c,i . v_i with the velocities of the evaluation (the predictor-corrector's), or with others (the
  leapfrog's, `mpisph.diagnostics.energy_ledger`).
A pair's terms act on both its rows with opposite signs, so a channel's total over the rows is the pair forces'
power m_i F_ij . (v_i - v_j). For the stress channels this is minus the work rate on the material: the momentum
form (sigma_i + sigma_j)/(rho_i rho_j) is the energy conjugate of the volume-form continuity and velocity gradient
(`mpisph.solver.pair_loop`), so pressure + solid_stress + bulk + shear sums to round-off where nothing breaks that
pairing; what does (a correction of the gradient alone, no-slip wall images, a contact gate that lets a pair
compress without a force) shows up in that sum. The meter reads the sums before and after each term and changes none of them, and the
loop is the same code with and without it (the metered terms are chosen when the loop is composed; the three
row channels are numpy after the loop, `finish`): the run's bits are those of the run without the ledger.

The same wrapping serves the Coulomb friction at a wall under the contact effect (`wall_pushed`): what the image
pairs of each wall add to a particle's acceleration, the wall's push, whose normal part the friction reads.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..effects import M, P, V, WALL_OF
from ..effects.compose import _ident, stable, term


def channels(core_pressure: bool, pair_effects: list, interface_effects: list) -> tuple:
    """The channel names, in the order of the power columns and of `ledger_acc` (module docstring)."""
    out = ["forces", "bulk", "shear"]
    if core_pressure:
        out.append("pressure")
    out += list(pair_effects)
    out += [f"{n}.interface" for n in interface_effects]
    return tuple(out)


@njit(inline="always")
def _tally(la, i, sk, j, ch, accsi, accs, sign, dim):
    """la[i, sk, ch] += sign * (row i's sums in sink sk), la[j, 0, ch] += sign * (row j's sums in sink 0): sign -1
    before a metered term, +1 after it (-x is exact, so the tally is what the term added)."""
    for a in range(dim):
        la[i, sk, ch, a] += sign * accsi[sk, a]
        la[j, 0, ch, a] += sign * accs[j, 0, a]


stable(_tally, "power_meter.tally")


def metered_pair(f, ch: int, b):
    """The pair term `f` with what it adds to both rows' accelerations also added to channel `ch` of
    `ledger_acc` (module docstring): minus the sums before the term, plus the sums after it."""
    DIM, LA = b.dim, b.at["ledger_acc"]

    @term
    def h(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sci, sc, accsi, accs):
        _tally(st[LA], i, sk, j, ch, accsi, accs, -1.0, DIM)
        f(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sci, sc, accsi, accs)
        _tally(st[LA], i, sk, j, ch, accsi, accs, 1.0, DIM)
    return stable(h, f"power_meter.pair:{ch}:d{DIM}:la{LA}({_ident(f)})")


def wall_pushed(f, b):
    """The pair term `f` with what it adds to row i's acceleration from the image of wall k (j an image: wall_of[j]
    = k; i, the lower id, is the particle) also added to `wall_acc`[i, k] (m/s^2): the wall's push on the particle,
    whose normal part the Coulomb friction at the wall reads (`mpisph.solver.walls.Walls.apply_friction`)."""
    DIM, WA = b.dim, b.at["wall_acc"]

    @term
    def h(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sci, sc, accsi, accs):
        wk = st[WALL_OF][j]
        if wk < 0:
            f(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sci, sc, accsi, accs)
            return
        wa = st[WA]
        for a in range(DIM):
            wa[i, wk, a] -= accsi[sk, a]
        f(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sci, sc, accsi, accs)
        for a in range(DIM):
            wa[i, wk, a] += accsi[sk, a]
    return stable(h, f"power_meter.wall_pushed:d{DIM}:wa{WA}({_ident(f)})")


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
    """The interface pair term `f` (its sink is 0), metered on channel `ch` as `metered_pair` meters a pair term."""
    DIM, LA = b.dim, b.at["ledger_acc"]

    @term
    def h(i, j, r, hij, dx, st, accsi, accs):
        _tally(st[LA], i, 0, j, ch, accsi, accs, -1.0, DIM)
        f(i, j, r, hij, dx, st, accsi, accs)
        _tally(st[LA], i, 0, j, ch, accsi, accs, 1.0, DIM)
    return stable(h, f"power_meter.interface:{ch}:d{DIM}:la{LA}({_ident(f)})")


def finish(la, n, m, v, dvdt, vol, p, drho, rho, G, Slim, wall_an):
    """After the pair loop, on the owned rows 0..n-1 of `la` (rows, sinks, channels, d): the sinks of the walls in
    contact (wall_an > 0) joined to sink 0 as the loop joins their sums. Returns (power, acc): acc the channels'
    accelerations (n, channels, d; m/s^2), power (n, channels; W) their power m a_c . v with the rows' velocities
    v, and the channels "forces" m a . v, "bulk" and "shear" (`material`). numpy row by row: the same bits on any
    decomposition."""
    if wall_an is not None and la.shape[1] > 1:
        for k in range(wall_an.shape[1]):
            on = wall_an[:n, k] > 0.0
            la[:n, 0][on] += la[:n, 1 + k][on]
    acc = la[:n, 0]
    power = m[:n, None] * np.einsum("ica,ia->ic", acc, v[:n])
    power[:, 0] = m[:n] * np.einsum("ia,ia->i", dvdt, v[:n])
    power[:, 1], power[:, 2] = material(n, vol, p, drho, rho, G, Slim)
    return power, acc


def material(n, vol, p, drho, rho, G, Slim):
    """The work rates on the material of rows 0..n-1 (W): bulk V p (d rho/dt)/rho and shear V S : G (G the rows'
    corrected velocity gradients, sink 0 of the loop's sums; Slim None without solid stress: 0)."""
    bulk = vol[:n] * p[:n] * (drho[:n] / rho[:n])
    shear = vol[:n] * np.einsum("iab,iab->i", Slim[:n], G[:n]) if Slim is not None else np.zeros(n)
    return bulk, shear
