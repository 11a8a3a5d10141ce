"""A running simulation: particles, the domain, the local solver, walls, time and the step loop.

Per step: the halo (below), the integrator's stages (each evaluation sending the ghosts what they need), then
the committed Sirono update and plastic limiting, then the check for non-finite values of the rank's own rows. Its
collective part rides on the next step's first reduction (so every rank stops together, at the start of the next
step, naming the step that made the value); `check_finite` does it at once and ends `run`.

The halo: `decompose` (migration/rebalance), `build_halo` with reach 2 h_max + skin h_max, the wall mirrors and
the neighbour lists padded by skin h_max are built together. With Verlet lists (`numerics.verlet = true`, the
default) they live for many steps: a list misses no pair closer than 2 h_ij while every particle is within
skin h_max / 2 of its position at the build. At the start of each step the largest displacement since the build,
d, and the largest speed, v_max, are reduced over all ranks (every rank decides alike, on any rank count); the
lists are rebuilt when the budget left, skin h_max / 2 - d, is below 1.25 v_max dt (dt of the previous step, or
of this one where the integrator knows it already, as leapfrog does). Otherwise the same owned
rows, ghosts, mirrors and lists serve, and the time step is held below (skin h_max / 2 - d) / v_max
(`mpisph.solver.timestep`), so the budget also covers the step's own motion. Between rebuilds the ghosts and mirrors
change only where an evaluation sends them what its pair terms read (after `prepare` on the owned rows:
`mpisph.solver.local_solver`); constant fields (gid, m, h, mat, ...) travelled with the build, and fields read on owned rows
only (rho0', K, rho_c+-, S, work) stay home.
Right after a build (d = 0) that limit is skin h_max / (2 v_max), the limit of a run that rebuilds every step
(`numerics.verlet = false`). A snapshot stores the positions of the last build (`x_build`); a run resumed from
it first takes the same keep-or-rebuild decision as the uninterrupted run and, where that keeps the build, builds
its lists, halo and mirrors again from the stored positions (`_build`), so it rebuilds on the same steps with
the same displacement budget: writing a snapshot never changes the run (bitwise resume, any output schedule).
"""
from __future__ import annotations

import functools
import math
import time

import numpy as np
from numba import njit

from ..scene import geometry
from ..scene.initial_fields import GaussianField
from ..physics import kernels
from . import pipeline
from ..effects import Effect, Hooks, exports
from .domain import SerialDomain
from .integrators import INTEGRATORS
from .neighbours import NeighbourError
from .particles import Particles
from .local_solver import LocalSolver
from .timestep import global_step
from .walls import Walls

#: fields a snapshot holds that are not state: recomputed, never read back
OUTPUT_ONLY = ("p",)


@njit(cache=True)
def _largest_squares(x, x_build, v, n):
    """(max_i |x_i - x_build_i|^2, max_i |v_i|^2) over rows 0..n-1 (m^2, m^2/s^2), components summed in order."""
    d2 = v2 = 0.0
    for i in range(n):
        sd = sv = 0.0
        for a in range(x.shape[1]):
            t = x[i, a] - x_build[i, a]
            sd += t * t
            sv += v[i, a] * v[i, a]
        d2 = max(d2, sd)
        v2 = max(v2, sv)
    return d2, v2


@njit(cache=True)
def _first_non_finite_rows(views, gid, n):
    """(smallest gid, index of the first view holding it) over rows 0..n-1 with a non-finite value in some (n, w)
    view; (inf, -1) if every value is finite."""
    bad_gid, bad_field = np.inf, -1
    k = 0
    for v in views:
        for i in range(n):
            for c in range(v.shape[1]):
                if not np.isfinite(v[i, c]):
                    if gid[i] < bad_gid:
                        bad_gid, bad_field = float(gid[i]), k
                    break
        k += 1
    return bad_gid, bad_field


class NonFiniteError(RuntimeError):
    """A field became NaN or infinite."""


