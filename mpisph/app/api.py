"""The Python entry to mpisph (`mpisph.Scene`, `mpisph.run`, ... load this module): build a scene in Python (or
load a TOML one), run it, read the results as arrays.

    import mpisph
    s = mpisph.Scene("two", t_end=6e-3)
    s.material("dust", eos="sirono", K0=1e4)
    s.body("upper", "sphere", "dust", radius=5e-4, spacing=5e-4 / 6, center=[0, 0, 5.5e-4], velocity=[0, 0, -0.2])
    ...
    res = mpisph.run(s, "runs/two", stop=mpisph.stop.separated())
    t, v = res.series["t_s"], res.series["v_normal_m_s"]

The same script runs on one rank or under `mpirun -n N python script.py`: `run` takes MPI.COMM_WORLD when the
script was started by an MPI launcher with several ranks. A scene built here goes through the same validation as
a TOML file (`mpisph.scene.reader.resolve`: the same one-line errors naming the key), converts to TOML and back
(`to_toml`, `Scene.from_toml`), and every run writes its resolved `scene.toml` beside its output.

Which ranks get what: `Result.summary` and `Result.series` on every rank (the same values); `Result.particles()`
gathers the final particles on rank 0 (collective: call it on every rank; the others get None);
`read_snapshot` reads a whole snapshot on whichever rank calls it.
"""
from __future__ import annotations

import copy
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..scene import reader as scene_mod
from ..errors import ConfigError
from ..solver import stop  # noqa: F401 - re-exported: mpisph.stop


