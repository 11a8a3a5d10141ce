"""Fragments and the target: the one finder of pieces and the one rule of what counts as touching and stuck on the
target, used by the fragmentation diagnostic (`fragmentation.py`) and the collision-outcome classifier
(`outcome.py`, which the map's stop rule calls).

**The linking length: the kernel support.** A piece (fragment) is a connected component of the graph whose edges
join two particles of the same body closer than the kernel support, |x_i - x_j| < 2 h_ij with h_ij = (h_i + h_j)/2
(the pairs of `mpisph.solver.neighbours.build`). That is the distance within which two particles exert forces on each
other in the SPH sums: a set of particles with no such pair to the rest has no pair term coupling it to them and
moves on its own, a separate body. A shorter length (the lattice spacing) would split a stretched piece that
still holds together through its pair forces; a longer one would join pieces that no longer interact.

Particles of different bodies (the projectile and a target body) are never linked: a projectile piece welded to
the target is a stuck piece, not part of the target. `find` labels every particle it is given (each row's piece
and body index), so the target's own pieces can be labelled with the same finder (`label_target`).

**The target rule** (one for every consumer):

- a piece **touches** the target when one of its particles is within the kernel support of it: within 2 h of a
  wall plane (`Wall`), or within 2 h_ij of a particle of the target body (`BodyTarget`, the pair rule of the
  solver and of the contact effect's interface pairs);
- it **interacts** with the target while one of its particles still feels it: within h of a wall plane (the pair
  distance 2 d to its mirror image below 2 h), or within 2 h_ij of a target particle;
- velocities are relative to the target: a wall is at rest, a body target moves with its centre of mass;
- a piece is **stuck** when it touches the target and its centre-of-mass speed relative to the target is below
  `STUCK_SPEED` = 5 % of the impact speed v0 in every direction (a piece sliding along the target is not stuck).

Where the two old rules disagreed (before this module, `fragmentation._components` and `outcome.components`
found pieces separately), the physics decided:

- against a **body** target the fragmentation diagnostic took a plane at the highest point of all other bodies
  (touching: 2 h below that plane or lower), the classifier the pair distance to the target's particles. The pair
  distance is taken: it is where the two bodies exert forces on each other; the plane counts a piece beside a
  curved target (an aggregate, a bead) or below its top as touching, and assumes the target lies below along the
  last axis;
- the fragmentation diagnostic measured velocities in the frame of the simulation, the classifier relative to the
  target. Relative is taken: whether a piece stays on a target cannot depend on the frame (a piece riding on a
  moving target is stuck on it). Against a wall (every seed fragmentation scene) the two frames are one;
- the fragmentation diagnostic's target was the wall, else all other bodies; the classifier's the named target,
  else the wall, else the largest other body. The classifier's is taken (`choose_target`): the target is one body,
  named when the scene names it, and a second projectile is not a target.

Against a wall both old rules were this rule, so the wall scenes' results are unchanged.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..physics import kernels
from ..solver import neighbours

#: stuck / sliding threshold: a piece's centre-of-mass speed relative to the target, in units of v0
STUCK_SPEED = 0.05


class Wall:
    """A planar target: `axis` (0, 1, 2), `plane` position (m), `sign` +1 when the body is above it."""

    def __init__(self, axis: int, plane: float, sign: float = 1.0):
        self.axis, self.plane, self.sign = int(axis), float(plane), float(sign)

    def normal(self, dim: int) -> np.ndarray:
        n = np.zeros(dim)
        n[self.axis] = self.sign
        return n

    def particles(self, dim: int):
        """The target's particles (positions m, smoothing lengths m): none for a wall."""
        return np.zeros((0, dim)), np.zeros(0)

    def touching(self, x, h) -> np.ndarray:
        """Within the kernel support 2 h of the plane."""
        return (x[:, self.axis] - self.plane) * self.sign < kernels.SUPPORT * h

    def interacting(self, x, h) -> np.ndarray:
        """Within h of the plane: the particle feels its mirror image (pair distance < 2 h), bounce.py's contact."""
        return (x[:, self.axis] - self.plane) * self.sign < 0.5 * kernels.SUPPORT * h

    def velocity(self, dim: int) -> np.ndarray:
        return np.zeros(dim)