def compile_scene(scene: dict):
    """The first stage of a `Simulation`: the scene's pipeline (its enabled effects, fields, stage arrays and the
    composed loops, `mpisph.solver.pipeline.build`)."""
    return pipeline.build(scene)


def initial_particles(scene: dict, pl, rank: int = 0, size: int = 1) -> Particles:
    """The scene's particles with gid % size == rank (every rank builds the same global set)."""
    dim = scene["scene"]["dim"]
    data = geometry.build_bodies(scene)
    n = len(data["m"])
    keep = np.arange(n) % size == rank
    p = Particles.empty(dim, int(keep.sum()), pl.fields)
    p.gid[:] = np.arange(n, dtype=np.int64)[keep]
    for k in ("x", "v", "m", "h", "rho", "mat"):
        p.arrays[k][:] = data[k][keep]
    for k in ("boundary", "body", "piece", "sponge_rate"):
        if k in p:
            p.arrays[k][:] = data[k][keep]
    for effect, _ in pl.effect_options():
        effect.initialise(p, Hooks(scene, pl.table, np.zeros(len(effect.counters), dtype=np.int64), GaussianField))
    return p


class Simulation:
    """Owns the state of one run; `advance()` takes one step, `run()` is the step loop (end time, step cap, stop
    rule, observer)."""

    def __init__(self, scene: dict, domain=None, particles: Particles | None = None, pl=None):
        """Built in three stages, each of which a caller may do itself and hand in:
        1. compile: `pl = compile_scene(scene)`, the scene's pipeline of effects (its loops compile, or load from
           numba's cache, at their first call);
        2. particles: `initial_particles(scene, pl, rank, size)`, this rank's share of the scene's bodies (or a
           snapshot's rows for a resumed run);
        3. decomposition: here, `domain.decompose` hands each rank its own rows (SerialDomain on one rank)."""
        self.scene = scene
        self.pl = compile_scene(scene) if pl is None else pl
        self.domain = domain or SerialDomain()
        self.solver = LocalSolver(self.pl, self.pl.table)
        self.walls = Walls(scene["walls"], scene["scene"]["dim"])
        self.integrate = INTEGRATORS[scene["numerics"]["integrator"]]
        self.numerics = scene["numerics"]
        if particles is None:
            particles = initial_particles(scene, self.pl, self.domain.rank, self.domain.size)
        output_only = (*OUTPUT_ONLY, *exports.names())  # written out, never state
        particles = Particles(particles.dim, {k: a for k, a in particles.arrays.items() if k not in output_only},
                              particles.n_local)
        self.p = self.domain.decompose(particles)  # a resumed run's x_build travels with its rows
        self._resume_x_build = self.p.arrays.pop("x_build", None)  # positions of the stored run's last build (m)
        self.h_max = self.domain.max(float(self.p.h.max()) if len(self.p) else 0.0)
        self.solver.cell_size = (kernels.SUPPORT + self.numerics["skin"]) * self.h_max  # >= padded search radius
        self.skin = self.numerics["skin"]
        self.reach = kernels.SUPPORT * self.h_max + self.skin * self.h_max
        self.t = 0.0
        self.step = 0
        self.dt = 0.0
        self.dt_next = None
        #: the enabled effects' event counts (Effect.counters), by effect name: this rank's share
        self.counts = {e.name: np.zeros(len(e.counters), dtype=np.int64)
                       for e, _ in self.pl.effect_options() if e.counters}
        #: what each enabled effect's Python hooks are handed (its counters are views of `counts`)
        self.hooks = {e.name: Hooks(scene, self.pl.table, self.counts.get(e.name, np.zeros(0, dtype=np.int64)),
                                    GaussianField) for e, _ in self.pl.effect_options()}
        #: the enabled effects' time-step limits (Effect.dt_limit), for mpisph.solver.timestep
        self.dt_limits = tuple((e.name, functools.partial(e.dt_limit, table=self.pl.table, opts=o))
                               for e, o in self.pl.effect_options() if type(e).dt_limit is not Effect.dt_limit)
        self.n_reflected = 0  # particles put back across a wall plane (Walls.keep_inside)
        #: with the energy ledger and wall friction: what the friction changed each owned row's kinetic energy by in
        #: the last step (J, <= 0; `Walls.apply_friction`)
        self.ledger_friction = bool(scene["diagnostics"]["energy_ledger"]) and self.walls.has_friction
        self.friction_energy = None
        #: the contact effect's weld pressure (Pa), which a wall's cohesion reads (inf without the effect)
        self.weld_pressure = float(scene["contact"]["weld_pressure"]) if scene["effects"].get("contact") else np.inf
        self.n_pairs = 0
        self.timings = {"rates": 0.0, "halo": 0.0, "commit": 0.0}
        self.last_rates = None
        self.n_ghost_rows = 0  # summed over halo builds (halo ghosts + wall mirrors)
        self.n_halo_builds = 0  # Verlet rebuilds (halo, mirrors and neighbour lists together)
        self.force_rebuild = False  # the next step rebuilds (set by a caller that changed the particles)
        self._q = None  # owned + ghost + mirror rows of the last build
        self._x_build = None  # owned positions at the last build (m)
        self._p_view = None  # self.p when it is a view of the owned rows of the kept build
        self._p_view_of = None  # the build _p_view views
        self.moved = 0.0  # largest displacement since the last build over all ranks (m), at the step's start
        self._unchecked = None  # this rank's (gid, field) of the first non-finite value after the last step
        self._work_of = None  # (work array, neighbour offsets) whose counts `evaluate` wrote last

    # ---- pieces the integrators call ---------------------------------------------------------------------
    def halo(self) -> Particles:
        t0 = time.perf_counter()
        if not self._needs_rebuild():
            if self._q is None:  # resumed where the stored run kept its build: build it again, the same lists
                q = self._build(self._resume_x_build)
                self.timings["halo"] += time.perf_counter() - t0
                return q
            q = self._q
            n = q.n_local
            if self.p is not self._p_view:  # owned rows that are not already q's own (see `commit`)
                for name, arr in self.p.arrays.items():
                    q.arrays[name][:n] = arr
            self.timings["halo"] += time.perf_counter() - t0
            return q  # each evaluation sends the ghosts and mirrors what its pair terms read (`mpisph.solver.local_solver`)
        self.moved = 0.0
        q = self._build()
        self.n_ghost_rows += len(q) - q.n_local
        self.n_halo_builds += 1
        self.timings["halo"] += time.perf_counter() - t0
        return q

    def _build(self, x_build: np.ndarray | None = None) -> Particles:
        """Migrate, build the halo, the wall mirrors and the neighbour lists from the owned positions, or, given
        `x_build` (the owned rows' positions at the stored run's last build, m), from those: the same lists,
        ghosts and mirrors as that build; the owned rows then get their present positions back (the ghosts' and
        mirrors' come with the evaluation's refresh)."""
        self.force_rebuild = False
        self._resume_x_build = None
        p = self.p
        if x_build is not None:
            p = Particles(p.dim, {**p.arrays, "x": x_build, "x_build": p.x}, p.n_local)
        self.p = self.domain.decompose(p)
        q = self.domain.build_halo(self.p, self.reach)
        x_now = None
        if x_build is not None:
            n = q.n_local
            x_now = q.arrays.pop("x_build")[:n]
        if self.walls:
            q = self.walls.add(q, self.reach)
        try:
            self.solver.begin_step(q, self.skin * self.h_max)  # one list per step: the halo skin covers the motion
        except NeighbourError as e:
            raise NeighbourError(f"step {self.step}: {e}") from None
        if self.numerics["verlet"]:  # kept only where later steps reuse them
            self._q = q
            self._x_build = q.x[: q.n_local].copy()
        if x_now is not None:
            q.x[: q.n_local] = x_now
            self.p = q.owned()
        return q

    def _needs_rebuild(self) -> bool:
        """True on every rank when the lists must be rebuilt; sets `moved`. Collective: one reduction, which also
        carries the finiteness check of the last step (`_raise_if_non_finite`)."""
        x_build = self._x_build if self._q is not None else self._resume_x_build
        keep = not (x_build is None or self.force_rebuild or self.skin == 0.0 or not self.numerics["verlet"])
        if not keep and self._unchecked is None:
            return True
        moved = vmax = 0.0
        n = self.p.n_local
        if keep and n:
            d2, v2 = _largest_squares(self.p.x, x_build, self.p.v, n)
            moved, vmax = math.sqrt(d2), math.sqrt(v2)
        bad_gid = self._unchecked[0] if self._unchecked is not None else np.inf
        moved_g, vmax_g, bad_g = self.domain.maxima([moved, vmax, -bad_gid])
        if self._unchecked is not None:
            self._raise_if_non_finite(-bad_g)
        if not keep:
            return True
        self.moved = float(moved_g)
        budget = 0.5 * self.skin * self.h_max - self.moved
        dt = self.dt if self.dt_next is None else self.dt_next  # leapfrog knows this step's dt already
        return budget <= 1.25 * float(vmax_g) * dt

    def refresh(self, q: Particles, names) -> None:
        t0 = time.perf_counter()
        self.domain.refresh(q, names)
        if self.walls:
            self.walls.refresh(q, names)
        self.timings["halo"] += time.perf_counter() - t0

    def evaluate(self, q: Particles):
        t0 = time.perf_counter()
        try:
            k = self.solver.rates(q, self.domain, self.walls)
        except NeighbourError as e:
            raise NeighbourError(f"step {self.step}: {e}") from None
        if "work" in q:
            off = self.solver.nb[0]
            if self._work_of is None or self._work_of[0] is not q.work or self._work_of[1] is not off:
                q.work[: q.n_local] = self.solver.pair_work()  # changes only with the lists
                self._work_of = (q.work, off)
        self.n_pairs += k.n_pairs
        self.timings["rates"] += time.perf_counter() - t0
        self.last_rates = k
        return k

    def time_step(self, q: Particles, k) -> float:
        return global_step(q, k, self.numerics, self.h_max, self.skin, self.domain, self.step, self.moved,
                           self.dt_limits)

    def commit(self, q: Particles, k) -> None:
        """The effects' committed updates (Sirono, von Mises) of the owned rows; keep only owned rows."""
        t0 = time.perf_counter()
        n = q.n_local
        last = self.solver.last.arrays if self.solver.last is not None else {}
        for effect, opts in self.pl.effect_options():
            hooks = self.hooks[effect.name]
            hooks.last_evaluation = last
            effect.commit(q, hooks, opts)
        if self.walls:
            self.n_reflected += self.walls.keep_inside(q, n)
        if self.numerics["verlet"] and q is self._q:
            # the owned rows stay in the kept build: views of them, so the next step that reuses the build
            # needs no copy back (a rebuild makes new arrays from these); the same views serve until then
            if self._p_view is None or self._p_view_of is not q:
                self._p_view = Particles(q.dim, {k: a[:q.n_local] for k, a in q.arrays.items()})
                self._p_view_of = q
            self.p = self._p_view
        else:
            self.p = q.owned()
        self.timings["commit"] += time.perf_counter() - t0

    # ---- what a snapshot keeps ---------------------------------------------------------------------------
    def snapshot_particles(self) -> Particles:
        """The owned rows to write: the state, the pressure of the last evaluation (`p`, Pa, for sigma = -p I + S)
        and the positions of the kept build (`x_build`, m, when the lists are kept between steps), from which a
        resumed run builds the same lists (`_build`)."""
        n = self.p.n_local
        arrays = {k: a[:n] for k, a in self.p.arrays.items()}
        last = self.solver.last
        if last is not None and "pressure" in last.arrays and len(last.arrays["pressure"]) >= n:
            arrays["p"] = np.ascontiguousarray(last.arrays["pressure"][:n])
        if last is not None:
            arrays.update(exports.arrays(self.pl, last, n))  # the enabled effects' exports (output only)
        if self._q is not None and self._x_build is not None and len(self._x_build) == n:
            arrays["x_build"] = self._x_build
        return Particles(self.p.dim, arrays, n)

    def counters(self) -> dict:
        """The run's event counts summed over the ranks (collective, one reduction): what summary.json reports
        (each enabled effect's declared counters, by name; the core's), kept by a snapshot so that a resumed
        run reports the whole run."""
        local = [int(v) for c in self.counts.values() for v in c]
        core = [int(self.n_reflected), int(self.solver.counters[0]), int(self.n_ghost_rows), int(self.n_pairs)]
        tot = [int(v) for v in np.asarray(self.domain.sum(np.array(local + core, dtype=np.int64))).reshape(-1)]
        effects_tot, core_tot = tot[:len(local)], tot[len(local):]
        by_effect, k = {}, 0
        for e, c in self.counts.items():
            by_effect[e] = effects_tot[k:k + len(c)]
            k += len(c)
        return {"effects": by_effect, "n_reflected": core_tot[0], "correction_resets": core_tot[1],
                "n_ghost_rows": core_tot[2], "n_pairs": core_tot[3], "n_halo_builds": int(self.n_halo_builds)}

    def count(self, name: str) -> int:
        """This rank's count of the event `name` that an enabled effect declares (`Effect.counters`), 0 when no
        enabled effect counts it."""
        for effect, _ in self.pl.effect_options():
            if name in effect.counters:
                return int(self.counts[effect.name][effect.counters.index(name)])
        return 0

    def restore_counters(self, c: dict) -> None:
        """Take the totals of `counters` (a resumed run): on rank 0, the other ranks start from zero."""
        root = self.domain.rank == 0
        for e, arr in self.counts.items():
            arr[:] = c["effects"].get(e, [0] * len(arr)) if root else 0
        self.n_reflected = c["n_reflected"] if root else 0
        self.solver.counters[0] = c["correction_resets"] if root else 0
        self.n_ghost_rows = c["n_ghost_rows"] if root else 0
        self.n_pairs = c["n_pairs"] if root else 0
        self.n_halo_builds = c["n_halo_builds"]

    # ---- stepping ----------------------------------------------------------------------------------------
    def advance(self) -> float:
        dt = self.integrate(self)
        if self.walls and self.last_rates is not None:
            if self.ledger_friction:  # the energy the friction takes, per row (J), for the energy ledger
                n = self.p.n_local
                e0 = np.einsum("ia,ia->i", self.p.v[:n], self.p.v[:n])
            self.walls.apply_friction(self.p, self.last_rates.wall_an, dt, self.weld_pressure)
            if self.ledger_friction:
                self.friction_energy = 0.5 * self.p.m[:n] * (np.einsum("ia,ia->i", self.p.v[:n], self.p.v[:n]) - e0)
        if "sponge_rate" in self.p:  # a truncated body's sponge layer (mpisph.scene.geometry.sponge_rates)
            n = self.p.n_local
            self.p.v[:n] *= np.exp(-self.p.sponge_rate[:n] * dt)[:, None]
        self.dt = dt
        self.t += dt
        self.step += 1
        self._unchecked = self._first_non_finite()  # reduced at the start of the next step, or by check_finite
        return dt

    def _first_non_finite(self) -> tuple[float, int]:
        """(smallest gid, field index) of this rank's non-finite integrated or checked values; (inf, -1) if none."""
        p = self.p
        names = self._checked_names
        views = p.float_row_views(names)
        if views is not None:
            return _first_non_finite_rows(views, p.gid, p.n_local)
        bad_gid, bad_field = np.inf, -1
        for k, name in enumerate(names):
            arr = p.arrays[name]
            if math.isfinite(float(arr.sum())):  # a NaN or inf makes the sum non-finite (so may an overflow)
                continue
            a = arr.reshape(len(p), int(np.prod(arr.shape[1:])))  # not -1: a rank may own no particle
            ok = np.isfinite(a).all(axis=1)
            if not ok.all():
                g = float(p.gid[~ok].min())
                if g < bad_gid:
                    bad_gid, bad_field = g, k
        return bad_gid, bad_field

    @property
    def _checked_names(self) -> tuple[str, ...]:
        return tuple(self.pl.integrated) + tuple(self.pl.checked)

    def _raise_if_non_finite(self, g_all: float) -> None:
        """Raise NonFiniteError on every rank when the smallest bad gid over all ranks, `g_all`, is finite."""
        bad_gid, bad_field = self._unchecked
        self._unchecked = None
        if np.isfinite(g_all):
            code = self.domain.min(float(bad_field) if bad_gid == g_all else np.inf)
            raise NonFiniteError(f"step {self.step}: non-finite {self._checked_names[int(code)]} of particle gid "
                                 f"{int(g_all)} at t = {self.t:.6e} s")

    def check_finite(self) -> None:
        """Raise NonFiniteError on every rank if a field of the current state is non-finite (collective).

        `advance` only looks at its own rows; the reduction rides on the next step's first one (`_needs_rebuild`).
        Call this after the last step of a loop of `advance` calls (`run` does)."""
        self._unchecked = self._first_non_finite()
        self._raise_if_non_finite(self.domain.min(self._unchecked[0]))

    def run(self, t_end: float | None = None, max_steps: int | None = None, callback=None, stop=None,
            every: int = 1, diagnostic=None) -> str:
        """The one step loop: step until `t_end` (s; default the scene's), the step count `max_steps` (counted from
        step 0 of the run; default the scene's) or the stop rule `stop` (`mpisph.solver.stop`), whichever comes first.
        After every `every`-th step `callback(sim)` is called (an observer; `every` counts from where this call
        started). The stop rule is asked on the steps it asks for, on every rank alike, and its verdict is made
        the same on every rank (reduced unless the rule is collective), so all ranks leave on the same step.
        `diagnostic`: what the rule's `start` gets (the run's scene diagnostic). Ends with the collective
        finiteness check of the last step. Returns why it stopped: 't_end', 'max_steps' or the rule's name."""
        t_end = self.scene["scene"]["t_end"] if t_end is None else t_end
        max_steps = self.scene["scene"]["max_steps"] if max_steps is None else max_steps
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise ValueError(f"every = {every!r}: allowed a whole number of steps >= 1")
        start = self.step
        if stop is not None:
            stop.start(self, diagnostic)
        why = None
        while why is None:
            if self.t >= t_end * (1 - 1e-12):
                why = "t_end"
                break
            if self.step >= max_steps:
                why = "max_steps"
                break
            self.advance()
            k = self.step - start
            if callback is not None and k % every == 0:
                callback(self)
            if stop is not None and k % stop.every == 0:
                verdict = bool(stop(self))
                if not stop.collective:
                    verdict = self.domain.max(1.0 if verdict else 0.0) > 0.0
                if verdict:
                    why = getattr(stop, "fired", None) or stop
                    why = why.name
        self.check_finite()
        return why

    # ---- diagnostics -------------------------------------------------------------------------------------
    def gather(self) -> Particles | None:
        """All owned particles on the root rank, sorted by gid."""
        return self.domain.gather_owned(self.p)

    def totals(self) -> dict:
        """Mass (kg), momentum (kg m/s) and kinetic energy (J), exact sums rounded once (bitwise reproducible)."""
        p = self.p
        n = p.n_local
        m = p.m[:n]
        v = p.v[:n]
        vals = np.column_stack([m, m[:, None] * v, 0.5 * m * np.einsum("ij,ij->i", v, v)])
        s = self.domain.exact_sum(vals)
        d = p.dim
        return {"mass": s[0], "momentum": s[1:1 + d], "kinetic_energy": s[1 + d]}
