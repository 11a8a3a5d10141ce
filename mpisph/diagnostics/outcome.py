"""Collision outcome of a projectile on a target (a wall, a plate or a second aggregate): one classifier for every
scene, the criteria of `docs/COLLISION_MAP.md`.

Fragments, the target and what touches and sticks on it are `fragments.py`'s, the one finder and target rule
that the fragmentation diagnostic uses too:

- a **fragment** is a connected set of projectile particles within kernel support (2 h_ij) of each other;
- a fragment **touches** the target when one of its particles is within 2 h of it: of the wall plane, or of a
  particle of the target body (pair distance < 2 h_ij);
- velocities are relative to the target (a wall is at rest; a body target moves with its centre of mass), the
  normal n points from the target to the projectile's side, v0 = |v_rel . n| at the start (impact speed);
- a fragment is **stuck** when it touches the target and its centre of mass moves slower than
  `fragments.STUCK_SPEED` = 5 % of v0 in every direction;
- it is **sliding** when it touches, moves faster, but its normal speed is below 5 % of v0 (it moves along the
  target: counted with the ejecta, a flat-angle ejection);
- it is **receding** when it is not stuck, moves away (v_rel . n > 0) and no longer interacts with the target:
  no particle within h of the wall plane (it no longer feels its mirror image: bounce.py's `separated`), or no
  particle within 2 h_ij of a target particle;
- it is **in contact** when it touches, is neither stuck, receding nor sliding (still being stopped or pushed
  off), **approaching** when it does not touch and does not recede. In-contact and approaching mass is
  **unsettled**: its fate is not known yet.

The outcome against a wall (or the adhesive plate, a wall too), in this order:

1. `undecided`: the projectile has not collided (no fragment touched at a check and its normal velocity changed
   by less than `COLLIDED` = 10 % of v0), or more than `UNSETTLED_TOLERANCE` = 2 % of its mass is unsettled;
2. `sticking`: at least `STICK_FRACTION` = 95 % of the mass stuck;
3. `bouncing`: the largest receding fragment holds at least `BOUNCE_FRACTION` = 50 % of the mass and less than
   `TRANSFER_FRACTION` = 5 % sticks; restitution e = v_rel . n / v0 of the whole projectile's centre of mass
   (bounce.py's definition);
4. `mass_transfer`: the same rebound, with at least 5 % of the mass left stuck on the target (the target gains
   that mass: "bouncing with mass transfer");
5. `fragmentation`: otherwise, the projectile broke up (no receding piece holds half of it), with partial sticking:
   the stuck mass fraction, fragment count, largest fragment and mass distribution are reported.

**Two bodies** (a body target: `classify` over both bodies' particles). Each body is split into its own pieces
(`fragments.pieces(..., label_target=True)`); a piece of one body and a piece of the other that touch (a pair
within 2 h_ij) and move together (centre-of-mass speeds within `STUCK_SPEED` v0 of each other) are one piece of
the outcome (union over such contacts). The target's piece is the one holding the most target mass. Every other
piece is, relative to the target's piece along the line between their centres of mass, sliding (touching a piece
of the other body, normal speed below 5 % of v0), in contact (touching otherwise), receding (not touching, moving
away) or approaching (not touching, moving closer); in-contact and approaching mass is unsettled. With m_p, m_t
the bodies' masses, m_s and m_l the smaller and the larger of the two, M = m_p + m_t and m1 >= m2 the two largest
pieces:

1. `undecided`: not collided, or unsettled mass above `UNSETTLED_TOLERANCE` = 2 % of m_s;
2. `sticking` (one piece): M - m1 <= (1 - `STICK_FRACTION`) m_s = 5 % of the smaller body: what is not in the
   largest piece is debris below the wall rule's 5 % of the projectile. The share is of the smaller body, not of
   M, because at a size ratio of 8 the target alone is 99.8 % of M: a share of M would call a rebound sticking;
3. `fragmentation`: m1 < `FRAGMENT_FRACTION` = 50 % of the larger body (m_l): the larger body has lost more than
   half its mass, so no piece is that body any more (Table 3's F1: m1 < m_t);
4. `bouncing` (two pieces, apart): the second piece holds at least `BOUNCE_FRACTION` = 50 % of m_s and the two
   largest hold all but at most 50 % of m_s (M - m1 - m2 <= 0.5 m_s), and the second recedes from the target's
   piece. Half of the smaller body is the wall rule's share (the largest receding piece holds half the
   projectile): a piece holding half a body is that body rebounding, below half the body has broken, and the
   same 50 % splits bouncing from fragmentation with no gap between them. `mass_transfer` instead when at least
   `TRANSFER_FRACTION` = 5 % of the projectile's mass is on the target's piece (bouncing with mass transfer);
   e = the projectile's centre-of-mass velocity relative to the target's along n, over v0 (as for a wall);
5. `erosion`: the target's piece has lost more than 5 % of m_p of target mass, and more than it gained;
6. `mass_transfer`: at least 5 % of the projectile's mass is on the target's piece;
7. `fragmentation`: otherwise (the smaller body broke up, nothing stuck and the larger intact).

Reported besides: `transferred_mass_fraction` (projectile mass on the target's piece / m_p), `eroded_mass_fraction`
(target mass not in the target's piece / m_p: the lab's erosion efficiency is in projectile masses), the
projectile's own pieces as against a wall (`n_fragments`, `fragment_mass_fractions`, ...), `n_pieces` over both.

**The four populations** (Geretshauser et al. 2011, A&A 531, A166: the largest fragment, the second largest, the
power-law population, the sub-resolution population), in projectile masses (`populations`): m1 and m2 the two
largest pieces (against a wall, the projectile mass stuck on it is one piece, the wall's), the power-law
population every other piece of two or more particles, the sub-resolution population every other single
particle (the SPH particle is the resolution); with the compaction (mass-weighted mean of phi - phi_initial) of
the two largest. The outcome type of their Table 3 (checked against the table as published: the masses m1, m2,
m_pw, m_sr and the filling factors against m_t >= m_p) is derived, with "=" meaning within 5 % of m_p (the
sticking tolerance) and gain = the target's piece minus m_t (a wall: the mass stuck on it):

- sticking: `S3` sticking by penetration when the piece has compacted (mean phi rise > `COMPACTED` = 0.01),
  else `S1` hit-and-stick (Table 3 has phi1 > phi_t for S2 and S3 and no compaction for S1; S2, sticking through
  surface effects, has the same masses and filling factors as S3 there and is not told apart);
- bouncing or mass transfer with a rebounding projectile piece of at least half m_p: `B1` bouncing with
  compaction when gain = 0 and m2 = m_p, else `B2` bouncing with mass transfer (Table 3: m1 = m_t, m2 = m_p /
  m1 != m_t, m2 != m_p, no other population);
- `F2` erosion: the outcome erosion (m1 below m_t, the target's mass carried away);
- `S4` mass transfer: gain > 5 % of m_p (m1 > m_t, m2 < m_p) without a rebounding half of the projectile: the
  projectile broke and part of it stays, on a body or a wall (the wall's fragmentation with partial sticking)
  (Table 3's F3, fragmentation with mass transfer, has the same signs with m_pw > 0, and is
  reported as S4 here);
- `F1` fragmentation: otherwise (Table 3: m1 < m_t; here also a projectile that broke on an intact target that
  keeps none of it, which Table 3 does not list).

`provisional` is the class the same rules give when the unsettled mass is ignored (counted neither stuck nor
ejected): what an undecided run leans to. The map's stop rule (`StopRule`) asks for the same decided class, with
the stuck fraction (and for a rebound e) within `STABLE` = 0.02 of each other, at `persist` consecutive checks,
and for an outcome with mass on the target (stuck or sliding) that this has held as long as the contact had lasted
when it began (`hold` = 1: the centre of mass of a rebounding aggregate is at rest for a moment at its deepest
compression).
"""
from __future__ import annotations