def _plain(v):
    """A value as TOML can hold it: numpy scalars and arrays become Python numbers and lists."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


class Scene:
    """A scene built in Python: the same sections and keys as a TOML scene file (README, "Scenes in Python").

    Each method adds to the scene and returns it, so calls chain. Nothing is checked until `resolve` (which
    `run` calls): then every key is validated as a TOML file's would be."""

    def __init__(self, name: str = "unnamed", dim: int = 3, t_end: float = 1.0e-3, **scene_keys):
        self.raw: dict = {"scene": {"name": name, "dim": dim, "t_end": t_end, **_plain(scene_keys)}}
        #: body name -> its filling-factor map given as arrays (`initial_fields.GridField`), written as an .npz
        #: data file that the TOML names (`save`, `resolve`)
        self.grids: dict = {}

    # ---- from and to TOML --------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, raw: dict) -> "Scene":
        s = cls.__new__(cls)
        s.raw = copy.deepcopy(raw)
        s.grids = {}
        return s

    @classmethod
    def from_toml(cls, text: str) -> "Scene":
        """The scene of a TOML text (a scene file's content, or `to_toml`'s)."""
        try:
            return cls.from_dict(tomllib.loads(text))
        except tomllib.TOMLDecodeError as e:
            raise ConfigError(f"Scene.from_toml: not valid TOML: {e}") from None

    @classmethod
    def load(cls, job: str | Path = "default", overrides: list[str] | None = None) -> "Scene":
        """A scene file, or a shipped scene by name (`python -m mpisph run --list`), with `--set`-style
        overrides ("section.key=value")."""
        from ..jobs import scene_file
        path = Path(scene_file(str(job)))
        return cls.from_toml(path.read_text(encoding="utf-8")).apply(overrides or [])

    def apply(self, overrides: list[str]) -> "Scene":
        """`--set`-style overrides ("section.key=value", the value in TOML) on top of this scene."""
        if overrides:
            self.raw = scene_mod.apply_overrides(self.raw, list(overrides))
        return self

    def to_toml(self) -> str:
        """The resolved scene (every default filled in) as TOML: what a run writes as scene.toml (a body's map
        given as arrays is named by the data file `resolve` wrote)."""
        return scene_mod.to_toml(self.resolve())

    def resolve(self, data_dir: str | Path | None = None) -> dict:
        """The validated scene with every default filled in (raises ConfigError naming a bad key). Maps given
        as arrays are first written as .npz files into `data_dir` (default: a temporary folder)."""
        raw = copy.deepcopy(self.raw)
        if self.grids:
            folder = Path(data_dir) if data_dir is not None else Path(_data_dir())
            folder.mkdir(parents=True, exist_ok=True)
            for b in raw.get("bodies", []):
                if b.get("name") in self.grids:
                    path = self.grids[b["name"]].save(folder / f"{self.raw['scene']['name']}_{b['name']}_phi.npz")
                    b["phi_file"] = str(path.resolve())
        return scene_mod.resolve(raw, f"<Scene {self.raw.get('scene', {}).get('name', '')!r}>")

    def save(self, path: str | Path) -> Path:
        """Write the scene as a TOML file, with the data files of its array maps beside it (named relatively);
        `Scene.load(path)` or `python -m mpisph run PATH` reads it back."""
        from .run import scene_text
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(scene_text(self.resolve(path.parent), path.parent, copy_data=True))
        return path

    def copy(self) -> "Scene":
        s = Scene.from_dict(self.raw)
        s.grids = dict(self.grids)
        return s

    # ---- building ----------------------------------------------------------------------------------------
    def section(self, name: str, **keys) -> "Scene":
        """Set keys of a one-table section: scene, numerics, effects, output, decomposition, diagnostics, or an
        effect's own parameter table (e.g. "contact")."""
        self.raw.setdefault(name, {}).update(_plain(keys))
        return self

    def numerics(self, **keys) -> "Scene":
        return self.section("numerics", **keys)

    def effects(self, **switches) -> "Scene":
        """Switch effects on (`porosity=True`, `viscosity="contact"`); an effect not named is off."""
        return self.section("effects", **switches)

    def output(self, **keys) -> "Scene":
        return self.section("output", **keys)

    def diagnostics(self, kind: str, **keys) -> "Scene":
        return self.section("diagnostics", kind=kind, **keys)

    def material(self, name: str, **keys) -> "Scene":
        """A material of [materials.NAME] (eos = "sirono", "murnaghan", ... and its parameters, SI units)."""
        self.raw.setdefault("materials", {}).setdefault(name, {}).update(_plain(keys))
        return self

    def body(self, name: str, shape: str, material: str, phi_field=None, **keys) -> "Scene":
        """A [[bodies]] entry: shape ("sphere", "box"; 2D "circle", "rectangle", "ring"), material, and its keys
        (center, radius or size, spacing, velocity, angular_velocity, ...; m, m/s, rad/s). The initial filling
        factor of a porous body may vary: `phi_std`, `phi_correlation_length` (m), `phi_seed` give a Gaussian
        random field around the material's phi0; `phi_field = GridField(values, origin, spacing)` (or
        `GridField.load(file)`) a measured map (`mpisph.scene.initial_fields`)."""
        if phi_field is not None:
            from ..scene.initial_fields import GridField
            if not isinstance(phi_field, GridField):
                raise ConfigError(f"bodies.{name}.phi_field = {type(phi_field).__name__}: allowed a "
                                  f"mpisph.scene.initial_fields.GridField (a random field: phi_std, "
                                  f"phi_correlation_length, phi_seed)")
            self.grids[name] = phi_field
        self.raw.setdefault("bodies", []).append({"name": name, "shape": shape, "material": material,
                                                  **_plain(keys)})
        return self

    def wall(self, **keys) -> "Scene":
        """A [[walls]] entry (axis, position, side, slip, adhesion, friction, alpha)."""
        self.raw.setdefault("walls", []).append(_plain(keys))
        return self

    def set(self, key: str, value) -> "Scene":
        """One key by its dotted path, as `--set` takes it: "contact.weld_pressure", "bodies.upper.velocity"
        (bodies, walls and materials by name or index)."""
        self.raw = scene_mod.apply_overrides(self.raw, [f"{key}={scene_mod.toml_value(_plain(value))}"])
        return self

    def __repr__(self) -> str:
        sc = self.raw.get("scene", {})
        return (f"Scene({sc.get('name', '')!r}, {len(self.raw.get('bodies', []))} bodies, "
                f"{len(self.raw.get('walls', []))} walls)")


def _data_dir() -> str:
    """A temporary folder for the data files of scenes resolved without one (removed at exit)."""
    global _TMP
    if _TMP is None:
        import tempfile
        _TMP = tempfile.TemporaryDirectory(prefix="mpisph-scene-")
    return _TMP.name


_TMP = None


def _as_scene(scene, data_dir=None) -> dict:
    """A resolved scene from a Scene, a raw or resolved dict, or a file / shipped scene name."""
    if isinstance(scene, Scene):
        return scene.resolve(data_dir)
    if isinstance(scene, dict):
        return scene_mod.resolve(copy.deepcopy(scene), "<scene dict>")
    if isinstance(scene, (str, Path)):
        return Scene.load(scene).resolve()
    raise ConfigError(f"run: scene = {type(scene).__name__}: allowed a Scene, a dict, a file or a shipped name")


def world():
    """MPI.COMM_WORLD when this process was started by an MPI launcher with several ranks, else None (then
    mpi4py is not even imported)."""
    from .cli import _comm
    return _comm()


