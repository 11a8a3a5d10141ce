"""Rigid planar walls as mirror ghosts (docs/PHYSICS.md: rigid walls).

Every particle (owned or halo ghost) closer than `reach` to a wall plane gets a mirror image across it:
x'_a = 2 c - x_a on the wall axis a; free-slip walls reflect the normal velocity (v'_a = -v_a), no-slip walls
reverse the whole velocity; any other vector field v'_a = -v_a, any tensor field T'_ab = s_a s_b T_ab with s = -1
on the wall axis (S among them); scalar fields are copied: a field's declared shape sets its rule.
Walls are taken in scene order and each one also mirrors the images made by the walls before it, so two
perpendicular walls (a channel in 3D, a corner) get the doubly reflected images their edge needs.
Mirror ids set bit 40 + k of the source id for wall k (gid + 2^(40+k)): unique also for images of images, so
neighbour order stays rank independent. Since reflection across a plane only moves a point away from a domain
on the particles' side, the mirrors a rank needs are images of particles it already holds (owned + halo).

Contact (default `adhesion = false`): a rigid target pushes and never pulls. The solver sums each wall's mirror
terms apart and keeps them only for a particle the wall pushes (normal acceleration a_n > 0, see
`mpisph.solver.pair_loop`); `adhesion = true` keeps every mirror term, so the target holds the body with the body's own
tensile strength (the symmetric two-body collision of seed 5.1.1). Optional Coulomb friction (`friction` = mu_f)
acts after each step on particles in contact: |dv_t| = min(|v_t|, mu_f a_n dt) against the sliding velocity, a_n
the wall's push (from its sinks; under the contact effect, on a free-slip wall, from its image pairs,
`mpisph.solver.power_meter.wall_pushed`). Under the contact effect a wall's `cohesion` c (Pa) adds the tangential
hold of a welded contact: a particle that has welded (p_peak >= weld_pressure) and lies within its own thickness
l = (m/rho)^(1/d) of the plane (the first layer) is held by the traction c on its area l^(d-1), on top of the
friction: |dv_t| = min(|v_t|, (mu_f a_n + c / (rho l)) dt) (Coulomb's law with cohesion, |tau| <= c + mu_f sigma_n).
A wall's `alpha` puts Monaghan-Gingold viscosity on the particles within reach of its mirrors (`viscosity =
"contact"`: the seed's rule, alpha on the target and on every particle interacting with it).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..fieldspec import MIRROR_COPY, MIRROR_TENSOR, MIRROR_VECTOR, shape_of
from .particles import FIELDS, Particles, row_views

GID_BIT = 40  # mirror ids: gid | 2^(GID_BIT + k) for wall k (global ids stay below 2^40)


class Walls:
    """Mirror-ghost generator for the scene's walls; `add` after the halo, `refresh` after each halo refresh."""

    def __init__(self, walls: list[dict], dim: int):
        self.walls = [("xyz".index(w["axis"]), float(w["position"]), w["side"] == "below", bool(w["slip"]))
                      for w in walls]
        #: per wall (axis, normal sign into the fluid, 1 if adhesive, contact alpha): read by the pair loop
        self.table = np.array([[a, 1.0 if below else -1.0, 1.0 if w.get("adhesion", False) else 0.0,
                                float(w.get("alpha", 0.0))]
                               for (a, _, below, _), w in zip(self.walls, walls)]).reshape(len(walls), 4)
        self.friction = np.array([float(w.get("friction", 0.0)) for w in walls])
        self.cohesion = np.array([float(w.get("cohesion", 0.0)) for w in walls])  # Pa
        #: True where a wall changes tangential velocities after the step (friction or a welded contact's hold)
        self.has_friction = bool((self.friction > 0).any() or (self.cohesion > 0).any())
        self.dim = dim
        self.stages: list[tuple[int, np.ndarray]] = []  # per wall: (first mirror row, source rows)
        self.wall_of = np.zeros(0, dtype=np.int8)  # per row of the last `add`: k for wall k's mirrors, else -1
        self._kinds: dict[tuple, np.ndarray] = {}  # refresh: (names, stage kinds) -> the kind of each view

    def __bool__(self) -> bool:
        return bool(self.walls)

    def add(self, p: Particles, reach: float) -> Particles:
        """Return `p` with mirror rows appended (after all existing rows), wall after wall."""
        q = p
        self.stages = []
        for k, (a, c, below, _) in enumerate(self.walls):
            d = q.x[:, a] - c if below else c - q.x[:, a]
            src = np.nonzero((d >= 0.0) & (d < reach))[0]  # only particles on the wall's fluid side
            start = len(q)
            q = Particles(q.dim, {name: np.concatenate([arr, arr[src]]) for name, arr in q.arrays.items()},
                          p.n_local)
            self.stages.append((start, src))
            self._transform(q, k, start, q.names)
        self.wall_of = np.full(len(q), -1, dtype=np.int8)
        for k, (start, src) in enumerate(self.stages):
            self.wall_of[start:start + len(src)] = k
        return q

    def apply_friction(self, p: Particles, wall_an: np.ndarray | None, dt: float,
                       weld_pressure: float = np.inf) -> None:
        """Coulomb friction with cohesion on owned rows in contact: v_t -= min(|v_t|, (mu_f a_n + c/(rho l)) dt)
        v_t/|v_t| (wall_an in m/s^2; c the wall's cohesion in Pa, on welded first-layer rows only, module doc)."""
        if wall_an is None or not self.has_friction:
            return
        n = p.n_local
        for k, (a, pos, below, _) in enumerate(self.walls):
            mu_f, coh = self.friction[k], self.cohesion[k]
            if mu_f <= 0.0 and coh <= 0.0:
                continue
            vt = p.v[:n].copy()
            vt[:, a] = 0.0
            speed = np.sqrt(np.einsum("ij,ij->i", vt, vt))
            cut = mu_f * wall_an[:, k] * dt
            touching = wall_an[:, k] > 0.0
            if coh > 0.0:
                thick = (p.m[:n] / p.rho[:n]) ** (1.0 / self.dim)  # l (m)
                gap = p.x[:n, a] - pos if below else pos - p.x[:n, a]
                held = (p.p_peak[:n] >= weld_pressure) & (gap >= 0.0) & (gap < thick)
                cut = cut + np.where(held, coh / (p.rho[:n] * thick), 0.0) * dt
                touching = touching | held
            scale = np.where(speed > cut, 1.0 - cut / np.where(speed > 0, speed, 1.0), 0.0)
            p.v[:n][touching] -= (vt * (1.0 - scale)[:, None])[touching]

    def keep_inside(self, p: Particles, n: int) -> int:
        """Reflect owned rows 0..n-1 that crossed a wall plane back to its fluid side, specularly: x_a -> 2 c - x_a,
        v_a -> -v_a (kinetic energy unchanged). The mirror force vanishes as a particle nears the plane (the
        kernel gradient goes to 0 with r), so a fast particle can otherwise pass the wall and never come back.
        Returns the number of reflections (reported in summary.json)."""
        count = 0
        for a, c, below, _ in self.walls:
            count += _reflect_crossed(p.x, p.v, n, a, c, below)
        return count

    def refresh(self, p: Particles, names, arrays=()) -> None:
        """Recompute the mirror rows of the named fields from their (already refreshed) sources; `arrays`:
        (name, array, shape) triples of further float64 arrays with one row per row of `p` (the solver's stage
        arrays), shape a `mpisph.fieldspec.Shape` or its name: a scalar is copied, a vector reflected on the wall
        axis, a tensor T'_ab = s_a s_b T_ab (`Shape.mirror`)."""
        names = tuple(names)
        arrays = tuple((name, a, shape_of(kind, f"walls: array {name!r}: kind")) for name, a, kind in arrays)
        extra = row_views(arrays, len(p), "walls")
        views = p.float_row_views(names) if names else ()
        if views is not None:  # one numba pass per wall: copy and reflect (`_mirror_rows`)
            if views or extra:
                self._mirror(views + extra, names, arrays, p.dim)
            return
        if extra:
            self._mirror(extra, (), arrays, p.dim)
        for k, (start, src) in enumerate(self.stages):
            if len(src) == 0:
                continue
            for name in names:
                arr = p.arrays[name]
                arr[start:start + len(src)] = arr[src]
            self._transform(p, k, start, names)

    def _mirror(self, views: tuple, names: tuple, arrays: tuple, dim: int) -> None:
        """Mirror rows of the (n, w) float64 `views` (the fields `names`, then the stage `arrays`) from their
        sources, wall after wall, each by its rule (`mirror_kind`, the arrays' `Shape.mirror`)."""
        key = (names, tuple(kind for _, _, kind in arrays))
        kind_arr = self._kinds.get(key)
        if kind_arr is None:
            kinds = [mirror_kind(k) for k in names] + [kind.mirror for _, _, kind in arrays]
            kind_arr = self._kinds[key] = np.array(kinds, dtype=np.int64)
        for k, (start, src) in enumerate(self.stages):
            if len(src):
                a, c, _, slip = self.walls[k]
                _mirror_rows(views, kind_arr, src, start, a, 2.0 * c, slip, dim)

    def _transform(self, p: Particles, k: int, start: int, names) -> None:
        a, c, _, slip = self.walls[k]
        rows = slice(start, start + len(self.stages[k][1]))
        if "x" in names:
            p.x[rows, a] = 2.0 * c - p.x[rows, a]
        if "v" in names:
            if slip:
                p.v[rows, a] = -p.v[rows, a]
            else:
                p.v[rows] = -p.v[rows]
        for name in names:  # the other vectors and the tensors by their declared shape (`Shape.reflect`)
            if name not in ("x", "v") and name in FIELDS:
                FIELDS[name].shape.reflect(p.arrays[name], rows, a)
        if "gid" in names:
            p.gid[rows] += 1 << (GID_BIT + k)