import math

import numpy as np

from . import fragments
from .fragments import STUCK_SPEED, BodyTarget, Wall  # noqa: F401  (the target rule's home; imported from here)

COLLIDED = 0.1
UNSETTLED_TOLERANCE = 0.02
STICK_FRACTION = 0.95
BOUNCE_FRACTION = 0.5
TRANSFER_FRACTION = 0.05
FRAGMENT_FRACTION = 0.5
COMPACTED = 0.01
STABLE = 0.02


def classify(x, v, m, h, target, normal, v0: float, collided: bool = True, phi=None, phi_initial=None,
             contact_normal=None) -> dict:
    """The outcome of the projectile particles (x m, v m/s, m kg, h m) on `target` (Wall or BodyTarget); `normal`
    points from the target to the projectile's side, `v0` (m/s, > 0) is the impact speed, `collided` whether a
    contact was seen before (a fragment touching now counts too); `phi`, `phi_initial`: the projectile particles'
    filling factors now and at the start (optional; a BodyTarget carries its own), for the compaction of the
    pieces. Pieces, touching and stuck: `fragments`. Against a body target the rules are over both bodies'
    particles (`_bodies`); against a wall over the projectile's (this module's docstring). Both add the
    four-population figures and the outcome type of Geretshauser et al. 2011 (`populations`). Against a body
    target, `contact_normal` (unit, from the target to the projectile: the line of centres at first contact,
    `contact_normal`) adds normal_restitution e_n = (v_rel . n_c) / (v0 normal . n_c): the rebound's normal speed
    over the approach's along the contact's normal (e_n = e head-on; e along `normal` goes negative when an oblique
    projectile grazes past)."""
    x, v, m, h = (np.asarray(a, dtype=float) for a in (x, v, m, h))
    normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    if not v0 > 0:
        raise ValueError(f"classify: impact speed v0 = {v0!r} must be > 0")
    if isinstance(target, BodyTarget) and len(target.x):
        return _bodies(x, v, m, h, target, normal, v0, collided, phi, phi_initial, contact_normal)
    dim = x.shape[1]
    vrel = v - target.velocity(dim)
    pc = fragments.pieces(x, v, m, h, target, v0)
    nf, fm, vcm, touch, free, stuck = pc.n_pieces, pc.mass, pc.vcm, pc.touching, pc.free, pc.stuck
    total = float(m.sum())
    vn = vcm @ normal
    slow = STUCK_SPEED * v0
    receding = ~stuck & free & (vn > 0)
    sliding = touch & ~stuck & ~receding & (np.abs(vn) < slow)
    contact = touch & ~stuck & ~receding & ~sliding
    approaching = ~touch & ~receding
    frac = {name: float(fm[sel].sum() / total) for name, sel in
            (("stuck", stuck), ("sliding", sliding), ("contact", contact), ("receding", receding),
             ("approaching", approaching))}
    vn_all = float((m[:, None] * vrel).sum(axis=0) @ normal / total)
    collided = bool(collided or touch.any() or abs(vn_all + v0) > COLLIDED * v0)
    largest_receding = float(fm[receding].max() / total) if receding.any() else 0.0
    unsettled = frac["contact"] + frac["approaching"]
    rules = _rules(frac["stuck"], largest_receding)
    outcome = rules if collided and unsettled <= UNSETTLED_TOLERANCE else "undecided"
    order = np.argsort(fm)[::-1]
    k_big = int(order[0]) if nf else 0
    ejected = ~stuck
    counts = pc.count
    # the four populations: the stuck pieces are one piece with the wall (the target's piece, mass 0 of its own)
    lab = pc.labels[:len(x)]
    dphi = _compaction(m, phi, phi_initial)
    free_mass, free_count = fm[~stuck], counts[~stuck]
    free_dphi = [_mean(dphi, m, np.isin(lab, [k])) for k in np.flatnonzero(~stuck)]
    pops = populations(target_mass=0.0, projectile_mass=total, target_piece=float(fm[stuck].sum()),
                       target_piece_count=int(counts[stuck].sum()), target_piece_compaction=_mean(
                           dphi, m, np.isin(lab, np.flatnonzero(stuck))),
                       others=free_mass, other_counts=free_count, other_compaction=free_dphi,
                       outcome=outcome if outcome != "undecided" else rules, wall=True)
    return {
        "outcome": outcome,
        "provisional": rules if collided else "undecided",
        "collided": collided,
        "touching": bool(touch.any()),
        "target_kind": "wall",
        "impact_speed_m_s": float(v0),
        "restitution": vn_all / v0,
        "largest_fragment_restitution": float(vn[k_big] / v0) if nf else None,
        "stuck_mass_fraction": frac["stuck"],
        "transferred_mass_fraction": frac["stuck"] if outcome in ("mass_transfer", "fragmentation") else 0.0,
        "eroded_mass_fraction": 0.0,
        "sliding_mass_fraction": frac["sliding"],
        "receding_mass_fraction": frac["receding"],
        "unsettled_mass_fraction": unsettled,
        "n_fragments": nf,
        "n_ejected_fragments": int(ejected.sum()),
        "ejected_single_particles": int(np.sum(counts[ejected] == 1)),
        "largest_fragment_mass_fraction": float(fm[k_big] / total) if nf else 0.0,
        "largest_receding_mass_fraction": largest_receding,
        "fragment_mass_fractions": [float(f) for f in fm[order][:50] / total],
        "mass_distribution": mass_distribution(fm[ejected] / total),
        **pops,
    }


