"""Initial particle sets of the scene's bodies: lattices carved to spheres, circles, rings, boxes, rectangles.

Lattices: 'cubic' (square in 2D, simple cubic in 3D, cell volume dx^d) and 'triangular' (2D, cell area
sqrt(3)/2 dx^2). Particle mass m = rho_init * cell volume (kg, or kg/m in 2D), h = h_over_dx * dx (m).
Lattice points sit at centre + integer multiples of the spacing, so round bodies are symmetric about their
centre. Global ids are assigned in body order, then lattice order: independent of the rank count.
"""
from __future__ import annotations

import math

import numpy as np

from .materials import reference_density


def lattice_points(body: dict, dim: int) -> tuple[np.ndarray, float]:
    """Points (n, dim) of `body` relative to its centre, and the volume (area in 2D) per point."""
    dx = body["spacing"]
    shape = body["shape"]
    if shape in ("sphere", "circle", "ring"):
        half = np.array([body["radius"]] * dim)
    else:
        half = 0.5 * np.array(body["size"])
    if body["lattice"] == "triangular":
        dy = dx * math.sqrt(3.0) / 2.0
        ny = int(math.floor(half[1] / dy + 1e-9))
        rows = []
        for j in range(-ny, ny + 1):
            off = 0.5 * dx if j % 2 else 0.0
            nx = int(math.floor((half[0] + off) / dx + 1e-9)) + 1
            xs = np.arange(-nx, nx + 1) * dx + off
            rows.append(np.column_stack([xs, np.full(len(xs), j * dy)]))
        pts = np.concatenate(rows)
        cell = dx * dy
    else:
        n = [int(math.floor(hh / dx + 1e-9)) for hh in half]
        grids = np.meshgrid(*[np.arange(-k, k + 1) * dx for k in n], indexing="ij")
        pts = np.column_stack([g.ravel() for g in grids])
        cell = dx ** dim
    if shape in ("sphere", "circle"):
        # strictly inside: a sphere carved at an integer radius would otherwise keep a lone particle at each
        # pole, which a mirror wall pushes through itself (its kernel gradient vanishes at the wall)
        keep = np.einsum("ij,ij->i", pts, pts) < (body["radius"] * (1 - 1e-9)) ** 2
    elif shape == "ring":
        r2 = np.einsum("ij,ij->i", pts, pts)
        keep = (r2 <= body["radius"] ** 2 * (1 + 1e-9)) & (r2 >= body["inner_radius"] ** 2 * (1 - 1e-9))
    else:
        keep = np.all(np.abs(pts) <= half * (1 + 1e-9), axis=1)
    pts = pts[keep]
    # a canonical order (lexicographic in position) so that gids do not depend on how the lattice was built
    order = np.lexsort(pts.T[::-1])
    return pts[order], cell


def body_boundary_flags(body: dict, rel: np.ndarray) -> np.ndarray:
    """1 for particles within boundary_bottom of the lowest face or boundary_sides of the side faces (seed 4.1)."""
    flags = np.zeros(len(rel), dtype=np.int8)
    if body["boundary_bottom"] <= 0 and body["boundary_sides"] <= 0:
        return flags
    lo = rel.min(axis=0)
    hi = rel.max(axis=0)
    up = rel.shape[1] - 1
    if body["boundary_bottom"] > 0:
        flags |= (rel[:, up] < lo[up] + body["boundary_bottom"]).astype(np.int8)
    if body["boundary_sides"] > 0:
        for a in range(up):
            flags |= (rel[:, a] < lo[a] + body["boundary_sides"]).astype(np.int8)
            flags |= (rel[:, a] > hi[a] - body["boundary_sides"]).astype(np.int8)
    return flags


def initial_velocity(body: dict, rel: np.ndarray) -> np.ndarray:
    """v = v_body + omega x r (m/s); in 2D omega is the z component (rad/s)."""
    v = np.tile(np.asarray(body["velocity"], dtype=float), (len(rel), 1))
    om = body["angular_velocity"]
    if rel.shape[1] == 2:
        v[:, 0] += -om * rel[:, 1]
        v[:, 1] += om * rel[:, 0]
    else:
        v += np.cross(np.asarray(om, dtype=float), rel)
    return v


def build_bodies(scene: dict):
    """Positions, velocities, masses, h, density, material index, boundary flag, rigid-body index and
    piece (the body's index in the scene) of all bodies."""
    dim = scene["scene"]["dim"]
    mat_names = list(scene["materials"])
    hdx = scene["numerics"]["h_over_dx"]
    out = {k: [] for k in ("x", "v", "m", "h", "rho", "mat", "boundary", "body", "piece")}
    for ib, b in enumerate(scene["bodies"]):
        rel, cell = lattice_points(b, dim)
        if len(rel) == 0:
            raise ValueError(f"bodies.{b['name']}: no lattice point inside the shape (spacing too large)")
        mat = scene["materials"][b["material"]]
        rho0 = reference_density(mat)
        n = len(rel)
        out["x"].append(rel + np.asarray(b["center"]))
        out["v"].append(initial_velocity(b, rel))
        out["m"].append(np.full(n, rho0 * cell))
        out["h"].append(np.full(n, hdx * b["spacing"]))
        out["rho"].append(np.full(n, rho0))
        out["mat"].append(np.full(n, mat_names.index(b["material"]), dtype=np.int32))
        out["boundary"].append(body_boundary_flags(b, rel))
        out["body"].append(np.full(n, ib if mat["rigid"] else -1, dtype=np.int32))
        out["piece"].append(np.full(n, ib, dtype=np.int32))
    return {k: np.concatenate(v) for k, v in out.items()}
