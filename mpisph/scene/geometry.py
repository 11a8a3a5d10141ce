"""Initial particle sets of the scene's bodies: each body's lattice (`mpisph.scene.shapes`: points carved to its
shape, and the volume per point) placed at its centre, with its velocity, mass, h, density and flags.

Particle mass m = rho_init * cell volume (kg, or kg/m in 2D), h = h_over_dx * dx (m). Global ids are assigned
in body order, then lattice order: independent of the rank count. A truncated body (`keep_radius`) keeps the lattice
points within that distance of `keep_center`, and holds fixed those within `keep_rim` of the cut (`kept`).
"""
from __future__ import annotations

import numpy as np

from ..materials import reference_density
from .shapes import lattice_points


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


def kept(body: dict, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """A truncated body (`keep_radius` > 0): which of its lattice points at positions x (m) it keeps, those within
    keep_radius of keep_center, and which of the kept ones are held fixed (boundary flag 1), those farther than
    keep_radius - keep_rim: the rim stands for the rest of the body, which is not built. (mask, rim, distance to
    keep_center in m) over x; the distance is None for a whole body."""
    if body["keep_radius"] <= 0:
        return np.ones(len(x), dtype=bool), np.zeros(len(x), dtype=bool), None
    d = np.linalg.norm(x - np.asarray(body["keep_center"]), axis=1)
    keep = d <= body["keep_radius"]
    rim = keep & (d > body["keep_radius"] - body["keep_rim"]) if body["keep_rim"] > 0 else np.zeros(len(x), bool)
    return keep, rim, d


#: the sponge's peak damping rate in units of c / w (c the material's bulk sound speed sqrt(K0 / rho), w the layer's
#: width): with gamma = gamma_max s^2 over the layer (s from 0 at its inner edge to 1 at the rim) a wave crossing it
#: and back keeps exp(-2 int gamma dx / c) = exp(-2 SPONGE_STRENGTH / 3) = 1.8 % of its amplitude
SPONGE_STRENGTH = 6.0


def sponge_rates(body: dict, mat: dict, d: np.ndarray | None, rho: np.ndarray) -> np.ndarray:
    """Damping rates (1/s) of a truncated body's sponge (`keep_sponge` w > 0): gamma = SPONGE_STRENGTH (c / w) s^2
    for the particles between keep_radius - keep_rim - w and the rim, s their depth into the layer over w (d: their
    distances to keep_center, m, from `kept`), c = sqrt(K0 / rho); 0 elsewhere. After each step a particle's velocity is multiplied by exp(-gamma dt)
    (`mpisph.solver.simulation.Simulation.advance`): the layer takes the impact's wave out instead of the rigid rim
    reflecting it."""
    w = body["keep_sponge"]
    if d is None or w <= 0:
        return np.zeros(len(rho))
    s = np.clip((d - (body["keep_radius"] - body["keep_rim"] - w)) / w, 0.0, 1.0)
    return SPONGE_STRENGTH * np.sqrt(mat["K0"] / rho) / w * s * s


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


def phi_field(body: dict, mat: dict):
    """The body's initial filling-factor field (`mpisph.scene.initial_fields`), or None for a homogeneous body."""
    from .initial_fields import GaussianField, GridField
    if body["phi_std"] > 0:
        return GaussianField(mat["phi0"], body["phi_std"], body["phi_correlation_length"], body["phi_seed"])
    if body["phi_file"]:
        return GridField.load(body["phi_file"])
    return None


#: the range an initial filling factor is clipped to: (phi1, and a hair below 1), phi1 the random-packing limit of
#: the compressive curve (seed eq. 10) below which the dust has no compaction history to start from
PHI_MAX = 0.99


def initial_density(body: dict, mat: dict, x: np.ndarray) -> np.ndarray:
    """Initial density (kg/m^3) at the body's positions x (m): the material's reference density, or phi(x) rho_s
    of the body's filling-factor field, clipped to [phi1, PHI_MAX] (a warning counts the clipped particles)."""
    field = phi_field(body, mat)
    if field is None:
        return np.full(len(x), reference_density(mat))
    from .initial_fields import clip
    phi, n_clipped = clip(field.value(x), mat["phi1"], PHI_MAX)
    if n_clipped:
        import warnings

        from ..errors import SceneWarning
        warnings.warn(f"bodies.{body['name']}: {n_clipped} of {len(x)} particles' initial filling factor clipped to "
                      f"[phi1 = {mat['phi1']:g}, {PHI_MAX:g}]", SceneWarning, stacklevel=2)
    return phi * mat["rho_s"]


def build_bodies(scene: dict):
    """Positions, velocities, masses, h, density, material index, boundary flag, rigid-body index, piece (the
    body's index in the scene) and sponge damping rate of all bodies."""
    dim = scene["scene"]["dim"]
    mat_names = list(scene["materials"])
    hdx = scene["numerics"]["h_over_dx"]
    out = {k: [] for k in ("x", "v", "m", "h", "rho", "mat", "boundary", "body", "piece", "sponge_rate")}
    for ib, b in enumerate(scene["bodies"]):
        rel, cell = lattice_points(b, dim)
        if len(rel) == 0:
            raise ValueError(f"bodies.{b['name']}: no lattice point inside the shape (spacing too large)")
        mat = scene["materials"][b["material"]]
        x = rel + np.asarray(b["center"])
        keep, rim, dist = kept(b, x)
        if not keep.any():
            raise ValueError(f"bodies.{b['name']}: no lattice point within keep_radius = {b['keep_radius']:g} m of "
                             f"keep_center {list(b['keep_center'])}")
        flags = body_boundary_flags(b, rel)[keep] | rim[keep].astype(np.int8)  # the whole body's faces, then the rim
        rel, x = rel[keep], x[keep]
        n = len(rel)
        rho = initial_density(b, mat, x)
        out["x"].append(x)
        out["v"].append(initial_velocity(b, rel))
        out["m"].append(rho * cell)
        out["h"].append(np.full(n, hdx * b["spacing"]))
        out["rho"].append(rho)
        out["mat"].append(np.full(n, mat_names.index(b["material"]), dtype=np.int32))
        out["boundary"].append(flags)
        out["body"].append(np.full(n, ib if mat["rigid"] else -1, dtype=np.int32))
        out["piece"].append(np.full(n, ib, dtype=np.int32))
        out["sponge_rate"].append(sponge_rates(b, mat, None if dist is None else dist[keep], rho))
    return {k: np.concatenate(v) for k, v in out.items()}