def _compaction(m, phi, phi_initial):
    """phi - phi_initial per particle, or None where either is not given."""
    if phi is None or phi_initial is None:
        return None
    return np.asarray(phi, dtype=float) - np.asarray(phi_initial, dtype=float)


def _mean(dphi, m, sel) -> float | None:
    """Mass-weighted mean of dphi over the rows `sel` (None without dphi or rows)."""
    if dphi is None or not np.any(sel):
        return None
    return float((m[sel] * dphi[sel]).sum() / m[sel].sum())


def _bodies(x, v, m, h, target, normal, v0, collided, phi, phi_initial, contact_normal=None) -> dict:
    """`classify` against a body target: over both bodies' particles (this module's docstring, "Two bodies")."""
    n, dim = x.shape
    pc = fragments.pieces(x, v, m, h, target, v0, label_target=True)
    nf, nt_p = pc.n_pieces, len(pc.target_mass)
    mp, mt = float(m.sum()), float(target.m.sum())
    m_small, m_large, total = min(mp, mt), max(mp, mt), mp + mt
    slow = STUCK_SPEED * v0
    # every piece of either body: projectile pieces 0 .. nf - 1, then the target's; velocities relative to the
    # target's centre of mass, positions for the direction between pieces
    mass = np.concatenate([pc.mass, pc.target_mass])
    count = np.concatenate([pc.count, pc.target_count])
    vel = np.concatenate([pc.vcm, pc.target_vcm])
    body = np.repeat([0, 1], [nf, nt_p])
    lab_all = np.concatenate([pc.labels[:n], pc.labels[n:]])
    xa, ma = np.concatenate([x, target.x]), np.concatenate([m, target.m])
    xcm = np.stack([np.bincount(lab_all, weights=ma * xa[:, a], minlength=nf + nt_p) for a in range(dim)],
                   axis=1) / mass[:, None]
    # clumps: pieces of the two bodies that touch and move together (relative speed below STUCK_SPEED v0)
    parent = np.arange(nf + nt_p)

    def root(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a
    touching_pairs = [(int(a), nf + int(b)) for a, b in pc.contacts]
    for a, b in touching_pairs:
        if np.linalg.norm(vel[a] - vel[b]) < slow:
            ra, rb = root(a), root(b)
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)
    roots = np.array([root(k) for k in range(nf + nt_p)])
    ids, clump = np.unique(roots, return_inverse=True)
    nc = len(ids)
    c_mass = np.bincount(clump, weights=mass, minlength=nc)
    c_proj = np.bincount(clump, weights=mass * (body == 0), minlength=nc)
    c_targ = c_mass - c_proj
    c_count = np.bincount(clump, weights=count, minlength=nc).astype(np.int64)
    c_vel = np.stack([np.bincount(clump, weights=mass * vel[:, a], minlength=nc) for a in range(dim)],
                     axis=1) / c_mass[:, None]
    c_x = np.stack([np.bincount(clump, weights=mass * xcm[:, a], minlength=nc) for a in range(dim)],
                   axis=1) / c_mass[:, None]
    touches = np.zeros(nc, dtype=bool)
    for a, b in touching_pairs:
        ca, cb = clump[a], clump[b]
        if ca != cb:
            touches[ca] = touches[cb] = True
    k_t = int(np.argmax(c_targ))  # the target's piece: the one holding the most target mass
    # each other piece's state relative to the target's piece: along the line from it to the piece
    state = np.full(nc, "target", dtype=object)
    for c in range(nc):
        if c == k_t:
            continue
        d = c_x[c] - c_x[k_t]
        dn = d / np.linalg.norm(d) if np.linalg.norm(d) > 0 else normal
        un = float((c_vel[c] - c_vel[k_t]) @ dn)
        if touches[c]:
            state[c] = "sliding" if abs(un) < slow else "contact"
        else:
            state[c] = "receding" if un > 0 else "approaching"
    share = {s: float(c_mass[state == s].sum()) for s in ("contact", "approaching", "sliding", "receding")}
    vrel = v - target.velocity(dim)
    v_cm = (m[:, None] * vrel).sum(axis=0) / mp
    vn_all = float(v_cm @ normal)
    e_n = vn_all / v0
    if contact_normal is not None:
        n_c = np.asarray(contact_normal, dtype=float)
        e_n = float(v_cm @ n_c) / (v0 * float(normal @ n_c))
    any_touch = len(pc.contacts) > 0
    collided = bool(collided or any_touch or abs(vn_all + v0) > COLLIDED * v0)
    unsettled = (share["contact"] + share["approaching"]) / m_small
    order = np.argsort(c_mass)[::-1]
    m1 = float(c_mass[order[0]])
    m2 = float(c_mass[order[1]]) if nc > 1 else 0.0
    k2 = int(order[1]) if nc > 1 else None
    transferred = float(c_proj[k_t]) / mp  # projectile mass on the target's piece
    eroded = (mt - float(c_targ[k_t])) / mp  # target mass carried away, in projectile masses
    apart = k2 is not None and state[k2] == "receding"
    rules = _rules_bodies(total, m1, m2, m_small, m_large, apart, transferred, mt - float(c_targ[k_t]), mp)
    outcome = rules if collided and unsettled <= UNSETTLED_TOLERANCE else "undecided"
    # the four populations: the target's piece and the others
    dphi_p = _compaction(m, phi, phi_initial)
    dphi_t = _compaction(target.m, target.phi, target.phi_initial)
    dphi = None if dphi_p is None or dphi_t is None else np.concatenate([dphi_p, dphi_t])
    row_clump = clump[lab_all]

    def comp(c):
        return _mean(dphi, ma, row_clump == c)
    others = [c for c in order if c != k_t]
    pops = populations(target_mass=mt, projectile_mass=mp, target_piece=float(c_mass[k_t]),
                       target_piece_count=int(c_count[k_t]), target_piece_compaction=comp(k_t),
                       others=c_mass[others], other_counts=c_count[others],
                       other_compaction=[comp(c) for c in others],
                       outcome=outcome if outcome != "undecided" else rules, wall=False)
    proj_pieces = pc.mass
    p_order = np.argsort(proj_pieces)[::-1]
    stuck_p = float(c_proj[k_t]) / mp
    receding_p = float(c_proj[state == "receding"].sum()) / mp
    sliding_p = float(c_proj[state == "sliding"].sum()) / mp
    lr = [c for c in order if state[c] == "receding"]
    ejected = np.array([clump[k] != k_t for k in range(nf)], dtype=bool)
    return {
        "outcome": outcome,
        "provisional": rules if collided else "undecided",
        "collided": collided,
        "touching": bool(any_touch),
        "target_kind": "body",
        "impact_speed_m_s": float(v0),
        "restitution": vn_all / v0,
        "normal_restitution": e_n,
        "largest_fragment_restitution": float(pc.vcm[p_order[0]] @ normal / v0) if nf else None,
        "stuck_mass_fraction": stuck_p,
        "transferred_mass_fraction": transferred,
        "eroded_mass_fraction": eroded,
        "sliding_mass_fraction": sliding_p,
        "receding_mass_fraction": receding_p,
        "unsettled_mass_fraction": unsettled,
        "n_fragments": nf,
        "n_pieces": nc,
        "n_ejected_fragments": int(ejected.sum()),
        "ejected_single_particles": int(np.sum(pc.count[ejected] == 1)),
        "largest_fragment_mass_fraction": float(proj_pieces[p_order[0]] / mp) if nf else 0.0,
        "largest_receding_mass_fraction": float(c_mass[lr[0]] / mp) if lr else 0.0,
        "largest_piece_mass_fraction": m1 / total,
        "second_piece_mass_fraction": m2 / total,
        "fragment_mass_fractions": [float(f) for f in proj_pieces[p_order][:50] / mp],
        "mass_distribution": mass_distribution(proj_pieces[ejected] / mp),
        **pops,
    }


