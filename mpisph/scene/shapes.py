"""Body shapes and lattices: the one place that knows what a scene body's `shape` and `lattice` mean.

For each shape (sphere and box in 3D; circle, rectangle and ring in 2D) a `Shape` in `SHAPES` gives its scene
keys and their checks, its lattice points, volume (area in 2D, m^d), material extent, the region the gap to
another body is measured on, and its particle count estimated without building the lattice. Module functions take
a resolved body spec (`mpisph.scene.reader`) and ask the body's shape.

Lattices (`LATTICES`): 'cubic' (square in 2D, simple cubic in 3D; cell volume dx^d), 'triangular' (2D: rows
sqrt(3)/2 dx apart, odd rows shifted by dx / 2; cell area sqrt(3)/2 dx^2) and, for spheres and circles only,
'shells' (concentric shells one spacing apart, `shell_points`: a round surface without the cubic lattice's
polar facets; its cell volume is dx^d on average, each point's own given with the points). On the cubic and the
triangular lattice the nearest neighbours lie one spacing away (triangular: within a row, and
sqrt((dx/2)^2 + (sqrt(3)/2 dx)^2) = dx to the next rows). Points sit at the body's centre plus lattice vectors, so
round bodies are symmetric about their centre; a lattice is built on the box of the shape's half extents and
carved to the shape (round shapes strictly inside the radius), then
put in lexicographic order of position.

Material extent: each lattice point stands for a cell of one spacing, so a body's material ends half a spacing
beyond its outermost lattice points. A box or rectangle is carved along the axes, so its material extent is exact
(the outermost lattice point inside `size` / 2 plus half a spacing, per axis: `material_half`). A sphere, circle
or ring is taken as the ball (annulus) of its radii, its material surface within half a spacing of it (`band`).
Distances in m; a relative round-off of 1e-9 is allowed wherever a lattice point is compared with a length.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

#: round-off (relative, in spacings) allowed where a lattice point meets a length
EPS = 1e-9
#: the scene keys (with their defaults) that the shapes read; every body has them (`mpisph.scene.reader.BODY_SCHEMA`)
KEYS = {"radius": 0.0, "inner_radius": 0.0, "size": None}
#: those of KEYS that are lengths (m) on every body, whatever its shape
LENGTH_KEYS = ("radius", "inner_radius")


# ---- lattices --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Lattice:
    """A lattice kind: the dimensions it exists in and its nearest-neighbour distance (in spacings)."""
    name: str
    dims: tuple[int, ...]
    nearest: float = 1.0

    def row(self, dx: float) -> float:
        """Distance (m) between lattice rows along the last axis."""
        return dx * math.sqrt(3.0) / 2.0 if self.name == "triangular" else dx

    def cell(self, dx: float, dim: int) -> float:
        """Volume (m^3; m^2 in 2D) per lattice point."""
        return dx * self.row(dx) if self.name == "triangular" else dx ** dim

    def grid(self, half: np.ndarray, dx: float) -> np.ndarray:
        """The lattice's points (n, dim) within the box |x_a| <= half_a (round-off EPS), centred on the origin."""
        if self.name == "triangular":
            dy = self.row(dx)
            rows = []
            ny = steps(half[1], dy)
            for j in range(-ny, ny + 1):
                off = 0.5 * dx if j % 2 else 0.0
                nx = steps(half[0] + off, dx) + 1
                xs = np.arange(-nx, nx + 1) * dx + off
                rows.append(np.column_stack([xs, np.full(len(xs), j * dy)]))
            return np.concatenate(rows)
        n = [steps(hh, dx) for hh in half]
        grids = np.meshgrid(*[np.arange(-k, k + 1) * dx for k in n], indexing="ij")
        return np.column_stack([g.ravel() for g in grids])

    def within(self, radius: float, dim: int) -> int:
        """Lattice points other than the origin strictly within `radius` spacings of it (at spacing 1)."""
        k = math.ceil(radius) + 1
        g = np.arange(-k, k + 1, dtype=float)
        if self.name == "triangular":
            j, i = np.meshgrid(g, g, indexing="ij")
            pts = [i + 0.5 * (j % 2), j * math.sqrt(3.0) / 2.0]
        else:
            pts = np.meshgrid(*[g] * dim, indexing="ij")
        r2 = sum(c * c for c in pts)
        return int((r2 < radius * radius).sum()) - 1


LATTICES = {"cubic": Lattice("cubic", (2, 3)), "triangular": Lattice("triangular", (2,)),
            "shells": Lattice("shells", (2, 3))}
#: the shapes a lattice kind can fill (the others fill every shape)
LATTICE_SHAPES = {"shells": ("sphere", "circle")}
GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))  # rad: the Fibonacci sphere's turn from one point to the next


