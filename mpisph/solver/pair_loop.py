"""The pair loop: one skeleton of solid SPH whose terms come from the scene's effects (`mpisph.effects`).

Core terms (always present; docs/PHYSICS.md: Solid SPH, seed eq. 1-3):
  continuity   d rho_i/dt = rho_i sum_j V_j v_ij . C_i grad W_ij                                   (seed eq. 1)
  momentum     dv_i/dt = -sum_j m_j (p_i + p_j)/(rho_i rho_j) grad W_ij + (the effects' pair terms)   (seed eq. 2)
               (solid stress takes the pressure into its own term, (sigma_i + sigma_j)/(rho_i rho_j) . grad W_ij
               with sigma = S - p I, one accumulation per pair instead of two: `Effect.absorbs_pressure`)
  dx_i/dt = v_i (+ the effects' finishing terms)
with V_j = m_j / rho_j, v_ij = v_i - v_j and grad W_ij = grad_i W(|x_i - x_j|, h_ij), h_ij = (h_i + h_j)/2.
Everything else (stress, viscosity, artificial stress, XSPH, gravity, the tensorial correction, porosity in the
EOS) is an effect's term, composed in registry order; an effect that is off is not compiled in.

Three compiled loops per frozen `Options` (`make_loops`, cached in memory and by numba on disk):
All three are compiled without numba's reference counting (they allocate nothing; see `work_arrays`).
- `prepare(n_own, st)`: the owned rows: p (Pa) and c (m/s) from the EOS, 1/rho and V = m/rho, then the
  effects' `prepare` terms (stage deviator, von Mises, artificial stress tensor); the ghosts get theirs from
  their owners (`mpisph.solver.local_solver`);
- `rates(n_own, st, ...)`: the owned rows' rates, each pair once;
- `strain_rates(n_own, st, ...)`: continuity and the velocity-gradient terms alone (leapfrog's second half).

Each pair once (`mpisph.solver.neighbours.half_lists`): the rows (owned and halo ghosts) take turns in ascending global
id, and at its turn a row meets its partners of higher id. A pair's terms are computed once, in that canonical
orientation (i the lower id, dx = x_i - x_j, dv = v_i - v_j, grad W_ij = f dx), and added to both particles'
sums: the momentum terms with opposite signs and the partner's mass (i gets m_j F, j gets -m_i F), the continuity
and velocity-gradient terms with the same sign and the partner's volume (v_ji (x) grad_j W_ji = v_ij (x) grad_i
W_ij). Every row has its own sums in the work arrays (`work_arrays`), zeroed at the start of a call; after the
pairs the owned rows are finished (wall contact, corrections, the effects' finishing terms). An owned particle's
sums receive their terms in one order, its partners' ascending ids, whatever the decomposition, and the terms
themselves are computed from the same bits in the same orientation: the results are the same on any rank count.
A ghost's own sums are discarded, and a wall image is a partner only (its sums are written, never read).

Decision (against the sigma_i/rho_i^2 + sigma_j/rho_j^2 form): the momentum pair terms use
(sigma_i + sigma_j)/(rho_i rho_j) (Libersky & Petschek 1991), the energy conjugate of the seed's volume-form
continuity and of the velocity gradient -sum_j V_j v_ij (x) grad W: the work of the stresses equals the change of
the elastic energy pair by pair. The sigma/rho^2 form differs at density contrasts by the density ratio: a rigid
disc of 3000 kg/m^3 on a 1000 kg/m^3 elastic block gained 20x its energy and sank through the block; with this
form the energy is kept to 1e-3 (tests/solver). Both forms are antisymmetric and agree for equal densities.

Non-adhesive walls (`n_walls` > 0): the momentum terms of the mirror rows of wall k (wall_of[j] = k), and their
continuity and velocity-gradient terms where the pair recedes (v_ij . r_ij >= 0), go to sink 1 + k instead of
sink 0 (an approaching mirror always compresses: that is how contact starts from p = 0). After the neighbour
loop the wall's push on particle i is its normal acceleration a_n = n_k . acc_k (n_k the wall normal into the
body, wall_tab[k] = (axis, sign, adhesive, alpha)). A wall that pushes (a_n > 0) is in contact: its sink joins
the particle's sums. A wall that would pull is not: its sink is dropped, so a rigid target never holds the body
in tension. wall_an[i, k] = a_n (0 when not in contact) feeds friction and the strain pass. Adhesive walls keep
every mirror term in sink 0.

Interface pair term (an effect's `interface_pair`, the surface attraction of `mpisph.effects.contact`): with a
gate, a momentum term of every pair within the support in `rates`, added whatever the gate decides.

Pair gate (an effect's `pair_gate`, the contact between bodies, `mpisph.effects.contact`): for every pair within
the support it says whether the pair counts in full (2), with its continuity and velocity-gradient terms only
(1), or not at all (0), in `rates` and in `strain_rates` alike. With a gate the walls' sinks above are off: the
gate decides for the mirror rows too, pair by pair.

Power meter (`Options.ledger`, the energy ledger's `[diagnostics] energy_ledger`): each momentum term (the core
pressure as a pair term of its own, each effect's pair term, the interface term) is wrapped when the loop is
composed so that what it adds to both rows' accelerations also goes to a channel of `ledger_acc`
(`mpisph.solver.power_meter`); the
loop's own code does not change, and neither do the run's bits.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..effects import (IRHO, MAT, P, RHO, SEQ, TABLE, UP_IDX, UP_OFF, VOL, WALL_OF, WALL_TAB, Build, C, H, M, V, X,
                       by_name)
from ..effects.compose import compose, stable, term
from . import power_meter
from .loop_compiler import NoAliasCompiler
from ..physics.kernels import SUPPORT, dw_dr, dw_shape, norm, w, w_shape
from ..physics.eos import p_wave_speed, pressure

#: LLVM flags for the pair loop: fused multiply-add and reciprocal multiplication only (no NaN/inf
#: assumptions: Sigma is +inf at phi2 and non-finite values must stay detectable). The code is the same on
#: every rank, so results stay rank-count independent.
FAST = {"contract", "arcp"}


@dataclass(frozen=True)
class Options:
    """Compile-time switches of the right-hand side (hashable: loops are cached per value).

    `effects` holds (name, options) of the enabled effects in registry order; `at`, `sc` and `par` where their
    arrays, scratch slots and parameters sit (see `mpisph.effects`)."""

    dim: int = 3
    kernel: int = 0
    boundary: bool = False  # some particles are fixed boundary particles
    n_walls: int = 0  # > 0: a wall is non-adhesive or has a contact alpha; the loops read wall_of/wall_tab
    effects: tuple = ()
    at: tuple = ()
    sc: tuple = ()
    par: tuple = ()
    n_scratch: int = 0
    ledger: bool = False  # meter the power of each momentum term (`mpisph.solver.power_meter`)
    wall_push: bool = False  # sum each wall's push from its image pairs (the contact's Coulomb friction at walls)

    def on(self, name: str) -> bool:
        return any(n == name for n, _ in self.effects)

    def get(self, name: str):
        """The options tuple of effect `name`, or () when it is off."""
        for n, o in self.effects:
            if n == name:
                return o
        return ()

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n for n, _ in self.effects)


def _build(opts: Options, eos_state) -> Build:
    return Build(opts.dim, opts.kernel, dict(opts.effects), dict(opts.at), dict(opts.sc), dict(opts.par),
                 opts.n_scratch, eos_state)


@term
def _no_eos_state(i, st):
    return 0.0, 0.0


stable(_no_eos_state, "core.no_eos_state")


@term
def _all_terms(i, j, vr, dx, r2, st):
    return 2


stable(_all_terms, "core.all_terms")


@term
def _no_interface_pair(i, j, r, hij, dx, st, accsi, accs):
    return


stable(_no_interface_pair, "core.no_interface_pair")


@dataclass(frozen=True)
class Loops:
    prepare: object
    before: tuple  # (stage name, njit (n_own, st), halo fields) of the effects' stages before the pair loop
    rates: object
    strain_rates: object
    n_sinks: int  # sinks per row of the work arrays (`work_arrays`)
    channels: tuple = ()  # with the ledger: the names of the power meter's channels (`mpisph.solver.power_meter`)


@functools.lru_cache(maxsize=None)
def make_loops(opts: Options) -> Loops:
    """Compile the loops for `opts` (see the module docstring)."""
    effs = [(by_name(n), o) for n, o in opts.effects]
    eos = [e.eos_state(_build(opts, None)) for e, _ in effs]
    eos = [f for f in eos if f is not None]
    if len(eos) > 1:
        raise ValueError("two effects provide the EOS state")
    b = _build(opts, eos[0] if eos else _no_eos_state)
    EOS = b.eos_state
    PREP, ROW, KPAIR, CORR, KCORR, KFIN, FIN = (
        compose(k, [t for t in (getattr(e, k)(b) for e, _ in effs) if t is not None]) for k in
        ("prepare", "row", "kinematic_pair", "correct", "kinematic_correct", "kinematic_finish", "finish"))
    pairs = [(e.name, t) for e, t in ((e, e.pair(b)) for e, _ in effs) if t is not None]  # (effect, its pair term)
    PAIR = compose("pair", [t for _, t in pairs])
    gates = [g for g in (e.pair_gate(b) for e, _ in effs) if g is not None]
    if len(gates) > 1:
        raise ValueError("two effects provide the pair gate")
    GATED = bool(gates)
    GATE = gates[0] if gates else _all_terms
    inters = [(e.name, t) for e, t in ((e, e.interface_pair(b)) for e, _ in effs) if t is not None]
    if len(inters) > 1:
        raise ValueError("two effects provide the interface pair term")
    INTER = bool(inters)
    INTER_TERM = inters[0][1] if inters else _no_interface_pair
    PRESSURE = not any(e.absorbs_pressure for e, _ in effs)  # the core pressure force, unless an effect's has it
    channels = ()
    if opts.ledger:  # every momentum term metered on a channel of its own, chosen here: the loop is the same code
        channels = power_meter.channels(PRESSURE, [n for n, _ in pairs], [n for n, _ in inters])
        core = [("pressure", power_meter.core_pressure_term(b))] if PRESSURE else []
        PAIR = compose("pair", [power_meter.metered_pair(t, channels.index(n), b) for n, t in core + pairs])
        PRESSURE = False  # now a metered pair term
        if INTER:
            INTER_TERM = power_meter.metered_interface(INTER_TERM, len(channels) - 1, b)
    if opts.wall_push:  # what the image pairs of each wall add to a row's acceleration (`power_meter.wall_pushed`)
        PAIR = power_meter.wall_pushed(PAIR, b)
    before = []
    for e, o in effs:
        f = e.before_pairs(b)
        if f is not None:
            stage = e.stages(o)[0]
            before.append((stage, f, tuple(e.halo_for(o).get(stage, ()))))
    DIM = opts.dim
    KIND = opts.kernel
    NW = opts.n_walls
    WALLS = NW > 0
    SINKS = WALLS and not GATED  # the walls' own one-sided rule (a gate decides pair by pair instead)
    NS = NW + 1 if SINKS else 1
    BOUND = opts.boundary
    NEEDS_W = any(e.needs_w for e, _ in effs)  # W(r, h_ij) once per pair for every effect that reads it

    NSC = max(opts.n_scratch, 1)

    @njit(inline="always")
    def load_row(i, Gs, accs, drs, sc, Gi, Ai, Di, Si):
        """Row i's sums and scratch into the turn's own buffers."""
        for w_ in range(NS):
            Di[w_] = drs[i, w_]
            for a in range(DIM):
                Ai[w_, a] = accs[i, w_, a]
                for b_ in range(DIM):
                    Gi[w_, a, b_] = Gs[i, w_, a, b_]
        for s_ in range(NSC):
            Si[s_] = sc[i, s_]

    @njit(inline="always")
    def store_row(i, Gs, accs, drs, sc, Gi, Ai, Di, Si):
        """The turn's buffers back into row i."""
        for w_ in range(NS):
            drs[i, w_] = Di[w_]
            for a in range(DIM):
                accs[i, w_, a] = Ai[w_, a]
                for b_ in range(DIM):
                    Gs[i, w_, a, b_] = Gi[w_, a, b_]
        for s_ in range(NSC):
            sc[i, s_] = Si[s_]

    stable(load_row, f"core.load_row|d{DIM}|s{NS}|c{NSC}")  # a captured dispatcher needs a stable cache id
    stable(store_row, f"core.store_row|d{DIM}|s{NS}|c{NSC}")

    @njit(cache=True, _nrt=False, pipeline_class=NoAliasCompiler)
    def prepare(n_own, st):
        """Per-row stage quantities of rows 0..n_own-1: p (Pa), c (m/s), 1/rho, V; then the effects' prepare terms."""
        rho, m, table, mat = st[RHO], st[M], st[TABLE], st[MAT]
        pres, c, irho, vol = st[P], st[C], st[IRHO], st[VOL]
        for i in range(n_own):
            row = table[mat[i]]
            rho0p_i, k_i = EOS(i, st)
            pres[i] = pressure(rho[i], rho0p_i, k_i, row)
            c[i] = p_wave_speed(rho[i], k_i, row, DIM, False)
            irho[i] = 1.0 / rho[i]
            vol[i] = m[i] * irho[i]
            PREP(i, st)

    @njit(cache=True, fastmath=FAST, _nrt=False, pipeline_class=NoAliasCompiler)
    def rates(n_own, st, boundary, dxdt, dvdt, drho, dS, mu_max, wall_an, counters, work):
        """Fill dxdt (m/s), dvdt (m/s^2), drho (kg/m^3/s), dS (Pa/s), mu_max (m/s), wall_an (m/s^2) of owned rows."""
        x, v, m, h, rho, pres = st[X], st[V], st[M], st[H], st[RHO], st[P]
        irho, vol, seq, up_off, up_idx = st[IRHO], st[VOL], st[SEQ], st[UP_OFF], st[UP_IDX]
        wall_of, wall_tab = st[WALL_OF], st[WALL_TAB]
        Gs, accs, drs, gw, dv, dx, sc, Gi, Ai, Di, Si = work
        out = (dxdt, dvdt, mu_max)
        kout = (drho, dS)
        for i in range(Gs.shape[0]):  # every row's sums and scratch (a wall image's are written, never read)
            for w_ in range(NS):
                drs[i, w_] = 0.0
                for a in range(DIM):
                    accs[i, w_, a] = 0.0
                    for b_ in range(DIM):
                        Gs[i, w_, a, b_] = 0.0
            ROW(i, st, sc[i], counters)
        for t in range(seq.shape[0]):  # each pair once, at the turn of its lower id (neighbours.half_lists)
            i = seq[t]
            hi = h[i]
            inv_hi = 1.0 / hi
            norm_i = norm(hi, DIM, KIND)
            fac_i = norm_i * inv_hi  # dW/dr = fac * dw_shape(q) and W = norm * w_shape(q) for pairs of equal h
            vol_i = vol[i]
            m_i = m[i]
            load_row(i, Gs, accs, drs, sc, Gi, Ai, Di, Si)  # i's sums into buffers of their own for its turn
            for k in range(up_off[t], up_off[t + 1]):
                j = up_idx[k]
                r2 = 0.0
                for a in range(DIM):
                    dx[a] = x[i, a] - x[j, a]
                    r2 += dx[a] * dx[a]
                r = math.sqrt(r2)
                hij = 0.5 * (hi + h[j])
                if r == 0.0 or r >= SUPPORT * hij:  # lists may be padded beyond the support
                    continue
                vr = 0.0
                for a in range(DIM):
                    dv[a] = v[i, a] - v[j, a]
                    vr += dv[a] * dx[a]
                sk = 0  # sink of i's momentum terms: 0 the particle's sums, 1 + k wall k's mirror terms
                ck = 0  # sink of i's continuity and velocity-gradient terms (j's are sink 0: a wall image's unread)
                g = 2
                if GATED:
                    g = GATE(i, j, vr, dx, r2, st)
                    if INTER:
                        INTER_TERM(i, j, r, hij, dx, st, Ai, accs)
                    if g == 0:
                        continue
                if SINKS:
                    wk = wall_of[j]
                    if wk >= 0 and wall_tab[wk, 2] == 0.0:
                        sk = 1 + wk
                        if vr >= 0.0:
                            ck = sk
                wr = 0.0
                if h[j] == hi:
                    q = r * inv_hi
                    f = fac_i * dw_shape(q, KIND) / r
                    if NEEDS_W:
                        wr = norm_i * w_shape(q, KIND)
                else:
                    f = dw_dr(r, hij, DIM, KIND) / r
                    if NEEDS_W:
                        wr = w(r, hij, DIM, KIND)
                for a in range(DIM):
                    gw[a] = f * dx[a]
                vol_j = vol[j]
                fvr = f * vr
                Di[ck] += vol_j * fvr
                drs[j, 0] += vol_i * fvr
                KPAIR(i, j, ck, vol_i, vol_j, dv, gw, st, Si, sc, Gi, Gs)
                if GATED and g == 1:
                    continue  # an open contact pair that approaches: its kinematic terms only
                inv_rr = irho[i] * irho[j]  # symmetric in i, j: pair terms stay antisymmetric to the bit
                if PRESSURE:
                    s = (pres[i] + pres[j]) * inv_rr
                    si, sj = m[j] * s, m_i * s
                    for a in range(DIM):
                        Ai[sk, a] -= si * gw[a]
                        accs[j, 0, a] += sj * gw[a]
                PAIR(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, Si, sc, Ai, accs)
            store_row(i, Gs, accs, drs, sc, Gi, Ai, Di, Si)
        for i in range(n_own):
            A, G, D = accs[i], Gs[i], drs[i]
            if SINKS:
                for w_ in range(NW):
                    an = A[1 + w_, int(wall_tab[w_, 0])] * wall_tab[w_, 1]
                    if an > 0.0:  # the wall pushes: in contact
                        wall_an[i, w_] = an
                        D[0] += D[1 + w_]
                        for a in range(DIM):
                            A[0, a] += A[1 + w_, a]
                            for b_ in range(DIM):
                                G[0, a, b_] += G[1 + w_, a, b_]
                    else:
                        wall_an[i, w_] = 0.0
            elif WALLS:
                for w_ in range(NW):
                    wall_an[i, w_] = 0.0
            sci = sc[i]
            CORR(i, st, sci, G, D, counters)  # corrections of the summed gradients (tensorial correction)
            drho[i] = rho[i] * D[0]
            mu_max[i] = 0.0
            for a in range(DIM):
                dxdt[i, a] = v[i, a]
                dvdt[i, a] = A[0, a]
            FIN(i, st, sci, A[0], out)
            KFIN(i, st, sci, G[0], kout)
            if BOUND and boundary[i] != 0:
                for a in range(DIM):
                    dvdt[i, a] = 0.0

    @njit(cache=True, _nrt=False, pipeline_class=NoAliasCompiler)
    def strain_rates(n_own, st, wall_an, drho, dS, counters, work):
        """Only the velocity-gradient part of `rates`: drho (kg/m^3/s) and dS (Pa/s) of owned rows.

        Mirror rows of a non-adhesive wall count where the pair approaches or the last `rates` found that wall
        in contact (wall_an[i, k] > 0), as in `rates`."""
        x, v, h, vol, seq, up_off, up_idx = st[X], st[V], st[H], st[VOL], st[SEQ], st[UP_OFF], st[UP_IDX]
        wall_of, wall_tab, rho = st[WALL_OF], st[WALL_TAB], st[RHO]
        Gs, accs, drs, gw, dv, dx, sc, Gi, Ai, Di, Si = work
        kout = (drho, dS)
        for i in range(Gs.shape[0]):  # only sink 0 of the work arrays is used here
            drs[i, 0] = 0.0
            for a in range(DIM):
                for b_ in range(DIM):
                    Gs[i, 0, a, b_] = 0.0
            ROW(i, st, sc[i], counters)
        for t in range(seq.shape[0]):
            i = seq[t]
            vol_i = vol[i]
            load_row(i, Gs, accs, drs, sc, Gi, Ai, Di, Si)
            for k in range(up_off[t], up_off[t + 1]):
                j = up_idx[k]
                r2 = 0.0
                vr = 0.0
                for a in range(DIM):
                    dx[a] = x[i, a] - x[j, a]
                    dv[a] = v[i, a] - v[j, a]
                    r2 += dx[a] * dx[a]
                    vr += dv[a] * dx[a]
                if SINKS:
                    wk = wall_of[j]
                    if wk >= 0 and wall_tab[wk, 2] == 0.0 and wall_an[i, wk] <= 0.0 and vr >= 0.0:
                        continue
                r = math.sqrt(r2)
                hij = 0.5 * (h[i] + h[j])
                if r == 0.0 or r >= SUPPORT * hij:
                    continue
                if GATED:
                    if GATE(i, j, vr, dx, r2, st) == 0:
                        continue
                f = dw_dr(r, hij, DIM, KIND) / r
                for a in range(DIM):
                    gw[a] = f * dx[a]
                fvr = f * vr
                Di[0] += vol[j] * fvr
                drs[j, 0] += vol_i * fvr
                KPAIR(i, j, 0, vol_i, vol[j], dv, gw, st, Si, sc, Gi, Gs)
            store_row(i, Gs, accs, drs, sc, Gi, Ai, Di, Si)
        for i in range(n_own):
            sci, G, D = sc[i], Gs[i], drs[i]
            KCORR(i, st, sci, G, D, counters)
            drho[i] = rho[i] * D[0]
            KFIN(i, st, sci, G[0], kout)

    return Loops(prepare, tuple(before), rates, strain_rates, NS, channels)