class BodyTarget:
    """A target made of particles (a plate or a second aggregate): positions (m), smoothing lengths (m),
    velocities (m/s) and masses (kg) of its particles."""

    def __init__(self, x, h, v, m, phi=None, phi_initial=None):
        self.x, self.h, self.v, self.m = (np.asarray(a, dtype=float) for a in (x, h, v, m))
        #: filling factor of each particle now and at the start (optional: the outcome's compaction)
        self.phi = None if phi is None else np.asarray(phi, dtype=float)
        self.phi_initial = None if phi_initial is None else np.asarray(phi_initial, dtype=float)

    def particles(self, dim: int):
        return self.x.reshape(-1, dim), self.h

    def touching(self, x, h) -> np.ndarray:
        """Projectile particles with a target particle within 2 h_ij (pair mean h, as the solver's pairs)."""
        return _pairs_across(x, h, self.x, self.h)

    def interacting(self, x, h) -> np.ndarray:
        return self.touching(x, h)

    def velocity(self, dim: int) -> np.ndarray:
        return (self.m[:, None] * self.v).sum(axis=0) / self.m.sum()


@njit(cache=True)
def _root(parent, a):
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


@njit(cache=True)
def components(off, idx, body):
    """Piece label of each of the len(body) rows: connected components of the graph of the CSR lists (offsets
    `off` of the first len(off) - 1 rows, neighbour rows `idx`), an edge joining two rows of the same `body`
    index only. Labels 0, 1, ... in the order of each piece's smallest row (union-find; a row without a list
    links only through the lists of others)."""
    n = body.shape[0]
    parent = np.arange(n)
    for i in range(off.shape[0] - 1):
        for k in range(off[i], off[i + 1]):
            j = idx[k]
            if body[i] != body[j]:
                continue
            ri, rj = _root(parent, i), _root(parent, j)
            if ri != rj:
                parent[max(ri, rj)] = min(ri, rj)  # the root of a piece is its smallest row
    labels = np.empty(n, dtype=np.int64)
    of_root = np.full(n, -1, dtype=np.int64)
    count = 0
    for i in range(n):
        r = _root(parent, i)
        if of_root[r] < 0:
            of_root[r] = count
            count += 1
        labels[i] = of_root[r]
    return labels


def find(x, h, body=None, n_query=None):
    """(labels, off, idx): the piece of each row of `x` (m) with smoothing lengths `h` (m), linking rows of the
    same `body` index (default: all one body) within the kernel support 2 h_ij (this module's docstring), and
    the neighbour lists of the first `n_query` rows (default all) that linked them. Rows at or beyond `n_query`
    link only through the lists of the queried rows."""
    x = np.ascontiguousarray(x, dtype=float)
    n = len(x)
    body = np.zeros(n, dtype=np.int64) if body is None else np.asarray(body, dtype=np.int64)
    n_query = n if n_query is None else int(n_query)
    off, idx = neighbours.build(x, np.asarray(h, dtype=float), np.arange(n), n_query)
    return components(off, idx, body), off, idx


def _pairs_across(x, h, tx, th) -> np.ndarray:
    """Rows of `x` with a row of `tx` within 2 h_ij."""
    n = len(x)
    if n == 0 or len(tx) == 0:
        return np.zeros(n, dtype=bool)
    xa = np.concatenate([x, tx])
    ha = np.concatenate([h, th])
    off, idx = neighbours.build(xa, ha, np.arange(len(xa)), n)
    rows = np.repeat(np.arange(n), np.diff(off))
    hit = np.zeros(n, dtype=bool)
    hit[rows[idx >= n]] = True
    return hit


@dataclass
class Pieces:
    """The projectile's pieces on a target (this module's rules). Rows: the projectile's particles first, then
    the target body's (none for a wall); pieces 0 .. n_pieces - 1 are the projectile's."""

    labels: np.ndarray  # (rows,) piece of each row; the target's rows -1 unless labelled (`label_target`)
    body: np.ndarray  # (rows,) 0 for the projectile, 1 for the target
    n_pieces: int  # the projectile's pieces
    mass: np.ndarray  # (n_pieces,) kg
    count: np.ndarray  # (n_pieces,) particles
    vcm: np.ndarray  # (n_pieces, d) centre-of-mass velocity relative to the target, m/s
    touching: np.ndarray  # (n_pieces,) bool: within the kernel support of the target
    free: np.ndarray  # (n_pieces,) bool: no particle interacts with the target
    stuck: np.ndarray  # (n_pieces,) bool: touching and slower than STUCK_SPEED v0 relative to the target
    # with `label_target` (else empty): the target body's pieces n_pieces, n_pieces + 1, ... as target piece 0, 1, ...
    target_mass: np.ndarray = None  # (n_target_pieces,) kg
    target_count: np.ndarray = None  # (n_target_pieces,) particles
    target_vcm: np.ndarray = None  # (n_target_pieces, d) centre-of-mass velocity relative to the whole target, m/s
    contacts: np.ndarray = None  # (k, 2) distinct (projectile piece, target piece) pairs with a pair within 2 h_ij

    @property
    def speed(self) -> np.ndarray:
        """|v_cm| relative to the target (m/s) of each piece."""
        return np.sqrt(np.einsum("ij,ij->i", self.vcm, self.vcm))


