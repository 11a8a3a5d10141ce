"""The local solver: from owned + ghost particles to the time derivatives of the owned ones. It knows nothing
about MPI (the domain object it is handed refreshes ghost fields).

`LocalSolver.rates(p, domain)` runs the pipeline's stages in order (`LocalSolver.stages`, listed with what each
sends to the ghosts by `LocalSolver.schedule`, which summary.json records), each an object with a `name`, a
`run(solver, step)` and `sends`, timed by the solver (`stage_seconds`): the neighbour search (unless the step's
lists are in use) with the evaluation's arrays; `prepare` (the EOS and the effects' stage quantities) on the owned
rows, then one refresh that sends the ghosts what the pair terms read there (`Pipeline.ghost_fields`, e.g. x and
v, and the prepared `Pipeline.ghost_arrays`, e.g. p, 1/rho, V and the limited deviator) and mirrors them on the
walls' images; the effects' stages before the pair loop (e.g. `contact_alpha`), each followed by the refresh on
ghosts and wall mirrors of the fields it declares; the pair loop; and the rigid-body projection. Which stages
exist is decided once, from the scene (`mpisph.solver.pipeline`, from `mpisph.effects`).

A ghost's prepared values are its owner's: the same function of the same row, so the same bits as if the ghost
had computed them, and no rank evaluates the EOS of a particle it does not own. A wall image's are its source's,
reflected as the stage array's kind says (`mpisph.solver.walls`). Stage-array rows that no refresh writes stay NaN.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import neighbours, power_meter
from ..effects.base import WALL_TAB
from ..materials import RIGID as _RIGID
from .pair_loop import make_loops, state, work_arrays
from ..fieldspec import is_shape, shape_of
from .particles import row_views
from .pipeline import CORE_STAGE_ARRAYS
from .rigid import rigid_accelerations
from .walls import GID_BIT

MIRROR_GID = 1 << GID_BIT  # a wall image's id is at least this (`mpisph.solver.walls`)


@dataclass
class Derivatives:
    """Time derivatives of the owned rows (SI units) and the per-particle limits used by the time step."""

    dxdt: np.ndarray
    dvdt: np.ndarray
    drho: np.ndarray
    dS: np.ndarray | None
    c: np.ndarray  # P-wave speed, m/s
    mu_max: np.ndarray  # largest |mu_ij| of approaching pairs with viscosity, m/s
    wall_an: np.ndarray | None = None  # (n, n_walls) push of each non-adhesive wall, m/s^2 (0: no contact)
    extra: dict = field(default_factory=dict)  # rates of the effects' integrated fields (Effect.rates), owned rows
    power: np.ndarray | None = None  # with the ledger: (n, channels) the power meter's channels, W (power_meter)
    channel_acc: np.ndarray | None = None  # with the ledger: (n, channels, d) the pair channels' accelerations, m/s^2
    n_pairs: int = 0
    timings: dict = field(default_factory=dict)


class Evaluation:
    """What the stages of an evaluation share: the rows, the domain, the walls and the loops' state (its work
    arrays included). `LocalSolver.rates` keeps it for the next evaluation while it `serves`."""

    def __init__(self, solver, p, domain, walls):
        self.p, self.domain, self.walls = p, domain, walls
        self.nb = solver.nb
        pl = solver.pl
        n_all, dim = len(p), p.dim
        wall_of, wall_tab = solver._wall_rows(walls)
        self.wall_of = wall_of
        offsets, index, seq, up_off, up_idx = solver.nb
        arrays = {"x": p.x, "v": p.v, "m": p.m, "h": p.h, "rho": p.rho, "mat": p.mat, "table": pl.table,
                  "params": pl.params, "offsets": offsets, "index": index, "wall_of": wall_of,
                  "wall_tab": wall_tab, "seq": seq, "up_off": up_off, "up_idx": up_idx}
        kinds = {name: stage_kind(kind) for name, kind in {**CORE_STAGE_ARRAYS, **pl.stage_arrays}.items()}
        for name, kind in kinds.items():  # a row no stage writes reads as NaN, never as stale memory
            arrays[name] = np.full(field_shape_of(kind, n_all, dim), np.nan)
        if pl.options.wall_push:  # each wall's push from its image pairs (`mpisph.solver.power_meter.wall_pushed`)
            arrays["wall_acc"] = np.zeros((n_all, max(pl.options.n_walls, 1), dim))
        if pl.options.ledger:  # the power meter's channels (`mpisph.solver.power_meter`), zeroed by each rates call
            loops = make_loops(pl.options)
            arrays["ledger_acc"] = np.zeros((n_all, loops.n_sinks, len(loops.channels), dim))
        for name in dict(pl.options.at):
            if name not in arrays:
                arrays[name] = p.arrays[name]
        self.arrays = arrays
        self.st = state(pl.options, arrays)
        self.work = work_arrays(pl.options, n_all)  # the loops' per-row sums, kept while the evaluation serves
        #: what the ghosts and the wall images receive after `prepare` (`PrepareStage`), as (n, w) row views
        views = row_views([(name, arrays[name]) for name in pl.ghost_arrays], n_all, "ghost arrays")
        self.ghost_arrays = tuple(zip(pl.ghost_arrays, views))
        self.mirror_arrays = tuple((name, v, kinds[name]) for name, v in self.ghost_arrays)

    def serves(self, solver, p, domain, walls) -> bool:
        """True when these arrays serve the next evaluation too: the same rows, lists and mirrors (between
        Verlet rebuilds). Every stage overwrites the work arrays it uses before reading them."""
        return (self.p is p and self.nb is solver.nb and self.domain is domain and self.walls is walls
                and all(self.arrays[k] is a for k, a in p.arrays.items() if k in self.arrays)
                and (not solver.opts.n_walls or self.wall_of is walls.wall_of))  # the mirrors of the same build


#: stage arrays that are a single work buffer of the loops, which allocate nothing
WORK_BUFFERS = {"matrix": lambda dim: (1, dim, dim), "triple": lambda dim: (1, 3), "matrix3": lambda dim: (1, 3, 3)}


def stage_kind(kind):
    """A stage array's declared kind as the solver uses it: the name of a single work buffer (`WORK_BUFFERS`), or
    the `mpisph.fieldspec.Shape` of an array of one row per particle (given as one or by its name)."""
    if isinstance(kind, str) and kind in WORK_BUFFERS:
        return kind
    if not is_shape(kind):
        raise ValueError(f"stage array kind {kind!r}: allowed scalar, vector, tensor, {', '.join(WORK_BUFFERS)}")
    return shape_of(kind)


def field_shape_of(kind, n: int, dim: int) -> tuple[int, ...]:
    """Shape of a stage array: one row per particle (a `Shape` or its name, as particle fields), or one of the
    single work buffers (`WORK_BUFFERS`)."""
    kind = stage_kind(kind)
    return WORK_BUFFERS[kind](dim) if isinstance(kind, str) else kind.rows(n, dim)


class NeighbourStage:
    """The neighbour lists (unless the step's lists are in use), then the evaluation's arrays: the kept ones while
    they serve (between Verlet rebuilds), else new ones (`Evaluation`)."""

    name = "neighbours"
    sends = ()

    def run(self, solver, step):
        if not solver.step_nb:
            solver.nb = None  # free the old lists before building new ones
            solver.nb = solver.neighbours(step.p)
        ev = solver.last
        if ev is None or not ev.serves(solver, step.p, step.domain, step.walls):
            ev = Evaluation(solver, step.p, step.domain, step.walls)
        step.ev = ev


class PrepareStage:
    """`prepare` on the owned rows, then the ghosts and wall images get what the pair terms read on them."""

    name = "eos"

    def __init__(self, pl):
        self.sends = tuple(pl.ghost_fields) + tuple(pl.ghost_arrays)

    def run(self, solver, step):
        ev = step.ev
        p, n = ev.p, ev.p.n_local
        solver.prepare(n, ev.st)
        if solver.pl.rigid_bodies:
            c = ev.arrays["c"][:n]
            c[solver.table[p.mat[:n], _RIGID] > 0] = 0.0  # a rigid body carries no sound wave
        names = solver.pl.ghost_fields
        ev.domain.refresh(p, names, ev.ghost_arrays)
        if ev.walls:
            ev.walls.refresh(p, names, ev.mirror_arrays)


class EffectStage:
    """An effect's stage over the owned rows before the pair loop (its compiled `before_pairs` function); then
    the fields it declares go to the ghosts and the wall images."""

    def __init__(self, name, fn, refresh):
        self.name, self.fn, self.sends = name, fn, tuple(refresh)

    def run(self, solver, step):
        ev = step.ev
        self.fn(ev.p.n_local, ev.st)
        if self.sends:
            ev.domain.refresh(ev.p, self.sends)
            if ev.walls:
                ev.walls.refresh(ev.p, self.sends)


class PairStage:
    """The pair loop over the owned rows: the rates."""

    name = "pairs"
    sends = ()

    def run(self, solver, step):
        ev = step.ev
        p, n, dim = ev.p, ev.p.n_local, ev.p.dim
        opts = solver.opts
        ev.dxdt = np.empty((n, dim))
        ev.dvdt = np.empty((n, dim))
        ev.drho = np.empty(n)
        ev.dS = np.empty((n, dim, dim)) if solver.solid else np.zeros((0, dim, dim))
        ev.mu_max = np.empty(n)
        ev.wall_an = np.empty((n, opts.n_walls))
        boundary = p.boundary if opts.boundary else np.zeros(0, dtype=np.int8)
        if opts.ledger:
            ev.arrays["ledger_acc"][:] = 0.0
        if opts.wall_push:
            ev.arrays["wall_acc"][:] = 0.0
        solver.pair_loop(n, ev.st, boundary, ev.dxdt, ev.dvdt, ev.drho, ev.dS, ev.mu_max, ev.wall_an,
                         solver.counters, ev.work)
        if opts.wall_push:  # the normal push of each wall (m/s^2, > 0 into the body; 0 where it would pull)
            tab = ev.st[WALL_TAB]
            for k in range(opts.n_walls):
                an = ev.arrays["wall_acc"][:n, k, int(tab[k, 0])] * tab[k, 1]
                ev.wall_an[:, k] = np.where(an > 0.0, an, 0.0)
        if opts.ledger:  # the power meter's row channels (`mpisph.solver.power_meter`)
            a = ev.arrays
            ev.power, ev.channel_acc = power_meter.finish(
                a["ledger_acc"], n, p.m, p.v, ev.dvdt, a["vol"], a["pressure"], ev.drho, p.rho, ev.work[0][:, 0],
                a.get("Slim"), ev.wall_an if opts.n_walls else None)


class RigidStage:
    """Each rigid body's particles move as one: its accelerations projected, density and stress frozen."""

    name = "rigid"
    sends = ()

    def run(self, solver, step):
        ev = step.ev
        rigid_accelerations(ev.p, ev.dvdt, ev.domain, solver.pl.rigid_bodies)
        solver._freeze_rigid(ev.p, ev.drho, ev.dS)


@dataclass
class Step:
    """What one evaluation's stages are handed: the rows, the domain, the walls; `ev` once the lists exist."""

    p: object
    domain: object
    walls: object
    ev: Evaluation | None = None


class LocalSolver:
    """Evaluates the right-hand side for one frozen set of effects (see `mpisph.solver.pipeline.Pipeline`)."""

    def __init__(self, pipeline, table: np.ndarray):
        self.pl = pipeline
        self.opts = pipeline.options
        self.solid = "S" in pipeline.integrated  # the loops' dS output is integrated
        self.table = table
        self.loops = make_loops(self.opts)
        self.prepare = self.loops.prepare  # the compiled loops (the pair loop's arguments are replayed by bench)
        self.pair_loop = self.loops.rates
        self.strain_loop = self.loops.strain_rates
        #: one evaluation, in order: each stage runs, then sends the ghosts (and wall images) what it lists
        self.stages = [NeighbourStage(), PrepareStage(pipeline)]
        self.stages += [EffectStage(name, fn, refresh) for name, fn, refresh in self.loops.before]
        self.stages.append(PairStage())
        if pipeline.rigid_bodies:
            self.stages.append(RigidStage())
        #: seconds spent in each stage (wall clock; CPU (thread) time too when `clock_cpu`), summed over calls
        self.stage_seconds = dict.fromkeys((st.name for st in self.stages), 0.0)
        self.stage_cpu_seconds = dict.fromkeys(self.stage_seconds, 0.0)
        self.clock_cpu = False
        self.counters = np.zeros(1, dtype=np.int64)  # [correction-matrix resets]
        self.cell_size = None  # set by the driver from the global largest h
        self.nb = None
        self.step_nb = False  # True while begin_step's lists are in use
        self.last = None  # the last Evaluation (its state is reused by strain_rates)

    def neighbours(self, p, pad: float = 0.0):
        """CSR neighbour lists of the owned rows among all rows, padded by `pad` (m), and the half lists the pair
        loops take each pair once from: (offsets, index, seq, up_off, up_idx) (`neighbours.half_lists`)."""
        offsets, index = neighbours.build(p.x, p.h, p.gid, p.n_local, self.pl.max_neighbours, self.cell_size, pad)
        n_real = len(p) - int(np.count_nonzero(p.gid >= MIRROR_GID))  # the wall images come after every particle
        return (offsets, index, *neighbours.half_lists(offsets, index, p.gid, p.n_local, n_real))

    def pair_work(self) -> np.ndarray:
        """The owned rows' shares of the pair loops' work with the current lists (`neighbours.pair_work`)."""
        offsets, index, seq = self.nb[:3]
        return neighbours.pair_work(offsets, index, len(seq))  # one turn per particle row: the rows before the images

    def begin_step(self, p, pad: float) -> None:
        """Build the step's neighbour lists once, padded so they hold for every stage of the step."""
        self.nb = None
        self.nb = self.neighbours(p, pad)
        self.step_nb = True

    def schedule(self) -> list[dict]:
        """The stages of one evaluation in order, each with what it sends to the ghosts after it (summary.json)."""
        return [{"stage": st.name, "sends": list(st.sends)} for st in self.stages]

    def rates(self, p, domain, walls=None) -> Derivatives:
        step = Step(p, domain, walls)
        clock, cpu = time.perf_counter, time.thread_time
        for stage in self.stages:
            t0 = clock()
            c0 = cpu() if self.clock_cpu else 0.0
            stage.run(self, step)
            self.stage_seconds[stage.name] += clock() - t0
            if self.clock_cpu:
                self.stage_cpu_seconds[stage.name] += cpu() - c0
        ev = self.last = step.ev
        n = p.n_local
        return Derivatives(ev.dxdt, ev.dvdt, ev.drho, ev.dS if self.solid else None,
                           ev.arrays["c"][:n], ev.mu_max, ev.wall_an if self.opts.n_walls else None,
                           {f: ev.arrays[a][:n] for f, a in self.pl.rates.items()},
                           power=ev.power if self.opts.ledger else None,
                           channel_acc=ev.channel_acc if self.opts.ledger else None,
                           n_pairs=int(self.nb[0][-1]))

    def _wall_rows(self, walls):
        """(wall_of, wall_tab) for the loops: empty unless a wall is non-adhesive or has a contact alpha."""
        if not self.opts.n_walls:
            return np.zeros(0, dtype=np.int8), np.zeros((0, 4))
        return walls.wall_of, walls.table

    def strain_rates(self, p):
        """(drho, dS) of the owned rows from the current velocities, reusing the neighbour lists and the stage
        arrays of the last `rates` call (positions, rho and S must not have changed since; v may have).

        Ghost velocities must be current (refresh "v" first). dS is None without solid stress.
        """
        ev = self.last
        n, dim = p.n_local, p.dim
        drho = np.empty(n)
        dS = np.empty((n, dim, dim)) if self.solid else np.zeros((0, dim, dim))
        self.strain_loop(n, ev.st, ev.wall_an, drho, dS, self.counters, ev.work)
        if self.pl.rigid_bodies:
            self._freeze_rigid(p, drho, dS)
        if self.opts.ledger:  # the work rates on the material with these velocities (`mpisph.solver.power_meter`)
            a = ev.arrays
            ev.strain_material = power_meter.material(n, a["vol"], a["pressure"], drho, p.rho, ev.work[0][:, 0],
                                                      a.get("Slim"))
        return drho, dS if self.solid else None

    def _freeze_rigid(self, p, drho, dS) -> None:
        """A rigid particle's density and stress do not evolve."""
        rig = self.table[p.mat[:p.n_local], _RIGID] > 0
        drho[rig] = 0.0
        if self.solid:
            dS[rig] = 0.0