def work_arrays(opts: Options, n_rows: int) -> tuple:
    """The pair loops' work arrays for `n_rows` rows (owned, ghosts and wall images): per row the sums (velocity
    gradient, acceleration, continuity; one sink per non-adhesive wall + 1 where the walls' own rule is on, else
    one) and the effects' scratch; three vectors. The loops are compiled without numba's reference counting
    (`_nrt=False`: an array taken from the state tuple inside a term would otherwise cost two atomic operations
    per pair), so they allocate nothing themselves. Bytes per row: 8 (d^2 + d + 1) per sink + 8 per scratch slot;
    then one row's sums and scratch: the buffers a row's turn accumulates its own terms in (apart from its
    partners' rows, so that the compiler need not reload them after each store to a partner's row)."""
    ns, d, nsc = make_loops(opts).n_sinks, opts.dim, max(opts.n_scratch, 1)
    return (np.zeros((n_rows, ns, d, d)), np.zeros((n_rows, ns, d)), np.zeros((n_rows, ns)), np.zeros(d),
            np.zeros(d), np.zeros(d), np.zeros((n_rows, nsc)),
            np.zeros((ns, d, d)), np.zeros((ns, d)), np.zeros(ns), np.zeros(nsc))  # a turn's own sums and scratch


def state(opts: Options, arrays: dict) -> tuple:
    """The loops' state tuple from named arrays (core names first, then the effects' `at` order)."""
    order = sorted(dict(opts.at).items(), key=lambda kv: kv[1])
    return tuple(arrays[name] for name, _ in order)