def _rules_bodies(total, m1, m2, m_small, m_large, apart, transferred, lost, mp) -> str:
    """The outcome over both bodies from the two largest pieces m1 >= m2 (kg; this module's docstring)."""
    if total - m1 <= (1.0 - STICK_FRACTION) * m_small:
        return "sticking"
    if m1 < FRAGMENT_FRACTION * m_large:
        return "fragmentation"
    if apart and m2 >= BOUNCE_FRACTION * m_small and total - m1 - m2 <= (1.0 - BOUNCE_FRACTION) * m_small:
        return "bouncing" if transferred < TRANSFER_FRACTION else "mass_transfer"
    if lost > TRANSFER_FRACTION * mp and lost >= transferred * mp:
        return "erosion"
    if transferred >= TRANSFER_FRACTION:
        return "mass_transfer"
    return "fragmentation"


def populations(target_mass, projectile_mass, target_piece, target_piece_count, target_piece_compaction, others,
                other_counts, other_compaction, outcome, wall) -> dict:
    """The four populations of Geretshauser et al. 2011 (A&A 531, A166) and the outcome type their Table 3 maps
    onto them (this module's docstring, "The four populations"). `target_piece`: mass (kg) of the target's piece
    (the wall's: the projectile mass stuck on it); `others`: the other pieces' masses (kg, any order), their
    particle counts and compactions (mean phi - phi_initial, or None). Masses are given in projectile masses."""
    others = np.asarray(others, dtype=float)
    counts = np.asarray(other_counts, dtype=np.int64)
    mp = float(projectile_mass)
    allm = np.concatenate([[target_piece], others])
    allc = np.concatenate([[target_piece_count], counts])
    allk = [target_piece_compaction, *other_compaction]
    order = np.argsort(-allm, kind="stable")
    i1 = int(order[0])
    i2 = int(order[1]) if len(order) > 1 else None
    rest = order[2:]
    m1 = float(allm[i1])
    m2 = float(allm[i2]) if i2 is not None else 0.0
    single = float(allm[rest][allc[rest] == 1].sum()) if len(rest) else 0.0
    power = float(allm[rest][allc[rest] > 1].sum()) if len(rest) else 0.0
    # the type, from the target's piece and the largest other piece (Table 3 with m_t >= m_p: the largest fragment
    # is the target's piece except where the target broke; a wall is a target of unbounded mass)
    tol = (1.0 - STICK_FRACTION) * mp
    gain = float(target_piece) - float(target_mass)  # the target's piece against the target before
    other = float(others.max()) if len(others) else 0.0
    k_t = target_piece_compaction
    k_o = other_compaction[int(np.argmax(others))] if len(others) else None
    compacted = k_t is not None and k_t > COMPACTED
    if outcome == "sticking":
        gtype = ("S3", "sticking by penetration") if compacted else \
            ("S1", "hit-and-stick") if k_t is not None else ("S", "sticking (compaction not known)")
    elif outcome in ("bouncing", "mass_transfer") and other >= BOUNCE_FRACTION * mp:
        gtype = ("B1", "bouncing with compaction") if abs(gain) <= tol and abs(other - mp) <= tol else \
            ("B2", "bouncing with mass transfer")
    elif outcome == "erosion":
        gtype = ("F2", "erosion")
    elif gain > tol and (outcome == "mass_transfer" or other < BOUNCE_FRACTION * mp):
        gtype = ("S4", "mass transfer")
    else:
        gtype = ("F1", "fragmentation")
    return {
        "populations": {"largest": m1 / mp, "second": m2 / mp, "power_law": power / mp, "single": single / mp,
                        "largest_particles": int(allc[i1]), "second_particles": int(allc[i2]) if i2 is not None
                        else 0, "largest_compaction": allk[i1], "second_compaction": allk[i2] if i2 is not None
                        else None, "target_mass": float(target_mass) / mp if not wall else None,
                        "unit": "projectile mass"},
        "outcome_type": gtype[0],
        "outcome_type_name": gtype[1],
        "target_gain": gain / mp,
        "projectile_remnant": other / mp,
        "projectile_remnant_compaction": k_o,
    }


