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

The outcome, in this order:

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
STABLE = 0.02


def classify(x, v, m, h, target, normal, v0: float, collided: bool = True) -> dict:
    """The outcome of the projectile particles (x m, v m/s, m kg, h m) on `target` (Wall or BodyTarget); `normal`
    points from the target to the projectile's side, `v0` (m/s, > 0) is the impact speed, `collided` whether a
    contact was seen before (a fragment touching now counts too). Pieces, touching and stuck: `fragments`."""
    x, v, m, h = (np.asarray(a, dtype=float) for a in (x, v, m, h))
    normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    if not v0 > 0:
        raise ValueError(f"classify: impact speed v0 = {v0!r} must be > 0")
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
    return {
        "outcome": outcome,
        "provisional": rules if collided else "undecided",
        "collided": collided,
        "touching": bool(touch.any()),
        "impact_speed_m_s": float(v0),
        "restitution": vn_all / v0,
        "largest_fragment_restitution": float(vn[k_big] / v0) if nf else None,
        "stuck_mass_fraction": frac["stuck"],
        "transferred_mass_fraction": frac["stuck"] if outcome in ("mass_transfer", "fragmentation") else 0.0,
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
            info = (normal / nn if nn > 0 else normal, v0)
        self.normal, self.v0 = sim.domain.bcast(info)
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
        g = sim.gather()
        res = None
        if g is not None:
            sel = self._projectile(g)
            if self.wall is not None:
                target = self.wall
            else:
                t = self._target(g)
                target = BodyTarget(g.x[t], g.h[t], g.v[t], g.m[t])
            res = classify(g.x[sel], g.v[sel], g.m[sel], g.h[sel], target, self.normal, self.v0, self.collided)
            res["time_s"] = float(sim.t)
        res = sim.domain.bcast(res)
        self.collided = res["collided"]
        if res["touching"] and self.first_contact is None:
            self.first_contact = res["time_s"]
        if self.collided and self.first_contact is None and self.collided_at is None:
            self.collided_at = res["time_s"]  # a change of velocity without a contact seen (or gravity)
        res["first_contact_s"] = self.first_contact if self.first_contact is not None else self.collided_at
        self.last = res
        return res
