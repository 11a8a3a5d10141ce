"""The base of every effect: the `Effect` declaration, what its factories see (`Build`), and the indices of the
core arrays in the pair loop's state tuple. See `mpisph.effects` for the whole protocol."""
from __future__ import annotations

import contextlib
from dataclasses import dataclass, field

#: indices of the core arrays in the loop's state tuple `st`
#: (offsets, index: the owned rows' full lists; seq, up_off, up_idx: each pair once, `mpisph.solver.neighbours.half_lists`)
CORE = ("x", "v", "m", "h", "rho", "mat", "table", "pressure", "c", "irho", "vol", "params", "offsets", "index",
        "wall_of", "wall_tab", "seq", "up_off", "up_idx")
(X, V, M, H, RHO, MAT, TABLE, P, C, IRHO, VOL, PARAMS, OFFSETS, INDEX, WALL_OF, WALL_TAB, SEQ, UP_OFF,
 UP_IDX) = range(len(CORE))


@dataclass(frozen=True)
class Build:
    """What an effect's factories see: the loop's compile-time constants and where its data sits."""

    dim: int
    kernel: int
    options: dict  # effect name -> its options tuple (enabled effects only)
    at: dict  # array name -> index in st
    sc: dict  # effect name -> first scratch slot
    par: dict  # effect name -> first index in params
    n_scratch: int
    eos_state: object  # njit (i, st) -> (rho0p_i, K_i): the porosity model's state, (0, 0) without it

    def __hash__(self):
        return hash((self.dim, self.kernel, tuple(sorted(self.options.items())), tuple(sorted(self.at.items())),
                     tuple(sorted(self.sc.items())), tuple(sorted(self.par.items()))))

    def key(self, name: str) -> str:
        """A text that identifies this build for effect `name` (numba's cache key of its composed terms)."""
        return (f"{name}|d{self.dim}|k{self.kernel}|{sorted(self.options.items())}|{sorted(self.at.items())}|"
                f"{sorted(self.sc.items())}|{sorted(self.par.items())}")


@dataclass(frozen=True)
class Export:
    """A per-particle quantity an effect lets the rest of the code read, the one declaration that serves both
    the diagnostics (which ask for it by `spec.name`, `mpisph.effects.exports.values`) and the output (the
    snapshot's arrays of an evaluation, `mpisph.effects.exports.arrays`). `spec` (a FieldSpec: name, shape,
    dtype, SI unit, description) joins `mpisph.solver.particles.FIELDS` with the effect's own fields, so that the
    snapshot and VTU writers know its unit; it is output, not state (`mpisph.effects.exports.names`).

    The values are either one of the effect's stage arrays as it is (`array`, its owned rows), or derived from the
    evaluation (`derive`: a Python function (arrays, n) -> the n owned rows' values, `arrays` the evaluation's
    arrays by name: fields, the core's and the enabled effects' stage arrays)."""

    spec: object  # mpisph.fieldspec.FieldSpec
    array: str = ""
    derive: object = None

    def __post_init__(self):
        if bool(self.array) == (self.derive is not None):
            raise ValueError(f"export {self.spec.name!r}: give either the stage array it is (array) or how it is "
                             f"derived (derive), not {'both' if self.array else 'neither'}")


@dataclass
class Hooks:
    """What an effect's Python hooks (`initialise`, `commit`) are handed, so that they need nothing from the
    layers above (the solver, the scene): the resolved scene (its keys and the effect's own table), the material
    table, this effect's event counters (int64, `Effect.counters` long, this rank's share; empty without
    counters), `stage(name)` in `commit` (a stage array of the step's last evaluation) and
    `random_field(mean, std, correlation_length, seed)`, a filling-factor or flaw field of position with the
    initial fields' rules (`mpisph.scene.initial_fields.GaussianField`: the same values at any
    resolution and on any rank count)."""

    scene: dict
    table: object
    counts: object
    random_field: object = None
    last_evaluation: dict = None  # stage array name -> array of the step's last evaluation (set before `commit`)

    def stage(self, name: str):
        """The owned rows' values of stage array `name` in the step's last evaluation (for `commit`: an effect's
        own stage arrays, e.g. the contact's interface pair counts)."""
        return self.last_evaluation[name]


