"""Checks that a resolved scene can be physical: bodies apart, on the fluid side of every wall, diagnostics aimed
at bodies that exist, a projectile that approaches its target, a kernel that reaches its neighbours, a time step
and materials that do what they say.

Extents, regions and their bands come from the body specs (`mpisph.scene.shapes`; no particles are built): a box's
material extent is exact, a round body's material surface lies within half a spacing (its band) of its radii.
Hence:

- material that overlaps by more than the sum of the two bands (a body reaching more than its band into a wall)
  is an error: the particle sets interpenetrate, whatever the lattice alignment;
- a smaller overlap is a warning (the user may mean bodies in contact at t = 0);
- a diagnostic whose projectile does not approach its target (and no gravity pulls it there) is a warning;
- a smoothing length whose kernel support does not reach a particle's nearest lattice neighbours is an error
  (`check_kernel_reach`), one outside the h/dx the accuracy studies tested (`H_OVER_DX_TESTED`) a warning;
- so are a Courant number above what the accuracy studies tested (`COURANT_TESTED`) and a porous material whose
  phi0 is at or beyond its compressive strength curve's phi2 (no compaction is possible).

Errors are one-line `ConfigError`s, warnings one-line `SceneWarning`s; they name the key or the bodies, and the value
or the distance (m).
"""
from __future__ import annotations

import warnings

import numpy as np

from ..errors import ConfigError, SceneWarning
from ..physics.kernels import SUPPORT
from .shapes import band, body_gap, extent, lattice_of

#: relative round-off allowed on every distance comparison
TOL = 1e-9
#: largest Courant number of the accuracy studies (docs/ACCURACY.md, "Courant number": 0.15, 0.3, 0.5)
COURANT_TESTED = 0.5
#: smallest and largest h/dx of the accuracy studies (docs/ACCURACY.md, "Smoothing length h/dx": 1.2, 1.3, 1.5)
H_OVER_DX_TESTED = (1.2, 1.5)


def check_overlaps(bodies: list[dict]) -> None:
    """Error (warning within their bands) for every pair of bodies whose material overlaps."""
    for i, a in enumerate(bodies):
        for b in bodies[i + 1:]:
            g = body_gap(a, b)
            scale = a["spacing"] + b["spacing"]
            allowed = band(a) + band(b)
            what = f"bodies.{a['name']} and bodies.{b['name']} overlap by {-g:.4g} m"
            if g < -allowed - TOL * scale:
                raise ConfigError(f"{what} (more than their lattices allow, {allowed:.4g} m): move them apart")
            if g < -TOL * scale:
                warnings.warn(f"{what} (within their lattices' half spacings: they may start in contact)", SceneWarning,
                              stacklevel=3)


def check_walls(bodies: list[dict], walls: list[dict]) -> None:
    """Every body on the fluid side of every wall: error past its band into the solid, warning within it."""
    for i, w in enumerate(walls):
        axis = "xyz".index(w["axis"])
        below = w["side"] == "below"
        solid = f"walls[{i}] (solid {w['axis']} {'<' if below else '>'} {w['position']:.4g} m)"
        for b in bodies:
            lo, hi = extent(b, axis)
            near, far = (lo, hi) if below else (hi, lo)
            sign = 1.0 if below else -1.0
            if sign * (far - w["position"]) <= 0:
                raise ConfigError(f"bodies.{b['name']} lies wholly inside {solid}: its far side is at "
                                  f"{w['axis']} = {far:.4g} m, {abs(far - w['position']):.4g} m inside")
            depth = sign * (w["position"] - near)
            allowed = band(b)
            what = f"bodies.{b['name']} reaches {depth:.4g} m into {solid}"
            if depth > allowed + TOL * b["spacing"]:
                raise ConfigError(f"{what} (more than its lattice allows, {allowed:.4g} m): move it out of the wall")
            if depth > TOL * b["spacing"]:
                warnings.warn(f"{what} (within its lattice's half spacing: it may start in contact)", SceneWarning,
                              stacklevel=3)