def components(n: int, off, idx) -> np.ndarray:
    """Connected components of the neighbour graph of n rows (CSR offsets, index), labelled 0.. in the order of
    their smallest member: `fragments.components` with every row of one body."""
    return fragments.components(np.asarray(off, dtype=np.int64), np.asarray(idx), np.zeros(n, dtype=np.int64))


def _rules(stuck: float, largest_receding: float) -> str:
    if stuck >= STICK_FRACTION:
        return "sticking"
    if largest_receding >= BOUNCE_FRACTION:
        return "bouncing" if stuck < TRANSFER_FRACTION else "mass_transfer"
    return "fragmentation"


def mass_distribution(fractions) -> dict:
    """Ejected fragments per decade of mass (fractions of the projectile mass): {"1e-3..1e-2": count, ...}."""
    f = np.asarray(fractions, dtype=float)
    f = f[f > 0]
    out = {}
    if len(f) == 0:
        return out
    lo = min(math.floor(math.log10(f.min())), -1)
    for d in range(lo, 0):  # the last decade holds the whole projectile (f = 1) too
        n = int(np.sum((f >= 10.0 ** d) & ((f < 10.0 ** (d + 1)) | (d == -1))))
        if n:
            out[f"1e{d}..1e{d + 1}"] = n
    return out