@dataclass
class Result:
    """What `run` gives back on every rank."""

    summary: dict  #: summary.json's content (every rank)
    series: dict  #: the scene diagnostic's time series as numpy arrays, column name -> array (every rank)
    out: Path  #: the run's folder (scene.toml, summary.json, snapshots)
    stopped_by: str  #: 't_end', 'max_steps' or the stop rule's name
    simulation: object  #: this rank's `mpisph.solver.simulation.Simulation` (its own particles: `simulation.p`)

    @property
    def is_root(self) -> bool:
        """True on rank 0 (or a serial run): where `particles()` arrives and where to write a plot once."""
        return bool(self.simulation.domain.is_root)

    def particles(self) -> dict | None:
        """The final particles of all ranks on rank 0, sorted by global id: field name -> array (SI units).
        Collective (call on every rank); None on the other ranks."""
        g = self.simulation.gather()
        return None if g is None else {k: np.array(a[: len(g)]) for k, a in g.arrays.items()}

    def snapshots(self) -> list[Path]:
        """The run's complete snapshots, in order."""
        from ..io.snapshot import list_snapshots
        return list_snapshots(self.out)

    def snapshot(self, index: int = -1) -> dict:
        """Snapshot `index` of this run (-1: the last) as arrays; see `read_snapshot`."""
        snaps = self.snapshots()
        if not snaps:
            raise ConfigError(f"{self.out}: the run wrote no snapshot (output.every_time / every_steps are 0)")
        return read_snapshot(snaps[index])


def read_snapshot(path: str | Path) -> dict:
    """A snapshot file as {field: numpy array} (rows sorted by gid, SI units) plus 'time' (s) and 'step'."""
    from ..io.snapshot import read_snapshot as _read
    arrays, meta = _read(path)
    order = np.argsort(arrays["gid"], kind="stable")
    out = {k: np.asarray(a)[order] for k, a in arrays.items()}
    out["time"], out["step"] = float(meta["time"]), int(meta["step"])
    return out


def _guarded(fn, comm):
    """fn(). On several ranks: an error that every rank raised together (`is_collective`: a bad scene, a
    non-finite state, ...) is raised on every rank, once all have it; any other error prints one line and aborts
    all ranks (none is left waiting)."""
    if comm is None or comm.size == 1:
        return fn()
    from ..decomposition.errors import all_arrived, is_collective
    try:
        return fn()
    except Exception as e:  # noqa: BLE001 - decided below: raised everywhere, or every rank aborted
        if is_collective(e) and all_arrived(comm):
            raise
        from ..errors import error_line
        print(error_line(e, comm.rank), file=sys.stderr, flush=True)
        comm.Abort(1)


def run(scene, out: str | Path | None = None, *, stop=None, observe=None, every: int = 1,
        max_steps: int | None = None, comm=None, quiet: bool | None = None, overwrite: bool = False,
        resume: str | Path | None = None) -> Result:
    """Run `scene` (a `Scene`, a scene dict, a TOML file or a shipped scene's name) into folder `out` (default
    runs/<scene name>, or $MPISPH_OUT/<name>) and return its `Result`.

    stop: a stop rule (`mpisph.stop`: `after_steps(n)`, `at_time(t)`, `separated()`, `when(fn)`, combined with
    `|`); the run also ends at the scene's t_end and max_steps. observe: `observe(sim)` after every `every`-th
    step, on every rank. comm: an mpi4py communicator (default: COMM_WORLD under an MPI launcher, else serial).
    quiet: no progress lines (default: quiet when not on a terminal or notebook). resume: continue the run in
    that folder (then `scene` may be None). Collective: every rank calls it."""
    from ..diagnostics import series_of
    from .run import default_out_dir, run_scene

    comm = world() if comm is None else comm
    if quiet is None:
        quiet = not (sys.stdout.isatty() or "ipykernel" in sys.modules)

    def go():
        sc = None if resume is not None and scene is None else _as_scene(scene, out)
        folder = out if out is not None else (resume if sc is None else default_out_dir(sc))
        return run_scene(sc, folder, comm=comm, max_steps=max_steps, quiet=quiet, overwrite=overwrite,
                         resume=resume, stop=stop, observe=observe, every=every)

    r = _guarded(go, comm)
    return Result(r.summary, series_of(r.diagnostic), Path(r.out), r.stopped_by, r.simulation)


def load_result(out: str | Path) -> dict:
    """A finished run's summary.json as a dict (any rank)."""
    import json
    path = Path(out) / "summary.json"
    if not path.is_file():
        raise ConfigError(f"{str(out)!r}: no summary.json (not a finished mpisph run folder)")
    return json.loads(path.read_text())


__all__ = ["Scene", "Result", "run", "read_snapshot", "load_result", "world", "stop"]