@njit(cache=True)
def _reflect_crossed(x, v, n, axis, c, below):
    """Rows 0..n-1 with x_a on the far side of the plane x_a = c: x_a -> 2 c - x_a, v_a -> -v_a. Returns how many."""
    count = 0
    for i in range(n):
        if (x[i, axis] < c) if below else (x[i, axis] > c):
            x[i, axis] = 2.0 * c - x[i, axis]
            v[i, axis] = -v[i, axis]
            count += 1
    return count


#: how a mirror row follows its source (`_mirror_rows`): the position and the velocity by the wall's own rules;
#: any other array by its shape (`mpisph.fieldspec.Shape.mirror`: a scalar copied, a vector and a tensor reflected
#: as true ones), the stage arrays by their declared shape, the fields by their FieldSpec's
COPY, POSITION, VELOCITY, STRESS, VECTOR = MIRROR_COPY, 1, 2, MIRROR_TENSOR, MIRROR_VECTOR


def mirror_kind(name: str) -> int:
    """How the mirror row of field `name` follows its source: the position and the velocity by the wall's rules,
    any other field by its declared shape (`mpisph.solver.particles.FIELDS`); `_transform` spells out the same rules in
    numpy."""
    if name == "x":
        return POSITION
    if name == "v":
        return VELOCITY
    return FIELDS[name].shape.mirror if name in FIELDS else COPY


@njit(cache=True)
def _mirror_rows(views, kinds, src, start, axis, two_c, slip, dim):
    """Rows start + r of each (n, w) float64 view = its rows src[r], reflected on the wall axis by kind: a position
    x'_a = 2 c - x_a; a velocity v'_a = -v_a (free slip) or v' = -v (no slip); a vector v'_a = -v_a; a stress
    S'_ab = s_a s_b S_ab with s = -1 on the axis; any other field copied. The same IEEE operations as
    `Walls._transform`."""
    j = 0
    for v in views:
        kind = kinds[j]
        j += 1
        for r in range(src.shape[0]):
            i, o = src[r], start + r
            for c in range(v.shape[1]):
                v[o, c] = v[i, c]
            if kind == POSITION:
                v[o, axis] = two_c - v[i, axis]
            elif kind == VELOCITY:
                if slip:
                    v[o, axis] = -v[i, axis]
                else:
                    for c in range(v.shape[1]):
                        v[o, c] = -v[i, c]
            elif kind == VECTOR:
                v[o, axis] = -v[i, axis]
            elif kind == STRESS:
                for a in range(dim):
                    for b in range(dim):
                        if (a == axis) != (b == axis):
                            v[o, a * dim + b] = -v[i, a * dim + b]