def _body(scene: dict, key: str) -> dict:
    """The body named by diagnostics.`key` (default: the first body)."""
    name = scene["diagnostics"][key]
    names = [b["name"] for b in scene["bodies"]]
    if name and name not in names:
        raise ConfigError(f"diagnostics.{key} = {name!r}: allowed {', '.join(names)}")
    return scene["bodies"][names.index(name) if name else 0]


def check_energy_ledger(scene: dict) -> None:
    """The energy ledger (`mpisph.diagnostics.energy_ledger`) accounts for what its power meter sees: refuse the
    scenes whose velocity changes outside the rates it meters."""
    if not scene["diagnostics"]["energy_ledger"]:
        return
    for b in scene["bodies"]:
        if scene["materials"][b["material"]]["rigid"]:
            raise ConfigError(f"diagnostics.energy_ledger = true: bodies.{b['name']} is rigid (its motion is projected "
                              "after the pair loop, which the ledger does not meter); allowed deformable bodies only")
        if b["keep_sponge"] > 0:
            raise ConfigError(f"diagnostics.energy_ledger = true: bodies.{b['name']}.keep_sponge = {b['keep_sponge']!r} "
                              "damps the motion after the step, which the ledger does not meter; allowed "
                              "keep_sponge = 0 with the ledger")


def check_diagnostics(scene: dict) -> None:
    """Diagnostics keys name existing bodies and are read by the kind; the projectile approaches its target."""
    d = scene["diagnostics"]
    kind = d["kind"]
    check_energy_ledger(scene)
    if kind == "none":
        for key in ("projectile", "target"):
            if d[key]:
                raise ConfigError(f"diagnostics.{key} = {d[key]!r}: read only with a diagnostics.kind (kind = 'none')")
        return
    proj = _body(scene, "projectile")
    walls = scene["walls"]
    if kind not in ("penetration", "bounce") and d["target"]:
        raise ConfigError(f"diagnostics.target = {d['target']!r}: read only by kind = 'penetration' or 'bounce' "
                          f"({kind!r} aims at walls[0] or the other bodies)")
    if kind == "bounce" and not walls and not d["target"]:
        raise ConfigError("diagnostics.kind = 'bounce': needs a [[walls]] target or diagnostics.target naming the "
                          "other body")
    g = np.asarray(scene["gravity"]["g"]) if scene["effects"]["gravity"] else np.zeros(scene["scene"]["dim"])
    v = np.asarray(proj["velocity"], dtype=float)
    if kind in ("bounce", "fragmentation") and walls and not d["target"]:
        w = walls[0]
        normal = np.zeros(len(v))
        normal["xyz".index(w["axis"])] = 1.0 if w["side"] == "below" else -1.0
        _approaches(kind, proj, "walls[0]", normal, v, g)
        return
    if d["target"]:
        target = _body(scene, "target")
        if target is proj:
            raise ConfigError(f"diagnostics: projectile and target are both bodies.{proj['name']}: name two bodies")
        others = [target]
    else:
        others = [b for b in scene["bodies"] if b is not proj]
    for t in others:
        dist = np.asarray(proj["center"], dtype=float) - np.asarray(t["center"], dtype=float)
        norm = float(np.linalg.norm(dist))
        if norm > 0:
            _approaches(kind, proj, f"bodies.{t['name']}", dist / norm, v - np.asarray(t["velocity"]), g)


def _approaches(kind: str, proj: dict, target: str, normal: np.ndarray, v_rel: np.ndarray, g: np.ndarray) -> None:
    """Warn when the projectile neither moves towards the target (along -normal) nor is pulled there by gravity."""
    vn = float(v_rel @ normal)
    if vn < 0 or (vn == 0 and float(g @ normal) < 0):
        return
    warnings.warn(f"diagnostics.kind = {kind!r}: bodies.{proj['name']} does not approach {target} (velocity "
                  f"{vn:+.4g} m/s along the line from the target): no impact to diagnose", SceneWarning, stacklevel=3)