class StopRule:
    """Decided when `persist` consecutive checks give the same decided outcome with the stuck mass fraction (and for
    a rebound the restitution) within STABLE of each other (a streak). A rebound (`bouncing`) is final once the
    projectile is free of the target; an outcome with mass on the target (stuck or sliding fraction > 0) must also
    have held, since its streak began, for `hold` times the time from the first contact to that beginning: the
    centre of mass of a rebounding aggregate is at rest on the target for a moment at its deepest compression, a
    stuck one stays so."""

    def __init__(self, persist: int = 3, hold: float = 1.0):
        if persist < 1:
            raise ValueError(f"persist = {persist}: must be >= 1")
        if hold < 0:
            raise ValueError(f"hold = {hold}: must be >= 0")
        self.persist, self.hold = persist, hold
        self.streak = []  # (outcome, stuck fraction, restitution, time) of the current streak

    def update(self, res: dict) -> bool:
        cur = (res["outcome"], res["stuck_mass_fraction"], res["restitution"], res.get("time_s", 0.0),
               res.get("sliding_mass_fraction", 0.0))
        if cur[0] == "undecided":
            self.streak = []
            return False
        trial = [c for c in self.streak if c[0] == cur[0]] + [cur] if self.streak and self.streak[0][0] == cur[0] \
            else [cur]
        keys = (1, 2) if cur[0] in ("bouncing", "mass_transfer") else (1,)  # e: only a rebound's is reported
        if any(max(c[k] for c in trial) - min(c[k] for c in trial) > STABLE for k in keys):
            trial = [cur]
        self.streak = trial
        if len(trial) < self.persist:
            return False
        if cur[0] == "bouncing" or max(c[1] + c[4] for c in trial) == 0.0:  # nothing on the target to hold
            return True
        t_contact = res.get("first_contact_s")
        start = trial[0][3]
        need = self.hold * (start - t_contact) if t_contact is not None else 0.0
        return cur[3] - start >= need