@dataclass(frozen=True)
class Effect:
    """One physical effect; see the module docstring for what each attribute means."""

    name: str
    doc: str
    default: object = False  # value of effects.<name> when absent: bool, or a string of `choices`
    choices: tuple = ()
    params: dict = field(default_factory=dict)  # [name] table: key -> default
    positive: tuple = ()  # keys of `params` that must be > 0
    fields: tuple = ()
    integrated: tuple = ()
    stage_arrays: dict = field(default_factory=dict)  # name -> "scalar" | "vector" | "tensor" (rows: n_all), or a
    # single work buffer (the loops allocate nothing): "matrix" (1, d, d), "triple" (1, 3), "matrix3" (1, 3, 3)
    reads: tuple = ()  # array names (fields or any effect's stage arrays) the terms read through st
    halo: dict = field(default_factory=dict)  # stage name -> fields it produces that ghosts need
    ghost_fields: tuple = ()  # particle fields its pair terms read on ghost rows as they are (sent to the ghosts
    # before each evaluation's pair loop)
    ghost_arrays: tuple = ()  # stage arrays (its own or the core's "pressure", "c", "irho", "vol") its pair terms
    # read on ghost rows: `prepare` computes them on the owned rows only, and the owners send them with the fields
    scratch: int = 0  # float slots per owned row in sc
    field_specs: tuple = ()  # fieldspec.FieldSpec of the fields this effect introduces (their shape sets the
    # wall-mirror rule: a scalar is copied, a vector and a tensor are reflected)
    rates: dict = field(default_factory=dict)  # integrated field -> the stage array (same shape) its terms fill
    # with the field's rate (x, v, rho and S have the core's rates)
    counters: tuple = ()  # names of the event counts it reports in summary.json's safeguards; its hooks add to
    # hooks.counts (an int64 array of that length, summed over the ranks at the end)
    checked: tuple = ()  # fields, besides the integrated ones, whose finiteness is checked after each step
    absorbs_pressure: bool = False  # its pair term adds the pressure force too (the core's is then left out)
    needs_w: bool = False  # its pair term reads the kernel value wr (computed once per pair for all effects)
    reads_walls: bool = False  # its terms read wall_of / wall_tab (the loops then get them whenever a wall exists)
    bench: tuple = (True, {})  # how `bench effects` switches it on: (value of effects.<name>, material keys)
    exports: tuple = ()  # Export: what the diagnostics may read and the output writes of it (by exported name)
    after: tuple = ()  # names of the effects whose stage data its terms need computed before them: they must come
    # earlier in the registry (checked when the loop is built, `mpisph.effects.check_order`)

    def __post_init__(self):
        for x in self.exports:
            if x.array and x.array not in self.stage_arrays:
                raise ValueError(f"effect {self.name!r}: export {x.spec.name!r} is stage array {x.array!r}, not one "
                                 f"of its own (allowed: {', '.join(self.stage_arrays) or 'none'})")
        specs = tuple(x.spec for x in self.exports if x.spec not in self.field_specs)
        if specs:  # an export's unit and description are known where the fields' are (snapshot, VTU)
            object.__setattr__(self, "field_specs", tuple(self.field_specs) + specs)

    # ---- scene side ---------------------------------------------------------------------------------------
    def enabled(self, scene: dict) -> bool:
        v = scene["effects"][self.name]
        return v not in (False, "off")

    def options(self, scene: dict) -> tuple:
        """Compile-time constants (only asked when enabled). Default: the scene value."""
        return (scene["effects"][self.name],)

    def values(self, scene: dict) -> tuple[float, ...]:
        """Scalar run-time parameters put in `params` (only asked when enabled)."""
        return tuple(float(scene[self.name][k]) for k in self.params if isinstance(self.params[k], float))

    def resolve(self, table: dict, dim: int) -> dict:
        """This effect's `[name]` table of a scene, typed, with what its defaults depend on filled in (e.g. the
        dimension); raises ConfigError for a bad value. Default: as given."""
        return table

    def check(self, scene: dict) -> None:
        """Raise ConfigError where the scene lacks what this effect needs (only asked when enabled)."""

    def check_off(self, scene: dict) -> None:
        """Raise ConfigError where the scene needs this effect but has it off (only asked when disabled)."""

    def stages(self, opts: tuple) -> tuple[str, ...]:
        """Names of the stages this effect adds (for logs and summary.json)."""
        return (self.name,)

    def fields_for(self, opts: tuple) -> tuple[str, ...]:
        return self.fields

    def reads_for(self, opts: tuple) -> tuple[str, ...]:
        return self.reads

    def halo_for(self, opts: tuple) -> dict:
        return self.halo

    def ghost_fields_for(self, opts: tuple) -> tuple[str, ...]:
        return self.ghost_fields

    def dt_limit(self, p, rates, table, opts: tuple):
        """This effect's limit on the time step, (dt in s, row of the limiting owned particle) over the owned rows
        of `p` with the evaluation `rates` (`mpisph.solver.local_solver.Derivatives`), or None for no limit (the default).
        `mpisph.solver.timestep` takes the smallest of the core's and the enabled effects' limits."""
        return None

    def initialise(self, p, hooks: Hooks) -> None:
        """Set this effect's fields of freshly built particles (default: zeros, as allocated)."""

    def compiled(self, b: Build, dispatcher, variant: str = ""):
        """`dispatcher` (a term of this effect, compiled for the build `b`) with its numba cache id derived from
        the effect, the term (the function's name, plus `variant` where one factory makes several) and the
        build's key (`Build.key`): `<effect>.<term><variant>|<key>`. The id is checked unique
        (`mpisph.effects.compose.stable`)."""
        from .compose import stable
        return stable(dispatcher, f"{self.name}.{dispatcher.py_func.__name__}{variant}|{b.key(self.name)}")

    # ---- numba factories (None: no such term) -------------------------------------------------------------
    def eos_state(self, b: Build):
        """njit (i, st) -> (rho0p_i, K_i) for the EOS; at most one enabled effect provides it."""
        return None

    def before_pairs(self, b: Build):
        """njit (n_own, st): a stage over the owned rows before the pair loop; its `halo_for` stage fields
        are then refreshed on ghosts."""
        return None

    def prepare(self, b: Build):
        return None

    def row(self, b: Build):
        return None

    def correct(self, b: Build):
        return None

    def kinematic_correct(self, b: Build):
        return None

    def kinematic_pair(self, b: Build):
        return None

    def pair(self, b: Build):
        return None

    def pair_gate(self, b: Build):
        """njit (i, j, vr, dx, r2, st) -> 0 (the pair is left out), 1 (its continuity and velocity-gradient terms
        only) or 2 (all its terms), called for every pair within the support (rates and strain pass). At most
        one enabled effect provides it; with a gate the walls' own one-sided sinks are off (the gate decides)."""
        return None

    def interface_pair(self, b: Build):
        """njit (i, j, r, hij, dx, st, accsi, accs): a momentum term of every pair within the support in `rates`,
        called before the pair gate's decision takes effect (the surface attraction between bodies; added to sink
        0 of accsi and of accs[j]). At most one enabled effect provides it."""
        return None

    def kinematic_finish(self, b: Build):
        return None

    def finish(self, b: Build):
        return None

    # ---- Python hooks ---------------------------------------------------------------------------------------
    def commit(self, q, hooks: Hooks, opts: tuple) -> None:
        """After the integrator's last stage, on the owned rows of q (`hooks`: the scene, the material table, this
        effect's counters)."""
