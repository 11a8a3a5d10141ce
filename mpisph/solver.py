"""The local solver: from owned + ghost particles to the time derivatives of the owned ones. It knows nothing
about MPI (the domain object it is handed refreshes ghost fields).

`LocalSolver.rates(p, domain)` runs the pipeline's stages in order, each an object with a `run`: the neighbour
search (unless the step's lists are in use); `prepare` (the EOS and the effects' stage quantities) on the owned
rows, then one refresh that sends the ghosts what the pair terms read there (`Pipeline.ghost_fields`, e.g. x and
v, and the prepared `Pipeline.ghost_arrays`, e.g. p, 1/rho, V and the limited deviator) and mirrors them on the
walls' images; the effects' stages before the pair loop (e.g. `contact_alpha`), each followed by the refresh on
ghosts and wall mirrors of the fields it declares; the pair loop; and the rigid-body projection. Which stages
exist is decided once, from the scene (`mpisph.pipeline`, from `mpisph.effects`).

A ghost's prepared values are its owner's: the same function of the same row, so the same bits as if the ghost
had computed them, and no rank evaluates the EOS of a particle it does not own. A wall image's are its source's,
reflected as the stage array's kind says (`mpisph.walls`). Stage-array rows that no refresh writes stay NaN.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import neighbours
from .materials import RIGID as _RIGID
from .pair_loop import make_loops, state, work_arrays
from .particles import row_views, shape_of
from .pipeline import CORE_STAGE_ARRAYS
from .rigid import rigid_accelerations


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
        offsets, index = solver.nb
        arrays = {"x": p.x, "v": p.v, "m": p.m, "h": p.h, "rho": p.rho, "mat": p.mat, "table": pl.table,
                  "params": pl.params, "offsets": offsets, "index": index, "wall_of": wall_of,
                  "wall_tab": wall_tab}
        kinds = {**CORE_STAGE_ARRAYS, **pl.stage_arrays}
        for name, kind in kinds.items():  # a row no stage writes reads as NaN, never as stale memory
            arrays[name] = np.full(field_shape_of(kind, n_all, dim), np.nan)
        for name in dict(pl.options.at):
            if name not in arrays:
                arrays[name] = p.arrays[name]
        self.arrays = arrays
        self.st = state(pl.options, arrays)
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


def field_shape_of(kind: str, n: int, dim: int) -> tuple[int, ...]:
    """Shape of a stage array: one row per particle ("scalar", "vector", "tensor", as particle fields), or one of
    the single work buffers (`WORK_BUFFERS`)."""
    if kind in WORK_BUFFERS:
        return WORK_BUFFERS[kind](dim)
    if kind not in ("scalar", "vector", "tensor"):
        raise ValueError(f"stage array kind {kind!r}: allowed scalar, vector, tensor, {', '.join(WORK_BUFFERS)}")
    return shape_of(kind, n, dim)


class NeighbourStage:
    name = "neighbours"

    def run(self, solver, p):
        if not solver.step_nb:
            solver.nb = None  # free the old lists before building new ones
            solver.nb = solver.neighbours(p)


class PrepareStage:
    """`prepare` on the owned rows, then the ghosts and wall images get what the pair terms read on them."""

    name = "eos"

    def run(self, solver, ev):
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
    """An effect's stage over the owned rows before the pair loop; then its declared fields go to the ghosts.

    Its compiled function is the solver attribute of the stage's name (e.g. `solver.contact_alpha`)."""

    def __init__(self, name, refresh):
        self.name, self.refresh = name, refresh

    def run(self, solver, ev):
        getattr(solver, self.name)(ev.p.n_local, ev.st)
        if self.refresh:
            ev.domain.refresh(ev.p, self.refresh)
            if ev.walls:
                ev.walls.refresh(ev.p, self.refresh)