def check_kernel_reach(scene: dict) -> None:
    """Refuse an h_over_dx whose kernel does not reach a particle's nearest lattice neighbours; warn outside
    H_OVER_DX_TESTED.

    The bound: a particle of a body with spacing dx has h = h_over_dx dx, and its kernel (every kernel of
    `mpisph.physics.kernels`) is zero from r = SUPPORT h = 2 h on. Its nearest lattice neighbours lie `Lattice.nearest` dx
    away (one spacing on the cubic and on the triangular lattice, `mpisph.scene.shapes`). Unless SUPPORT h_over_dx >
    nearest, they get neither kernel weight nor gradient: the particle has no neighbour in its own body and feels
    no pressure or stress from it. So h_over_dx must exceed nearest / SUPPORT = 0.5 (both lattices).
    """
    num = scene["numerics"]
    hdx = num["h_over_dx"]
    for b in scene["bodies"]:
        lat = lattice_of(b)
        bound = lat.nearest / SUPPORT
        if not hdx > bound:
            raise ConfigError(f"numerics.h_over_dx = {hdx!r}: allowed h_over_dx > {bound:g} (the {num['kernel']} "
                              f"kernel's support {SUPPORT:g} h must reach the nearest neighbours, {lat.nearest:g} "
                              f"spacing away on the {lat.name} lattice of bodies.{b['name']}; default 1.3)")
    lo, hi = H_OVER_DX_TESTED
    if not lo <= hdx <= hi:
        warnings.warn(f"numerics.h_over_dx = {hdx!r}: outside {lo:g}-{hi:g}, the range the accuracy studies tested "
                      "(docs/ACCURACY.md; the default is 1.3): the answer may depend on the smoothing length",
                      SceneWarning, stacklevel=3)


def check_numerics(scene: dict) -> None:
    """Warn for a Courant number above COURANT_TESTED (scene.py refuses one above 1)."""
    c = scene["numerics"]["courant"]
    if c > COURANT_TESTED:
        warnings.warn(f"numerics.courant = {c!r}: above {COURANT_TESTED}, the largest the accuracy studies tested "
                      f"(docs/ACCURACY.md; the default is 0.3): the answer may depend on the time step", SceneWarning,
                      stacklevel=3)


def check_materials(scene: dict) -> None:
    """Warn for each porous material of a body whose phi0 is at or beyond its curve's phi2 (Sigma = inf there)."""
    used = {b["material"] for b in scene["bodies"]}
    for name, m in scene["materials"].items():
        if name in used and m["eos"] == "sirono" and m["phi0"] >= m["phi2"]:
            warnings.warn(f"materials.{name}: phi0 = {m['phi0']!r} >= phi2 = {m['phi2']!r} of its compressive "
                          "strength curve: Sigma = inf, no compaction is possible (the dust is elastic in "
                          "compression), as meant only for a shifted curve (jobs/fragmentation_shifted.toml)",
                          SceneWarning, stacklevel=3)


#: the smallest correlation length of an initial random field, in smoothing lengths, that the kernel resolves
PHI_CORRELATION_MIN_H = 2.0


def check_phi_fields(scene: dict) -> None:
    """Warn where a body's random filling-factor field varies on a scale below PHI_CORRELATION_MIN_H h: the
    kernel averages over 2 h, so a finer field is smoothed away by the SPH sums and the aggregate changes with
    resolution (`mpisph.scene.initial_fields`)."""
    hdx = scene["numerics"]["h_over_dx"]
    for b in scene["bodies"]:
        h = hdx * b["spacing"]
        if b["phi_std"] > 0 and b["phi_correlation_length"] < PHI_CORRELATION_MIN_H * h:
            warnings.warn(f"bodies.{b['name']}.phi_correlation_length = {b['phi_correlation_length']!r}: below "
                          f"{PHI_CORRELATION_MIN_H:g} h = {PHI_CORRELATION_MIN_H * h:.3g} m: the kernel smooths the "
                          f"field away, so the aggregate changes with resolution", SceneWarning, stacklevel=3)


def check_scene(scene: dict) -> None:
    """All checks of this module on a resolved scene; raises ConfigError, warns SceneWarning."""
    check_kernel_reach(scene)
    check_phi_fields(scene)
    check_overlaps(scene["bodies"])
    check_walls(scene["bodies"], scene["walls"])
    check_diagnostics(scene)
    check_numerics(scene)
    check_materials(scene)