def filling_factors(sim, g, first_gid: int, stop_gid: int):
    """(phi now, phi at the start) of the gathered particles `g` with gids in [first_gid, stop_gid) (one body):
    phi = rho / rho_s for a porous (Sirono) material, and at the start m / (rho_s V_cell), since a particle's mass
    is its initial filling factor times rho_s times its lattice cell (`mpisph.scene.geometry`, any initial field);
    1 and 1 for other materials."""
    from ..materials import EOS, EOS_KINDS, RHO0
    from ..scene import shapes
    from .bodies import gid_range
    sel = (g.gid >= first_gid) & (g.gid < stop_gid)
    rows = sim.pl.table[g.mat[sel]]
    idx = next(i for i in range(len(sim.scene["bodies"])) if gid_range(sim.scene, i)[0] == first_gid)
    cell = shapes.cell_volume(sim.scene["bodies"][idx], sim.scene["scene"]["dim"])
    porous = rows[:, EOS] == EOS_KINDS["sirono"]
    return (np.where(porous, g.rho[sel] / rows[:, RHO0], 1.0),
            np.where(porous, g.m[sel] / (rows[:, RHO0] * cell), 1.0))


def contact_normal(projectile: dict, target: dict, v_rel) -> np.ndarray | None:
    """The unit line of centres (from the target's centre to the projectile's) where two spheres (circles in 2D)
    first touch when they move on straight lines at the relative velocity v_rel (m/s) from their scene centres:
    the smallest t >= 0 with |d + v_rel t| = R1 + R2, d the centres' offset (m); None where either body is not
    round, or where the projectile misses."""
    if projectile["shape"] not in ("sphere", "circle") or target["shape"] not in ("sphere", "circle"):
        return None
    d = np.asarray(projectile["center"], dtype=float) - np.asarray(target["center"], dtype=float)
    u = np.asarray(v_rel, dtype=float)
    reach = float(projectile["radius"] + target["radius"])
    a, b, c = float(u @ u), 2.0 * float(d @ u), float(d @ d) - reach * reach
    if c <= 0.0:  # touching already: the offset's direction
        return d / np.linalg.norm(d)
    disc = b * b - 4.0 * a * c
    if a == 0.0 or disc < 0.0 or b >= 0.0:
        return None
    t = (-b - math.sqrt(disc)) / (2.0 * a)
    return (d + u * t) / reach