def pieces(x, v, m, h, target, v0: float, label_target: bool = False) -> Pieces:
    """The pieces of the projectile's particles (x m, v m/s, m kg, h m) on `target` (Wall or BodyTarget) hit at
    the impact speed `v0` (m/s): this module's finder and target rule. With `label_target`, the target body's
    particles are split into their own pieces too (labels n_pieces, ...; their masses, counts and velocities in
    `target_mass`, `target_count`, `target_vcm`, and which projectile piece touches which target piece in
    `contacts`)."""
    x, v, m, h = (np.asarray(a, dtype=float) for a in (x, v, m, h))
    n, dim = x.shape
    tx, th = target.particles(dim)
    nt = len(tx)
    body = np.concatenate([np.zeros(n, dtype=np.int64), np.ones(nt, dtype=np.int64)])
    if nt:
        labels, off, idx = find(np.concatenate([x, tx]), np.concatenate([h, th]), body, n + nt if label_target else n)
        rows = np.repeat(np.arange(n), np.diff(off[:n + 1]))
        touch_rows = np.zeros(n, dtype=bool)
        touch_rows[rows[idx[:off[n]] >= n]] = True  # a target row within 2 h_ij
        inter_rows = touch_rows
        if not label_target:
            labels[n:] = -1
    else:
        labels = find(x, h)[0]
        touch_rows, inter_rows = target.touching(x, h), target.interacting(x, h)
    lab = labels[:n]
    nf = int(lab.max()) + 1 if n else 0
    vrel = v - target.velocity(dim)
    mass = np.bincount(lab, weights=m, minlength=nf)
    mom = np.stack([np.bincount(lab, weights=m * vrel[:, a], minlength=nf) for a in range(dim)], axis=1)
    vcm = mom / mass[:, None]
    touching = np.zeros(nf, dtype=bool)
    touching[np.unique(lab[touch_rows])] = True
    free = np.ones(nf, dtype=bool)
    free[np.unique(lab[inter_rows])] = False
    out = Pieces(labels, body, nf, mass, np.bincount(lab, minlength=nf), vcm, touching, free,
                 np.zeros(nf, dtype=bool))
    out.stuck = touching & (out.speed < STUCK_SPEED * v0)
    out.target_mass, out.target_count = np.zeros(0), np.zeros(0, dtype=np.int64)
    out.target_vcm, out.contacts = np.zeros((0, dim)), np.zeros((0, 2), dtype=np.int64)
    if nt and label_target:
        tl = labels[n:] - nf
        nft = int(tl.max()) + 1
        tv = target.v - target.velocity(dim)
        out.target_mass = np.bincount(tl, weights=target.m, minlength=nft)
        out.target_count = np.bincount(tl, minlength=nft)
        out.target_vcm = np.stack([np.bincount(tl, weights=target.m * tv[:, a], minlength=nft)
                                   for a in range(dim)], axis=1) / out.target_mass[:, None]
        rows = np.repeat(np.arange(n + nt), np.diff(off))
        cross = (rows < n) & (idx >= n)
        pairs = np.column_stack([labels[rows[cross]], labels[idx[cross]] - nf]).astype(np.int64)
        out.contacts = np.unique(pairs, axis=0) if len(pairs) else pairs
    return out


def choose_target(scene: dict, projectile: int, name: str | None = None):
    """The target of the projectile (body index `projectile`): the body `name`, else the scene's [diagnostics]
    target, else the first wall, else the largest other body. Returns (Wall, None) or (None, body index); raises
    ConfigError for a name that is not another body, or a scene with no target."""
    from ..errors import ConfigError
    from .bodies import gid_range
    names = [b["name"] for b in scene["bodies"]]
    key = "--target" if name else "diagnostics.target"
    name = name or scene["diagnostics"].get("target") or None
    if scene["walls"] and name is None:
        w = scene["walls"][0]
        return Wall("xyz".index(w["axis"]), w["position"], 1.0 if w["side"] == "below" else -1.0), None
    others = [i for i in range(len(names)) if i != projectile]
    if name is not None:
        if name not in names or names.index(name) == projectile:
            raise ConfigError(f"{key} = {name!r}: allowed another body, {', '.join(names[i] for i in others)}")
        return None, names.index(name)
    if not others:
        raise ConfigError("outcome: the scene has no target (no [[walls]] and no second body)")
    return None, max(others, key=lambda i: np.subtract(*gid_range(scene, i)[::-1]))