def shell_count(radius: float, dx: float) -> int:
    """The shells of a ball of `radius` at spacing dx (m): round(radius / dx), at least 1."""
    return max(1, int(math.floor(radius / dx + 0.5)))


def shell_points(radius: float, dx: float, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """A ball of `radius` (m) as concentric shells (the 'shells' lattice): K = round(radius / dx) shells of
    thickness t = radius / K at radii r_k = (k + 1/2) t, shell k holding N_k = round(4 pi r_k^2 / t^2) points
    (3D; a Fibonacci sphere, z_i = 1 - (2 i + 1) / N_k, turning by the golden angle) or round(2 pi r_k / t)
    (2D, evenly spaced), each standing for an equal share of its shell's volume (m^3; m^2 in 2D), returned per
    point. The outermost points lie t / 2 inside the radius on every side, so the material surface is the sphere's
    to second order in t / radius (a cubic lattice carved to a sphere leaves a flat facet of radius ~sqrt(2 R dx)
    at each pole: docs/VALIDATION.md, "The elastic contact against Hertz")."""
    k_shells = shell_count(radius, dx)
    t = radius / k_shells
    pts, cells = [], []
    for k in range(k_shells):
        r = (k + 0.5) * t
        if dim == 3:
            n = max(1, round(4.0 * math.pi * r * r / (t * t)))
            z = 1.0 - (2.0 * np.arange(n) + 1.0) / n
            ring = np.sqrt(np.maximum(0.0, 1.0 - z * z))  # the unit sphere's radius about the axis at z
            turn = GOLDEN_ANGLE * np.arange(n)
            unit = np.column_stack([ring * np.cos(turn), ring * np.sin(turn), z])
            shell = 4.0 / 3.0 * math.pi * ((k + 1) ** 3 - k ** 3) * t ** 3
        else:
            n = max(1, round(2.0 * math.pi * r / t))
            a = 2.0 * math.pi * (np.arange(n) + 0.5) / n
            unit = np.column_stack([np.cos(a), np.sin(a)])
            shell = math.pi * ((k + 1) ** 2 - k ** 2) * t ** 2
        pts.append(r * unit)
        cells.append(np.full(n, shell / n))
    return np.concatenate(pts), np.concatenate(cells)


def steps(length: float, dx: float) -> int:
    """Whole spacings within `length` (round-off EPS): a lattice over |x| <= length has indices -k..k."""
    return int(math.floor(length / dx + EPS))


def lattice_names(dim: int) -> tuple[str, ...]:
    """The lattice kinds allowed in `dim` dimensions."""
    return tuple(n for n, lat in LATTICES.items() if dim in lat.dims)


def lattice_of(body: dict) -> Lattice:
    return LATTICES[body["lattice"]]


def cell_volume(body: dict, dim: int) -> float:
    """Volume (m^3; m^2 in 2D) per lattice point of `body` (on shells, the mean: t^d, t the shell thickness)."""
    if body["lattice"] == "shells":
        return (body["radius"] / shell_count(body["radius"], body["spacing"])) ** dim
    return lattice_of(body).cell(body["spacing"], dim)


def row_pitch(body: dict) -> float:
    """Distance (m) between the body's lattice rows along the last axis."""
    return lattice_of(body).row(body["spacing"])


# ---- regions and gaps ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Region:
    """A body's geometric region: kind 'ball' (radius), 'ring' (radius, inner) or 'box' (half extents), in m."""
    kind: str
    center: np.ndarray
    radius: float = 0.0
    inner: float = 0.0
    half: np.ndarray | None = None


def _farthest(s: Region, point: np.ndarray) -> float:
    """Largest distance (m) from `point` to a point of `s`."""
    if s.kind == "box":
        return float(np.linalg.norm(np.abs(s.center - point) + s.half))
    return float(np.linalg.norm(s.center - point)) + s.radius


def gap(a: Region, b: Region) -> float:
    """Signed distance (m) between two regions: > 0 apart, < 0 overlapping by about -gap."""
    if a.kind == "ring":
        outer = gap(Region("ball", a.center, radius=a.radius), b)
        if outer >= 0:
            return outer
        hole = a.inner - _farthest(b, a.center)  # >= 0: b lies in the ring's hole
        return hole if hole >= 0 else max(outer, hole)
    if b.kind == "ring":
        return gap(b, a)
    if a.kind == "ball" and b.kind == "ball":
        return float(np.linalg.norm(a.center - b.center)) - a.radius - b.radius
    if a.kind == "ball":
        a, b = b, a
    # a is a box; b a box (Minkowski sum of the two boxes against b's centre) or a ball (box distance - radius)
    half = a.half + (b.half if b.kind == "box" else 0.0)
    q = np.abs(b.center - a.center) - half
    box = float(np.linalg.norm(np.maximum(q, 0.0))) + min(float(q.max()), 0.0)
    return box - (b.radius if b.kind == "ball" else 0.0)


def ball_volume(radius: float, dim: int) -> float:
    """Volume (m^3) of a ball in 3D, area (m^2) of a disc in 2D."""
    return 4.0 / 3.0 * math.pi * radius ** 3 if dim == 3 else math.pi * radius ** 2


# ---- the shapes ------------------------------------------------------------------------------------------------
class Shape:
    """What a body's shape adds to its spec. `kind`: its region's kind ('ball', 'ring' or 'box'); `vectors`: its
    keys that are lists of dim lengths (the scene checks them as such before `check`)."""
    kind = ""
    vectors: tuple[str, ...] = ()

    def __init__(self, name: str, dim: int):
        self.name, self.dim = name, dim

    def check(self, b: dict, where: str) -> None:
        """Raise a one-line ConfigError where the shape's keys of body `b` (named `where`) are out of range."""

    def half_box(self, b: dict) -> np.ndarray:
        """Half extents (m) of the box the lattice is built on before carving."""
        return np.array([b["radius"]] * self.dim)

    def inside(self, b: dict, pts: np.ndarray, half: np.ndarray) -> np.ndarray:
        """Which lattice points (relative to the centre) the shape keeps."""
        raise NotImplementedError

    def volume(self, b: dict) -> float:
        """Geometric volume (m^3; area m^2 in 2D)."""
        raise NotImplementedError

    def material_half(self, b: dict) -> np.ndarray:
        """Half extents (m) of the material's bounding box along each axis (round shapes: the radius)."""
        return np.full(self.dim, float(b["radius"]))

    def region(self, b: dict) -> Region:
        raise NotImplementedError

    def band(self, b: dict) -> float:
        """How far (m) the material surface may lie from `region`: half a spacing (round shapes)."""
        return 0.5 * b["spacing"]

    def half_width(self, b: dict) -> float:
        """Half the body's largest width (m): the radius of a round body."""
        return b["radius"]

    def estimated_count(self, b: dict) -> float:
        """Particle count without building the lattice: the volume over the volume per lattice point."""
        return self.volume(b) / cell_volume(b, self.dim)


class Ball(Shape):
    """A sphere (3D) or circle (2D) of `radius`, carved strictly inside it."""
    kind = "ball"

    def check(self, b, where):
        if not b["radius"] > b["spacing"]:
            raise ConfigError(f"{where}.radius = {b['radius']!r}: must be > spacing = {b['spacing']} (m)")

    def inside(self, b, pts, half):
        # strictly inside: a sphere carved at an integer radius would otherwise keep a lone particle at each
        # pole, which a mirror wall pushes through itself (its kernel gradient vanishes at the wall)
        return np.einsum("ij,ij->i", pts, pts) < (b["radius"] * (1 - EPS)) ** 2

    def volume(self, b):
        return ball_volume(b["radius"], self.dim)

    def region(self, b):
        return Region("ball", np.asarray(b["center"], dtype=float), radius=b["radius"])


class Ring(Ball):
    """A 2D annulus of outer `radius` and `inner_radius`, both radii included."""
    kind = "ring"

    def check(self, b, where):
        super().check(b, where)
        if not 0 < b["inner_radius"] < b["radius"]:
            raise ConfigError(f"{where}.inner_radius = {b['inner_radius']!r}: allowed 0 < inner_radius < radius")

    def inside(self, b, pts, half):
        r2 = np.einsum("ij,ij->i", pts, pts)
        return (r2 <= b["radius"] ** 2 * (1 + EPS)) & (r2 >= b["inner_radius"] ** 2 * (1 - EPS))

    def volume(self, b):
        return math.pi * (b["radius"] ** 2 - b["inner_radius"] ** 2)

    def region(self, b):
        return Region("ring", np.asarray(b["center"], dtype=float), radius=b["radius"], inner=b["inner_radius"])


class Box(Shape):
    """A box (3D) or rectangle (2D) of edges `size`, axis-aligned, its lattice carved along the axes."""
    kind = "box"
    vectors = ("size",)

    def check(self, b, where):
        if min(b["size"]) <= b["spacing"]:
            raise ConfigError(f"{where}.size = {b['size']!r}: every edge must exceed spacing = {b['spacing']} (m)")

    def half_box(self, b):
        return 0.5 * np.array(b["size"])

    def inside(self, b, pts, half):
        return np.all(np.abs(pts) <= half * (1 + EPS), axis=1)

    def volume(self, b):
        return math.prod(b["size"])

    def material_half(self, b):
        """Per axis: the outermost lattice point inside size / 2, plus half a spacing (exact for a box)."""
        dx = b["spacing"]
        half = 0.5 * np.asarray(b["size"], dtype=float)
        if b["lattice"] == "triangular":  # rows dy apart; odd rows shifted by dx / 2
            dy = row_pitch(b)
            ny = steps(half[1], dy)
            step = 0.5 * dx if ny >= 1 else dx
            return np.array([steps(half[0], step) * step + 0.5 * dx, (ny + 0.5) * dy])
        return (np.array([steps(h, dx) for h in half], dtype=float) + 0.5) * dx

    def region(self, b):
        return Region("box", np.asarray(b["center"], dtype=float), half=self.material_half(b))

    def band(self, b):
        return 0.0

    def half_width(self, b):
        return 0.5 * max(b["size"])

    def estimated_count(self, b):
        """Exact, lattice row by row (no lattice built)."""
        dx = b["spacing"]
        half = 0.5 * np.asarray(b["size"], dtype=float)
        if b["lattice"] == "triangular":  # rows dy apart, odd rows shifted by dx / 2
            ny = steps(half[1], row_pitch(b))
            a = half[0] / dx
            even = 2 * (ny // 2) + 1
            return float(even * (2 * math.floor(a + EPS) + 1) + (2 * ny + 1 - even) * 2 * math.floor(a + 0.5 + EPS))
        return float(np.prod(2 * np.floor(half / dx + EPS) + 1))


#: every shape a body may have, by its scene name (in the order the scene's errors list them)
SHAPES: dict[str, Shape] = {s.name: s for s in (Ball("circle", 2), Box("rectangle", 2), Ring("ring", 2),
                                                  Ball("sphere", 3), Box("box", 3))}


def names(dim: int) -> tuple[str, ...]:
    """The shapes allowed in `dim` dimensions."""
    return tuple(n for n, s in SHAPES.items() if s.dim == dim)


def of(body: dict) -> Shape:
    """The shape of a body spec."""
    return SHAPES[body["shape"]]


# ---- per body ------------------------------------------------------------------------------------------------
def lattice_points(body: dict, dim: int) -> tuple[np.ndarray, float | np.ndarray]:
    """Points (n, dim) of `body` relative to its centre, in lexicographic order, and the volume per point (one
    number, or one per point for the 'shells' lattice)."""
    if body["lattice"] == "shells":
        pts, cells = shell_points(body["radius"], body["spacing"], dim)
        order = np.lexsort(pts.T[::-1])
        return pts[order], cells[order]
    shape = of(body)
    half = shape.half_box(body)
    pts = lattice_of(body).grid(half, body["spacing"])
    pts = pts[shape.inside(body, pts, half)]
    # a canonical order (lexicographic in position) so that gids do not depend on how the lattice was built
    order = np.lexsort(pts.T[::-1])
    return pts[order], cell_volume(body, dim)


def count(body: dict, dim: int) -> int:
    """The body's particle count (its lattice built)."""
    return len(lattice_points(body, dim)[0])


def estimated_count(body: dict, dim: int) -> float:
    """The body's particle count estimated without building its lattice (exact for boxes, volume / cell else)."""
    return of(body).estimated_count(body)


def volume(body: dict) -> float:
    return of(body).volume(body)


def region(body: dict) -> Region:
    """The material region of a resolved body spec."""
    return of(body).region(body)


def band(body: dict) -> float:
    """How far (m) the material surface may lie from `region`: half a spacing for round bodies, 0 for boxes."""
    return of(body).band(body)


def extent(body: dict, axis: int) -> tuple[float, float]:
    """Lowest and highest coordinate (m) of the body's material along `axis`."""
    half = of(body).material_half(body)[axis]
    c = np.asarray(body["center"], dtype=float)
    return float(c[axis] - half), float(c[axis] + half)


def body_gap(a: dict, b: dict) -> float:
    """Signed distance (m) between the regions of two bodies (> 0 apart)."""
    return gap(region(a), region(b))


def plane_gap(body: dict, axis: int, position: float, side: str) -> float:
    """Distance (m) from the plane x_axis = position (solid on `side`: 'below' or 'above') to the body's
    material extent; < 0 where the body reaches into the solid."""
    sign = 1.0 if side == "below" else -1.0
    return float((body["center"][axis] - position) * sign - of(body).material_half(body)[axis])


def half_width(body: dict) -> float:
    """Half the body's largest width (m): the radius of a sphere, circle or ring, half a box's largest edge."""
    return of(body).half_width(body)


def ball_radius(body: dict) -> float | None:
    """The radius (m) of a sphere or circle, None for other shapes (or no radius)."""
    return body["radius"] if of(body).kind == "ball" and body["radius"] > 0 else None