def classify_run(sim, projectile: tuple[int, int], wall, target: tuple[int, int] | None, normal, v0: float,
                 collided: bool = True, contact_normal=None) -> dict:
    """`classify` on a running simulation (collective: the root gathers and classifies, every rank gets the
    result): the projectile's particles (gids [first, stop)) on the wall, or on the target body (gids [first,
    stop)), with their filling factors (`filling_factors`); adds time_s."""
    g = sim.gather()
    res = None
    if g is not None:
        sel = (g.gid >= projectile[0]) & (g.gid < projectile[1])
        phi, phi0 = filling_factors(sim, g, *projectile)
        if wall is not None:
            tgt = wall
        else:
            t = (g.gid >= target[0]) & (g.gid < target[1])
            tgt = BodyTarget(g.x[t], g.h[t], g.v[t], g.m[t], *filling_factors(sim, g, *target))
        res = classify(g.x[sel], g.v[sel], g.m[sel], g.h[sel], tgt, normal, v0, collided, phi, phi0,
                       contact_normal)
        res["time_s"] = float(sim.t)
    return sim.domain.bcast(res)


class Monitor:
    """The outcome of a running simulation: projectile = the scene's [diagnostics] projectile (else the first body),
    target = the named body (`target`, else the scene's [diagnostics] target), else the first wall, else the
    largest other body. `check` is collective: the root
    gathers the particles, classifies them and broadcasts the result."""

    def __init__(self, sim, target: str | None = None):
        from .bodies import Body, gid_range
        sc = sim.scene
        self.body = Body(sim, sc["diagnostics"].get("projectile", "") or "")
        self.wall, ti = fragments.choose_target(sc, self.body.index, target)
        self.target_range = gid_range(sc, ti) if ti is not None else None
        g = sim.gather()
        info = None
        if g is not None:
            sel = self._projectile(g)
            vp = (g.m[sel][:, None] * g.v[sel]).sum(axis=0) / g.m[sel].sum()
            if self.wall is not None:
                normal = self.wall.normal(g.dim)
                vt = np.zeros(g.dim)
            else:
                tsel = self._target(g)
                vt = (g.m[tsel][:, None] * g.v[tsel]).sum(axis=0) / g.m[tsel].sum()
                normal = -(vp - vt)
            nn = float(np.linalg.norm(normal))
            v0 = -float((vp - vt) @ normal) / nn if nn > 0 else 0.0
            n_c = None if self.wall is not None else contact_normal(sc["bodies"][self.body.index],
                                                                     sc["bodies"][ti], vp - vt)
            info = (normal / nn if nn > 0 else normal, v0, n_c)
        self.normal, self.v0, self.contact_normal = sim.domain.bcast(info)
        if not self.v0 > 0:
            from ..errors import ConfigError
            raise ConfigError(f"outcome: the projectile does not move toward the target (normal speed {self.v0!r} m/s)")
        self.collided = False
        self.first_contact = None  # time of the first check that found the projectile touching the target (s)
        self.collided_at = None
        self.last = None

    def _projectile(self, g):
        return (g.gid >= self.body.first_gid) & (g.gid < self.body.stop_gid)

    def _target(self, g):
        return (g.gid >= self.target_range[0]) & (g.gid < self.target_range[1])

    def check(self, sim) -> dict:
        res = classify_run(sim, (self.body.first_gid, self.body.stop_gid), self.wall, self.target_range,
                           self.normal, self.v0, self.collided, self.contact_normal)
        self.collided = res["collided"]
        if res["touching"] and self.first_contact is None:
            self.first_contact = res["time_s"]
        if self.collided and self.first_contact is None and self.collided_at is None:
            self.collided_at = res["time_s"]  # a change of velocity without a contact seen (or gravity)
        res["first_contact_s"] = self.first_contact if self.first_contact is not None else self.collided_at
        self.last = res
        return res