class PairStage:
    name = "pairs"

    def run(self, solver, ev):
        p, n, dim = ev.p, ev.p.n_local, ev.p.dim
        opts = solver.opts
        ev.dxdt = np.empty((n, dim))
        ev.dvdt = np.empty((n, dim))
        ev.drho = np.empty(n)
        ev.dS = np.empty((n, dim, dim)) if solver.solid else np.zeros((0, dim, dim))
        ev.mu_max = np.empty(n)
        ev.wall_an = np.empty((n, opts.n_walls))
        boundary = p.boundary if opts.boundary else np.zeros(0, dtype=np.int8)
        solver.pair_loop(n, ev.st, boundary, ev.dxdt, ev.dvdt, ev.drho, ev.dS, ev.mu_max, ev.wall_an,
                         solver.counters, work_arrays(opts))


class RigidStage:
    name = "rigid"

    def run(self, solver, ev):
        rigid_accelerations(ev.p, ev.dvdt, ev.domain, solver.pl.rigid_bodies)
        solver._freeze_rigid(ev.p, ev.drho, ev.dS)


class LocalSolver:
    """Evaluates the right-hand side for one frozen set of effects (see `mpisph.pipeline.Pipeline`)."""

    def __init__(self, pipeline, table: np.ndarray):
        self.pl = pipeline
        self.opts = pipeline.options
        self.solid = "S" in pipeline.integrated  # the loops' dS output is integrated
        self.table = table
        self.loops = make_loops(self.opts)
        # the compiled loops, as attributes the benchmarks' stage clock can wrap
        self.prepare = self.loops.prepare
        self.pair_loop = self.loops.rates
        self.strain_loop = self.loops.strain_rates
        self.stages = [NeighbourStage(), PrepareStage()]
        for name, fn, refresh in self.loops.before:
            setattr(self, name, fn)
            self.stages.append(EffectStage(name, refresh))
        self.stages.append(PairStage())
        if pipeline.rigid_bodies:
            self.stages.append(RigidStage())
        self.counters = np.zeros(1, dtype=np.int64)  # [correction-matrix resets]
        self.cell_size = None  # set by the driver from the global largest h
        self.nb = None
        self.step_nb = False  # True while begin_step's lists are in use
        self.last = None  # the last Evaluation (its state is reused by strain_rates)

    def neighbours(self, p, pad: float = 0.0):
        """CSR neighbour lists of the owned rows among all rows, padded by `pad` (m)."""
        return neighbours.build(p.x, p.h, p.gid, p.n_local, self.pl.max_neighbours, self.cell_size, pad)

    def begin_step(self, p, pad: float) -> None:
        """Build the step's neighbour lists once, padded so they hold for every stage of the step."""
        self.nb = None
        self.nb = self.neighbours(p, pad)
        self.step_nb = True

    def rates(self, p, domain, walls=None) -> Derivatives:
        self.stages[0].run(self, p)
        ev = self.last
        if ev is None or not ev.serves(self, p, domain, walls):
            ev = Evaluation(self, p, domain, walls)
        for stage in self.stages[1:]:
            stage.run(self, ev)
        self.last = ev
        n = p.n_local
        return Derivatives(ev.dxdt, ev.dvdt, ev.drho, ev.dS if self.solid else None,
                           ev.arrays["c"][:n], ev.mu_max, ev.wall_an if self.opts.n_walls else None,
                           {f: ev.arrays[a][:n] for f, a in self.pl.rates.items()}, n_pairs=int(self.nb[0][-1]))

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
        self.strain_loop(n, ev.st, ev.wall_an, drho, dS, self.counters, work_arrays(self.opts))
        if self.pl.rigid_bodies:
            self._freeze_rigid(p, drho, dS)
        return drho, dS if self.solid else None

    def _freeze_rigid(self, p, drho, dS) -> None:
        """A rigid particle's density and stress do not evolve."""
        rig = self.table[p.mat[:p.n_local], _RIGID] > 0
        drho[rig] = 0.0
        if self.solid:
            dS[rig] = 0.0

