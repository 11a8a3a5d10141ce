"""Scene files: TOML read with `tomllib`, defaults filled in, every key validated, `--set` overrides applied.

A scene names its effects; anything not named is off. Unknown sections or keys are errors that name the key
and suggest the closest allowed one. The resolved scene (all defaults filled) is written back as TOML text
into the output folder and every snapshot.
"""
from __future__ import annotations

import copy
import difflib
import math
import tomllib
from pathlib import Path

from . import shapes
from ..errors import ConfigError
from ..materials import resolve_material
from .checks import check_scene

INF = math.inf

SCHEMA: dict[str, dict] = {
    "scene": {"name": "unnamed", "dim": 3, "t_end": 1.0e-3, "max_steps": 10_000_000, "description": ""},
    "numerics": {"kernel": "cubic", "h_over_dx": 1.3, "integrator": "predictor_corrector", "courant": 0.3,
                 "accel_factor": 0.25, "dt_max": INF, "dt_min": 1.0e-12, "max_neighbours": 400, "skin": 0.1,
                 "verlet": True},
    "effects": {},  # derived from the effect registry (`schema()`)
    "output": {"dir": "", "every_time": 0.0, "every_steps": 0, "log_every": 100},
    "decomposition": {"method": "orb", "axis": "auto", "rebalance_threshold": 1.1, "weights": "neighbours"},
    "diagnostics": {"kind": "none", "target": "", "projectile": "", "energy_ledger": False},
}
BODY_SCHEMA = {"name": "", "shape": "", "material": "", "center": None, **shapes.KEYS, "spacing": 0.0,
               "lattice": "cubic", "velocity": None, "angular_velocity": 0.0, "boundary_bottom": 0.0,
               "boundary_sides": 0.0, "n_particles": 0,
               # a truncated body (a large target resolved only where an impact reaches it): the particles within
               # keep_radius of keep_center (m; 0: the whole body), those within keep_rim of the cut held fixed
               "keep_radius": 0.0, "keep_center": None, "keep_rim": 0.0,
               # and, inside the held rim, a layer of keep_sponge (m) that damps the motion (absorbs the impact's
               # wave instead of reflecting it: `mpisph.scene.geometry.sponge_rates`)
               "keep_sponge": 0.0,
               # the initial filling factor as a field of position (`mpisph.scene.initial_fields`; 0 / "": homogeneous)
               "phi_std": 0.0, "phi_correlation_length": 0.0, "phi_seed": 0, "phi_file": ""}
WALL_SCHEMA = {"axis": "z", "position": 0.0, "side": "below", "slip": True, "adhesion": False, "friction": 0.0,
               "cohesion": 0.0, "alpha": 0.0}
#: body shapes and lattice kinds allowed in each dimension (`mpisph.scene.shapes`)
SHAPES = {d: shapes.names(d) for d in (2, 3)}
LATTICES = {d: shapes.lattice_names(d) for d in (2, 3)}
CHOICES = {
    ("numerics", "kernel"): ("cubic", "wendland_c2", "cubic_tc"),
    ("numerics", "integrator"): ("predictor_corrector", "leapfrog"),
    ("decomposition", "method"): ("orb", "slab"),
    ("decomposition", "axis"): ("auto", "x", "y", "z"),
    ("decomposition", "weights"): ("neighbours", "count"),
    ("diagnostics", "kind"): ("none", "bounce", "penetration", "fragmentation"),  # = mpisph.diagnostics.KINDS
}
POSITIVE = {("scene", "t_end"), ("numerics", "h_over_dx"), ("numerics", "courant"), ("numerics", "accel_factor"),
            ("numerics", "dt_max"), ("numerics", "dt_min"), ("numerics", "max_neighbours"),
            ("decomposition", "rebalance_threshold"), ("scene", "max_steps")}
#: keys with a bounded range beyond their type: (key) -> (the test of a value, what is allowed)
RANGES = {
    ("output", "every_time"): (lambda v: v == 0 or 0 < v < INF,
                               "allowed 0 (no snapshots by time) or a finite interval > 0 (s of simulated time)"),
    ("output", "every_steps"): (lambda v: v >= 0, "allowed 0 (no snapshots by step count) or a number of steps > 0"),
    ("numerics", "courant"): (lambda v: 0 < v <= 1,
                              "allowed 0 < courant <= 1 (dt = courant h / c: above 1 a sound wave crosses more than "
                              "a smoothing length per step, which an explicit SPH step cannot follow; default 0.3)"),
}


def schema() -> tuple[dict, dict, set]:
    """(sections, choices, positive keys) of a scene: the fixed ones above, and from the effect registry
    (`mpisph.effects`) the [effects] switches and each effect's own parameter table."""
    from .. import effects
    sections: dict = {}
    choices, positive = dict(CHOICES), set(POSITIVE)
    for sec, keys in SCHEMA.items():
        sections[sec] = dict(keys)
        if sec == "effects":
            for e in effects.REGISTRY:
                sections["effects"][e.name] = e.default
                if e.choices:
                    choices[("effects", e.name)] = e.choices
            for e in effects.REGISTRY:
                if e.params:
                    sections[e.name] = dict(e.params)
                    positive |= {(e.name, k) for k in e.positive}
    return sections, choices, positive


def _unknown(where: str, key: str, allowed) -> ConfigError:
    close = difflib.get_close_matches(key, list(allowed), n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return ConfigError(f"{where}: unknown key {key!r}{hint} (allowed: {', '.join(sorted(allowed))})")


def _typed(where: str, default, value):
    """Check `value` against the type of `default`; ints are accepted for floats."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"{where} = {value!r}: must be true or false")
    elif isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where} = {value!r}: must be an integer")
    elif isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
            raise ConfigError(f"{where} = {value!r}: must be a number")
        value = float(value)
    elif isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f"{where} = {value!r}: must be a string")
    elif isinstance(default, list):
        if not isinstance(value, list) or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            raise ConfigError(f"{where} = {value!r}: must be a list of numbers")
        value = [float(v) for v in value]
    return value


def _vector(where: str, value, dim: int) -> list[float]:
    if not isinstance(value, list) or len(value) != dim or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value):
        raise ConfigError(f"{where} = {value!r}: must be a list of {dim} finite numbers")
    return [float(v) for v in value]


def resolve(raw: dict, source: str = "<scene>") -> dict:
    """Validate the parsed TOML `raw` and return the fully resolved scene (a new dict)."""
    raw = copy.deepcopy(raw)
    out: dict = {}
    sections, choices, positive = schema()
    allowed_sections = set(sections) | {"materials", "bodies", "walls"}
    for sec in raw:
        if sec not in allowed_sections:
            raise _unknown(source, sec, allowed_sections)
    for sec, keys in sections.items():
        given = raw.get(sec, {})
        if not isinstance(given, dict):
            raise ConfigError(f"{source}: [{sec}] must be a table")
        res = {}
        for k in given:
            if k not in keys:
                raise _unknown(f"{source} [{sec}]", k, keys)
        for k, default in keys.items():
            v = given.get(k, default)
            v = _typed(f"{sec}.{k}", default, v)
            if (sec, k) in choices and v not in choices[(sec, k)]:
                raise ConfigError(f"{sec}.{k} = {v!r}: allowed {', '.join(choices[(sec, k)])}")
            if (sec, k) in positive and not v > 0:
                raise ConfigError(f"{sec}.{k} = {v!r}: must be > 0")
            if (sec, k) in RANGES and not RANGES[(sec, k)][0](v):
                raise ConfigError(f"{sec}.{k} = {v!r}: {RANGES[(sec, k)][1]}")
            res[k] = v
        out[sec] = res
    dim = out["scene"]["dim"]
    if dim not in (2, 3):
        raise ConfigError(f"scene.dim = {dim!r}: allowed 2 or 3")
    from .. import effects
    for e in effects.REGISTRY:  # each effect completes its own table (defaults that depend on the dimension)
        if e.name in out:
            out[e.name] = e.resolve(out[e.name], dim)
    if not 0 <= out["numerics"]["skin"] < 1:
        raise ConfigError(f"numerics.skin = {out['numerics']['skin']!r}: allowed 0 <= skin < 1 (fraction of h)")

    mats = raw.get("materials", {})
    if not isinstance(mats, dict) or not mats:
        raise ConfigError(f"{source}: [materials.NAME] tables are required (at least one material)")
    out["materials"] = {name: resolve_material(name, spec) for name, spec in mats.items()}

    bodies = raw.get("bodies", [])
    if not isinstance(bodies, list) or not bodies:
        raise ConfigError(f"{source}: [[bodies]] are required (at least one body)")
    out["bodies"] = [_resolve_body(i, b, dim, out["materials"], _folder(source)) for i, b in enumerate(bodies)]
    names = [b["name"] for b in out["bodies"]]
    if len(set(names)) != len(names):
        raise ConfigError(f"bodies: names must be unique, got {names}")
    out["walls"] = [_resolve_wall(i, wspec, dim) for i, wspec in enumerate(raw.get("walls", []))]
    check_effects(out)
    check_scene(out)
    return out


def _folder(source: str) -> Path | None:
    """The folder of the scene file `source` (relative data files are found there), None for no file."""
    p = Path(source)
    return p.resolve().parent if p.is_file() else None


def _resolve_phi_field(b: dict, where: str, materials: dict, folder: Path | None) -> None:
    """The body's initial filling-factor field: a Gaussian random field (phi_std > 0 with its correlation length
    and seed) or a grid map (phi_file, an .npz data file: absolute, or relative to the scene file's folder), on a
    porous (Sirono) material only. phi_file is stored as an absolute path."""
    std, ell, seed, file = b["phi_std"], b["phi_correlation_length"], b["phi_seed"], b["phi_file"]
    if isinstance(std, bool) or not isinstance(std, (int, float)) or not (math.isfinite(std) and std >= 0):
        raise ConfigError(f"{where}.phi_std = {std!r}: allowed a finite number >= 0 (the spread of phi; 0: none)")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"{where}.phi_seed = {seed!r}: allowed a whole number >= 0")
    if not isinstance(file, str):
        raise ConfigError(f"{where}.phi_file = {file!r}: allowed the path of an .npz grid (text), or \"\"")
    b["phi_std"], b["phi_correlation_length"] = float(std), _length(f"{where}.phi_correlation_length", ell)
    if not (std > 0 or file):
        return
    if std > 0 and file:
        raise ConfigError(f"{where}: phi_std = {std!r} and phi_file = {file!r}: allowed one source of the initial "
                          f"filling factor (a random field or a grid map), not both")
    if materials[b["material"]]["eos"] != "sirono":
        raise ConfigError(f"{where}: phi_std / phi_file set a filling factor: allowed on a porous (eos = 'sirono') "
                          f"material only, {b['material']!r} is {materials[b['material']]['eos']!r}")
    if std > 0 and not b["phi_correlation_length"] > 0:
        raise ConfigError(f"{where}.phi_correlation_length = {ell!r}: a random field (phi_std > 0) needs a "
                          f"correlation length > 0 (m)")
    if file:
        path = Path(file)
        if not path.is_absolute() and folder is not None:
            path = folder / path
        if not path.is_file():
            raise ConfigError(f"{where}.phi_file = {file!r}: no such file ({path})")
        b["phi_file"] = str(path.resolve())


def _resolve_body(i: int, spec: dict, dim: int, materials: dict, folder: Path | None = None) -> dict:
    where = f"bodies[{i}]"
    for k in spec:
        if k not in BODY_SCHEMA:
            raise _unknown(where, k, BODY_SCHEMA)
    b = {**BODY_SCHEMA, **spec}
    b["name"] = b["name"] or f"body{i}"
    where = f"bodies.{b['name']}"
    if b["shape"] not in SHAPES[dim]:
        raise ConfigError(f"{where}.shape = {b['shape']!r}: allowed in {dim}D {', '.join(SHAPES[dim])}")
    if b["material"] not in materials:
        raise ConfigError(f"{where}.material = {b['material']!r}: allowed {', '.join(materials)}")
    if b["lattice"] not in LATTICES[dim]:
        raise ConfigError(f"{where}.lattice = {b['lattice']!r}: allowed in {dim}D {', '.join(LATTICES[dim])}")
    fills = shapes.LATTICE_SHAPES.get(b["lattice"])
    if fills is not None and b["shape"] not in fills:
        others = ", ".join(n for n in LATTICES[dim] if n not in shapes.LATTICE_SHAPES)
        raise ConfigError(f"{where}.lattice = {b['lattice']!r}: fills only shape {' or '.join(fills)} (shape is "
                          f"{b['shape']!r}); allowed for it: {others}")
    b["center"] = _vector(f"{where}.center", b["center"] if b["center"] is not None else [0.0] * dim, dim)
    b["velocity"] = _vector(f"{where}.velocity", b["velocity"] if b["velocity"] is not None else [0.0] * dim, dim)
    for k in ("spacing", *shapes.LENGTH_KEYS, "boundary_bottom", "boundary_sides", "keep_radius", "keep_rim",
              "keep_sponge"):
        b[k] = _length(f"{where}.{k}", b[k])
    if not b["spacing"] > 0:
        raise ConfigError(f"{where}.spacing = {b['spacing']!r}: must be > 0 (m)")
    shape = shapes.SHAPES[b["shape"]]
    for k in shape.vectors:
        b[k] = _vector(f"{where}.{k}", b[k], dim)
    shape.check(b, where)  # the shape's own keys in range
    om = b["angular_velocity"]
    if dim == 3:
        b["angular_velocity"] = _vector(f"{where}.angular_velocity", om if isinstance(om, list) else [0.0, 0.0, float(om)], 3)
    else:
        if isinstance(om, list) or isinstance(om, bool) or not isinstance(om, (int, float)):
            raise ConfigError(f"{where}.angular_velocity = {om!r}: in 2D a number (rad/s, about z)")
        b["angular_velocity"] = float(om)
    for k in ("boundary_bottom", "boundary_sides", "keep_radius", "keep_rim", "keep_sponge"):
        if not b[k] >= 0:
            raise ConfigError(f"{where}.{k} = {b[k]!r}: must be >= 0 (m)")
    _resolve_keep(b, where, dim)
    _resolve_phi_field(b, where, materials, folder)
    return b


def _resolve_keep(b: dict, where: str, dim: int) -> None:
    """The truncation keys: keep_center a point (default the body's centre); keep_rim and keep_center only with a
    keep_radius > 0, and the rim narrower than it."""
    if b["keep_radius"] == 0:
        for k in ("keep_rim", "keep_sponge", "keep_center"):
            if b[k]:
                raise ConfigError(f"{where}.{k} = {b[k]!r}: needs {where}.keep_radius > 0 (m), the radius of the "
                                  f"part of the body kept")
        b["keep_center"] = []  # none: the whole body (TOML holds no None)
        return
    b["keep_center"] = _vector(f"{where}.keep_center", b["keep_center"] if b["keep_center"] is not None
                               else b["center"], dim)
    if not b["keep_rim"] + b["keep_sponge"] < b["keep_radius"]:
        raise ConfigError(f"{where}.keep_rim + keep_sponge = {b['keep_rim'] + b['keep_sponge']!r}: allowed 0 <= "
                          f"keep_rim + keep_sponge < keep_radius = {b['keep_radius']!r} (m)")


def _length(where: str, value) -> float:
    """A length in m: a finite number (an int is taken as a float), else a one-line ConfigError."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where} = {value!r}: must be a number (m)")
    if not math.isfinite(value):
        raise ConfigError(f"{where} = {value!r}: must be a finite number (m)")
    return float(value)


def _resolve_wall(i: int, spec: dict, dim: int) -> dict:
    where = f"walls[{i}]"
    for k in spec:
        if k not in WALL_SCHEMA:
            raise _unknown(where, k, WALL_SCHEMA)
    wl = {**WALL_SCHEMA, **spec}
    axes = "xyz"[:dim]
    if wl["axis"] not in axes:
        raise ConfigError(f"{where}.axis = {wl['axis']!r}: allowed {', '.join(axes)}")
    if wl["side"] not in ("below", "above"):
        raise ConfigError(f"{where}.side = {wl['side']!r}: allowed below (solid below the plane) or above")
    wl["position"] = _typed(f"{where}.position", 0.0, wl["position"])
    wl["adhesion"] = _typed(f"{where}.adhesion", False, wl["adhesion"])
    wl["slip"] = _typed(f"{where}.slip", True, wl["slip"])
    f = _typed(f"{where}.friction", 0.0, wl["friction"])
    if not (math.isfinite(f) and f >= 0.0):
        raise ConfigError(f"{where}.friction = {f!r}: allowed a Coulomb coefficient >= 0 (0: frictionless)")
    if f > 0.0 and wl["adhesion"]:
        raise ConfigError(f"{where}.friction = {f!r} with adhesion = true: friction acts only on a non-adhesive "
                          "wall (an adhesive mirror wall already holds the surface)")
    wl["friction"] = f
    c = _typed(f"{where}.cohesion", 0.0, wl["cohesion"])
    if not (math.isfinite(c) and c >= 0.0):
        raise ConfigError(f"{where}.cohesion = {c!r}: allowed a tangential strength >= 0 Pa (0: none)")
    wl["cohesion"] = c
    a = _typed(f"{where}.alpha", 0.0, wl["alpha"])
    if not (math.isfinite(a) and a >= 0.0):
        raise ConfigError(f"{where}.alpha = {a!r}: allowed a viscosity alpha >= 0 (the target's, for "
                          "effects.viscosity = 'contact')")
    wl["alpha"] = a
    return wl


def check_effects(s: dict) -> None:
    """Reject effect combinations that need something the scene lacks: each effect's own checks."""
    from ..effects import check_effects as by_effect
    by_effect(s)


def toml_value(v) -> str:
    """A Python value (bool, number, string, list) as TOML text."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if v is None:
        return '""'
    raise TypeError(f"cannot write {v!r} as TOML")


def to_toml(s: dict) -> str:
    """Serialise a resolved scene as TOML (round-trips through `tomllib` and `resolve`)."""
    lines = []
    for sec in schema()[0]:
        lines.append(f"[{sec}]")
        lines += [f"{k} = {toml_value(v)}" for k, v in s[sec].items()]
        lines.append("")
    for name, m in s["materials"].items():
        lines.append(f"[materials.{name}]")
        lines += [f"{k} = {toml_value(v)}" for k, v in m.items() if v is not None]
        lines.append("")
    for key in ("bodies", "walls"):
        for b in s[key]:
            lines.append(f"[[{key}]]")
            lines += [f"{k} = {toml_value(v)}" for k, v in b.items() if v is not None]
            lines.append("")
    return "\n".join(lines)


def parse_override(item: str) -> tuple[list[str], object]:
    """'section.key=value' (value in TOML syntax, bare words taken as strings) -> (path, value)."""
    if "=" not in item:
        raise ConfigError(f"--set {item!r}: expected section.key=value")
    path, text = item.split("=", 1)
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text
    parts = path.strip().split(".")
    if len(parts) < 2:
        raise ConfigError(f"--set {item!r}: expected section.key=value (e.g. numerics.courant=0.2)")
    return parts, value


def apply_overrides(raw: dict, overrides: list[str]) -> dict:
    """Apply `--set` overrides to a raw scene dict; bodies/walls/materials are addressed by name or index."""
    raw = copy.deepcopy(raw)
    for item in overrides:
        parts, value = parse_override(item)
        node = raw
        for depth, key in enumerate(parts[:-1]):
            if isinstance(node, list):
                names = [b.get("name", f"body{i}") for i, b in enumerate(node)]
                if key.isdigit() and int(key) < len(node):
                    node = node[int(key)]
                elif key in names:
                    node = node[names.index(key)]
                else:
                    raise ConfigError(f"--set {item!r}: no entry {key!r} (have {', '.join(names)})")
            else:
                node = node.setdefault(key, [] if key in ("bodies", "walls") else {})
        if not isinstance(node, dict):
            raise ConfigError(f"--set {item!r}: {'.'.join(parts[:-1])} is not a table")
        node[parts[-1]] = value
    return raw


def load(path: str | Path, overrides: list[str] | None = None) -> dict:
    """Read, override and resolve the scene file at `path`."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"scene file {str(path)!r} not found") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: a folder, not a TOML scene file") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a TOML scene file (binary, not UTF-8 text)") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: not valid TOML: {e}") from None
    if overrides:
        raw = apply_overrides(raw, overrides)
    return resolve(raw, str(path))
