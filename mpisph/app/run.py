"""The `run` command: set up the domain for the ranks at hand, step to the end, log progress, write the
resolved scene, snapshots (at the cadence of `OutputSchedule`) and `summary.json` into the output folder.

One folder holds one run. A new run refuses a folder that holds an earlier one unless told to overwrite it (it
then removes that run's files first). `--resume DIR` continues the run of DIR from its last complete snapshot:
beside each snapshot `snap_N.state.json` keeps what the particles do not (the event counters and the
diagnostics' history), so the resumed run's summary.json, bounce.csv, ... equal the uninterrupted run's. A run
that has reached its end refuses to resume and keeps its results.
"""
from __future__ import annotations

import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import ConfigError
from ..scene.reader import to_toml
from ..solver.neighbours import NeighbourError
from ..solver.simulation import NonFiniteError, Simulation, compile_scene
from ..solver.timestep import StepCollapse


def make_domain(scene: dict, comm=None):
    """SerialDomain on one rank, MPIDomain (decomposition package) on several."""
    if comm is None or comm.size == 1:
        from ..solver.domain import SerialDomain
        return SerialDomain()
    from ..decomposition.domain import MPIDomain
    dec = scene["decomposition"]
    axis = dec["axis"] if dec["axis"] == "auto" else "xyz".index(dec["axis"])
    weights = _work_weights if dec["weights"] == "neighbours" else None
    return MPIDomain(comm, method=dec["method"], axis=axis, rebalance_threshold=dec["rebalance_threshold"],
                     weights_fn=weights)


def _work_weights(p):
    """Each particle's work: its share of the pairs in the last evaluation (`neighbours.pair_work`; 1 before the
    first one)."""
    w = p.work[: p.n_local]
    return np.where(w > 0, w, 1.0)


class Progress:
    """Rank-0 progress: a bar on a terminal, plain periodic lines in a log, nothing with --quiet.

    The ETA extrapolates the progress made since `start_clock` (called after the first step, which compiles the
    scene's loops), measured from where the run (or the resumed part) started."""

    def __init__(self, sim: Simulation, t_end: float, max_steps: int, quiet: bool, every: int):
        self.sim, self.t_end, self.max_steps = sim, t_end, max_steps
        self.quiet = quiet or not sim.domain.is_root
        # a terminal or a notebook (Jupyter's kernel) redraws one line; a log gets plain lines every `every` steps;
        # the same choice on every rank (collectives below)
        self.tty = bool(sim.domain.bcast(sys.stdout.isatty() or "ipykernel" in sys.modules))
        self.every = max(1, every)
        self.start_clock()

    def _frac(self, sim) -> float:
        return max(sim.t / self.t_end, sim.step / self.max_steps)

    def start_clock(self) -> None:
        self.t0 = time.perf_counter()
        self.frac0 = self._frac(self.sim)

    def __call__(self, sim: Simulation) -> None:
        if sim.step % self.every and not self.tty:
            return
        n_total = sim.domain.sum(float(sim.p.n_local))  # collective on every rank
        n_max = sim.domain.max(float(sim.p.n_local))
        if self.quiet:
            return
        frac = self._frac(sim)
        wall = time.perf_counter() - self.t0
        done = frac - self.frac0
        eta = wall * (1 - frac) / done if done > 0 else float("nan")
        imb = n_max / (n_total / sim.domain.size) if n_total > 0 else 1.0
        line = (f"t = {sim.t:.4e} s  step {sim.step}  dt = {sim.dt:.3e} s  particles/rank {n_max:.0f} max  "
                f"imbalance {imb:.2f}  ETA {'-' if eta != eta else f'{eta:.0f}'} s")
        if self.tty:
            bar = "#" * int(30 * frac)
            print(f"\r[{bar:<30}] {100 * frac:5.1f}%  {line}", end="", flush=True)
        elif sim.step % self.every == 0:
            print(line, flush=True)

    def close(self) -> None:
        if self.tty and not self.quiet:
            print()


def resume_state(resume_dir: str | Path, comm=None):
    """(scene, particles share of this rank, meta, run state or None, notes) of the last complete snapshot in
    `resume_dir`; meta gains 'path'. notes: lines for the user (newer snapshots skipped and why, a missing run
    state). Rank 0 chooses the snapshot and reads the run state; every rank gets the same answer."""
    import tomllib

    from ..io.snapshot import SnapshotError, latest_snapshot, read_run_state, read_snapshot_rows
    from ..solver.particles import Particles
    from ..scene.reader import resolve
    choice = None
    if comm is None or comm.rank == 0:
        skipped = []
        path = latest_snapshot(resume_dir, skipped)
        notes = [f"skipped {p.name}: {why}" for p, why in skipped]
        choice = (path, notes)
    path, notes = comm.bcast(choice, root=0) if comm is not None else choice
    if path is None:
        extra = f" ({'; '.join(notes)})" if notes else ""
        raise SnapshotError(f"--resume {str(resume_dir)!r}: no complete mpisph snapshot in that folder{extra}")
    arrays, meta = read_snapshot_rows(path, comm)
    meta["path"] = str(path)
    state = None
    if comm is None or comm.rank == 0:
        state, why = read_run_state(path, meta)
        if state is None:
            notes.append(f"{why}: the event counts and diagnostics of summary.json cover only the resumed part")
    if comm is not None:
        state, notes = comm.bcast((state, notes), root=0)
    scene = resolve(tomllib.loads(meta["scene_toml"]), str(path))
    return scene, Particles(int(meta["dim"]), arrays), meta, state, notes


#: the files one run writes into its folder (glob patterns); `--overwrite` removes them before a new run
RUN_FILES = ("snap_*.h5", "snap_*.d", "snap_*.state.json", ".snap_*.tmp-*", "summary.json", "scene.toml",
             "failed_step_*_rank_*.npz", "bounce.csv", "bounce_velocity.png", "bounce_compaction.png",
             "fragments.csv", "fragmentation.png", "penetration.csv", "trajectory.csv", "axis_profile.csv",
             "cumulated_volume.csv", "deceleration.png", "vtu")


def earlier_run(out: Path) -> list[str]:
    """Names of an earlier run's snapshots and summary in folder `out` (sorted; empty when there is none)."""
    if not out.is_dir():
        return []
    return sorted(e.name for pat in ("snap_*.h5", "summary.json") for e in out.glob(pat))


def clear_run(out: Path) -> None:
    """Remove the files of an earlier run (RUN_FILES) from `out`; other files stay."""
    import shutil
    for pat in RUN_FILES:
        for e in out.glob(pat):
            if e.is_dir() and not e.is_symlink():
                shutil.rmtree(e)
            else:
                e.unlink(missing_ok=True)


def _prepare_out(out: Path, domain, overwrite: bool, resumed: bool) -> None:
    """Rank 0 checks `out` (one run per folder) and clears it with `overwrite`; every rank raises alike."""
    verdict = None
    if domain.is_root:
        found = [] if resumed else earlier_run(out)
        if found and not overwrite:
            shown = ", ".join(found[:3]) + (f" and {len(found) - 3} more" if len(found) > 3 else "")
            verdict = (f"--out {str(out)!r} holds an earlier run ({shown}): give --overwrite to replace it, "
                       f"--resume {str(out)!r} to continue it, or another --out")
        else:
            try:
                if found:
                    clear_run(out)
                out.mkdir(parents=True, exist_ok=True)
            except OSError as e:
                verdict = f"--out {str(out)!r}: {e}"
    verdict = domain.bcast(verdict)
    if verdict is not None:
        raise ConfigError(verdict)


@dataclass
class Run:
    """What `run_scene` returns on every rank: the summary (also in out/summary.json), this rank's simulation
    (its owned particles, `sim.p`), the scene diagnostic or None, the output folder and why the loop stopped
    ('t_end', 'max_steps' or the stop rule's name)."""

    summary: dict
    simulation: Simulation
    diagnostic: object
    out: Path
    stopped_by: str


def run_scene(scene: dict | None, out_dir: str | Path, comm=None, max_steps: int | None = None, quiet: bool = False,
              diagnostics=None, resume: str | Path | None = None, overwrite: bool = False, stop=None,
              observe=None, every: int = 1) -> Run:
    """Run `scene` (or continue the run in folder `resume`) into `out_dir`. `max_steps` counts from the start of
    the original run. A new run refuses an `out_dir` holding an earlier run unless `overwrite` (then that run's
    files are removed first). `stop`: a stop rule (`mpisph.solver.stop`); `observe(sim)`: called after every `every`-th
    step on every rank. Collective: every rank calls it and gets the same summary."""
    scene, particles, meta, state, notes = _load(scene, resume, comm)
    t_end = scene["scene"]["t_end"]
    max_steps = scene["scene"]["max_steps"] if max_steps is None else max_steps
    _refuse_ended(meta, resume, t_end, max_steps)
    domain = make_domain(scene, comm)
    out = _open_out(scene, out_dir, domain, overwrite, meta, resume)
    sim = _simulation(scene, domain, particles, meta, state)
    _announce(sim, out, meta, notes, quiet)
    diag = _diagnostic(sim, diagnostics, state)
    ledger = _ledger(sim, state)
    writer = _snapshot_writer(scene, out, domain, resumed=meta, diag=diag, ledger=ledger)
    progress = Progress(sim, t_end, max_steps, quiet, scene["output"]["log_every"])
    clock = _step(sim, t_end, max_steps, _observers(progress, diag, writer, observe, every, ledger), writer, out, stop,
                  diag, progress)
    progress.close()
    if writer is not None:
        writer(sim, force=True)
    summary = _summary(sim, clock, meta)
    if diag is not None:
        summary["diagnostics"] = diag.result(sim)
    if ledger is not None:
        summary["energy_ledger"] = ledger.result(sim)
    _publish(sim, out, summary, diag, quiet, clock, ledger)
    return Run(summary, sim, diag, out, clock["stopped_by"])


def _load(scene, resume, comm):
    """(scene, particles, snapshot meta, run state, notes): the scene as given, or those of the run in folder
    `resume` (particles None for a new run)."""
    if resume is None:
        return scene, None, None, None, []
    return resume_state(resume, comm if comm is not None and comm.size > 1 else None)


def _refuse_ended(meta, resume, t_end: float, max_steps: int) -> None:
    if meta is not None and (float(meta["time"]) >= t_end * (1 - 1e-12) or int(meta["step"]) >= max_steps):
        raise ConfigError(f"--resume {str(resume)!r}: the run there has ended (step {meta['step']}, t = "
                          f"{float(meta['time']):.6g} s of t_end {t_end:.6g} s, max_steps {max_steps}); its results "
                          f"stay as they are: nothing to continue")


def _open_out(scene: dict, out_dir, domain, overwrite: bool, meta, resume) -> Path:
    """The output folder, checked (one run per folder) and holding the resolved scene.toml."""
    out = Path(out_dir)
    _prepare_out(out, domain, overwrite, resumed=meta is not None and out.resolve() == Path(resume).resolve())
    if domain.is_root:
        (out / "scene.toml").write_text(scene_text(scene, out, copy_data=True))
    domain.barrier()
    return out


def scene_text(scene: dict, out: Path, copy_data: bool = False) -> str:
    """The resolved scene as TOML for the run folder `out` (scene.toml, every snapshot): the data files it names
    (a body's phi_file) are copied into `out` (with `copy_data`, on rank 0) and named by their file name there,
    so that the folder holds the whole scene and may be moved (a resume finds them beside its snapshot)."""
    import copy
    import shutil
    sc = copy.deepcopy(scene)
    for b in sc["bodies"]:
        if b["phi_file"]:
            src = Path(b["phi_file"])
            dst = out / src.name
            if copy_data and src.resolve() != dst.resolve():
                shutil.copyfile(src, dst)
            b["phi_file"] = dst.name
    return to_toml(sc)


def _simulation(scene: dict, domain, particles, meta, state) -> Simulation:
    """The simulation in its three stages (`Simulation`), with a resumed run's clock and counters."""
    sim = Simulation(scene, domain, particles=particles, pl=compile_scene(scene))
    if meta is not None:
        sim.t, sim.step, sim.dt = float(meta["time"]), int(meta["step"]), float(meta["dt"])
        dt_next = float(meta.get("dt_next", -1.0))
        sim.dt_next = dt_next if dt_next > 0 else None
        if state is not None:
            sim.restore_counters(state["counters"])
    return sim


def _announce(sim: Simulation, out: Path, meta, notes, quiet: bool) -> None:
    """Rank 0 says what runs where (collective: the particle count)."""
    domain, scene = sim.domain, sim.scene
    n_total = int(domain.sum(float(sim.p.n_local)))
    if domain.is_root and not quiet:
        print(f"mpisph {__version__}: scene {scene['scene']['name']!r}, {scene['scene']['dim']}D, {n_total} particles "
              f"on {domain.size} rank(s) ({domain.name}), effects: {', '.join(sim.pl.stages)}; output -> {out}",
              flush=True)
        if meta is not None:
            print(f"resuming from {meta['path']} (step {meta['step']}, t = {float(meta['time']):.6g} s, written by "
                  f"{meta['n_ranks']} rank(s))", flush=True)
    if domain.is_root:
        for line in notes:
            print(f"mpisph: warning: {line}", file=sys.stderr, flush=True)


def _diagnostic(sim: Simulation, diagnostics, state):
    """The scene's diagnostic (or the factory `diagnostics`'), with a resumed run's history."""
    if diagnostics is None:
        from ..diagnostics import for_scene
        diagnostics = for_scene(sim.scene)
    diag = diagnostics(sim) if diagnostics is not None else None
    if diag is not None and state is not None and state.get("diagnostics") is not None and hasattr(diag, "restore"):
        diag.restore(state["diagnostics"])
    return diag


def _ledger(sim: Simulation, state):
    """The energy ledger where the scene asks for it (`mpisph.diagnostics.energy_ledger`), with a resumed run's
    history; else None."""
    if not sim.scene["diagnostics"]["energy_ledger"]:
        return None
    from ..diagnostics.energy_ledger import EnergyLedger
    ledger = EnergyLedger(sim)
    if state is not None and state.get("energy_ledger") is not None:
        ledger.restore(state["energy_ledger"])
    return ledger


def _observers(progress, diag, writer, observe, every: int, ledger=None):
    """The per-step callback: progress, the diagnostic's sample (and the energy ledger's), the snapshot schedule;
    the user's observer every `every` steps of the run."""
    counter = {"k": 0}

    def callback(s):
        progress(s)
        if diag is not None:
            diag.update(s)
        if ledger is not None:
            ledger.update(s)
        if writer is not None:
            writer(s)
        counter["k"] += 1
        if observe is not None and counter["k"] % every == 0:
            observe(s)

    return callback


def _step(sim: Simulation, t_end: float, max_steps: int, callback, writer, out: Path, stop, diag, progress) -> dict:
    """Step to the end (`Simulation.run`). The first step, which compiles the scene's loops (numba, cached on
    disk), is timed apart from the rest (and the ETA starts after it). A failure raised on every rank together
    writes a last snapshot (or this rank's rows); one raised on a single rank keeps that rank's rows (the entry
    point aborts the rest). Returns the clock: first-step, wall and CPU seconds, timed steps, why it stopped."""
    domain = sim.domain
    if writer is not None:
        writer(sim, force=True)
    step0 = sim.step
    clock = {"start": time.perf_counter(), "t0": None, "cpu0": None}

    def observed(s):
        callback(s)
        if clock["t0"] is None:  # after the first step
            progress.start_clock()
            clock["t0"], clock["cpu0"] = time.perf_counter(), time.process_time()

    try:
        stopped_by = sim.run(t_end=t_end, max_steps=max_steps, callback=observed, stop=stop, diagnostic=diag)
    except (NonFiniteError, StepCollapse):  # raised on every rank together: a collective last snapshot
        if writer is not None:
            writer(sim, force=True)
        else:
            _dump_rank(sim, out, domain)
        raise
    except NeighbourError:  # raised on one rank: keep what that rank has, the entry point aborts the rest
        _dump_rank(sim, out, domain)
        raise
    end, cpu_end = time.perf_counter(), time.process_time()
    t0 = end if clock["t0"] is None else clock["t0"]
    cpu0 = cpu_end if clock["cpu0"] is None else clock["cpu0"]
    first_steps = 1 if clock["t0"] is not None else 0
    return {"first_s": t0 - clock["start"], "wall_s": end - t0, "cpu_s": cpu_end - cpu0,
            "timed_steps": max(sim.step - step0 - first_steps, 0), "stopped_by": stopped_by}


def _summary(sim: Simulation, clock: dict, meta) -> dict:
    """summary.json's content (collective: its reductions)."""
    domain, scene = sim.domain, sim.scene
    n_total = int(domain.sum(float(sim.p.n_local)))
    wall, t_first = clock["wall_s"], clock["first_s"]
    timed = clock["timed_steps"]
    return {
        "scene": scene["scene"]["name"],
        "ranks": domain.size,
        "decomposition": domain.name,
        "particles": n_total,
        "steps": sim.step,
        "simulated_time_s": sim.t,
        "stopped_by": clock["stopped_by"],
        "wall_time_s": wall + t_first,
        "first_step_s": t_first,
        "cpu_time_s": domain.max(clock["cpu_s"]),  # CPU seconds after the first step (largest rank)
        "particle_steps_per_s": n_total * timed / wall if wall > 0 and timed > 0 else None,
        "last_dt_s": sim.dt,
        "resumed_from": None if meta is None else {"snapshot": Path(meta["path"]).name, "step": int(meta["step"]),
                                                   "time_s": float(meta["time"])},
        "effects": list(sim.pl.stages),
        "schedule": sim.solver.schedule(),  # one evaluation's stages, each with what it sends to the ghosts
        "stage_seconds": {k: domain.max(v) for k, v in sim.solver.stage_seconds.items()},
        "safeguards": _safeguards(sim, sim.counters()),
        "timings_s": {k: domain.max(v) for k, v in sim.timings.items()},
        "domain_timings_s": {k: domain.max(v) for k, v in sorted(getattr(domain, "timings", {}).items())},
        "imbalance": getattr(domain, "last_imbalance", None),
        "rebalances": getattr(domain, "n_rebalances", None),
        "ghosts_per_rank": domain.sum(sim.n_ghost_rows / max(sim.n_halo_builds, 1)) / domain.size,
        "neighbour_rebuilds": sim.n_halo_builds,  # Verlet rebuilds of halo, mirrors and lists (mpisph.solver.simulation)
        "traffic_per_rank": _traffic(domain),
    }


def _traffic(domain) -> dict | None:
    """What the busiest rank sent over MPI in the whole run, by purpose (`decomposition.traffic`: calls, messages to
    other ranks, bytes; each figure the largest over the ranks); None on one rank."""
    t = getattr(domain, "traffic", None)
    if t is None:
        return None
    d = t.as_dict()
    keys = [(k, q) for k in d for q in ("calls", "messages", "bytes")]
    top = domain.maxima([float(d[k][q]) for k, q in keys])
    out: dict = {k: {} for k in d}
    for (k, q), v in zip(keys, top):
        out[k][q] = int(v)
    return out


def _publish(sim: Simulation, out: Path, summary: dict, diag, quiet: bool, clock: dict, ledger=None) -> None:
    """Rank 0 writes summary.json and the diagnostic's CSV and plots (and energy.csv), and prints the closing
    lines."""
    if not sim.domain.is_root:
        return
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    if diag is not None and hasattr(diag, "write_outputs"):  # time series CSV and comparison PNGs, beside the data
        diag.write_outputs(sim, out, summary["diagnostics"])
    if ledger is not None:
        ledger.write_outputs(out)
    if not quiet:
        print(f"done: {sim.step} steps to t = {sim.t:.4e} s in {summary['wall_time_s']:.1f} s "
              f"({summary['particle_steps_per_s'] or 0:.3g} particle-steps/s); summary: {out / 'summary.json'}",
              flush=True)
        if diag is not None and hasattr(diag, "headline"):
            print(f"result: {diag.headline(summary['diagnostics'])}", flush=True)


def _safeguards(sim, c: dict) -> dict:
    """summary.json's safeguard counts from `Simulation.counters`: every counter the enabled effects declare
    (`Effect.counters`), by its name, then the core's."""
    out = {}
    for effect, _ in sim.pl.effect_options():
        out.update(zip(effect.counters, c["effects"].get(effect.name, [])))
    out.update({"correction_resets": c["correction_resets"], "wall_reflections": c["n_reflected"]})
    return out


def _dump_rank(sim, out: Path, domain) -> None:
    """This rank's owned particles at the failing step, as out/failed_step_N_rank_R.npz (arrays in SI units)."""
    out.mkdir(parents=True, exist_ok=True)
    p = sim.p
    np.savez(out / f"failed_step_{sim.step}_rank_{domain.rank}.npz", t=sim.t, step=sim.step,
             **{k: a[: p.n_local] for k, a in p.arrays.items()})


class OutputSchedule:
    """When to write a snapshot: every `every_time` seconds of simulated time and/or every `every_steps` steps.

    Ask `due(time, step)` once after each step (and once for the initial state). It is True when
    - `every_time` is set and `time` has entered a new interval [k every_time, (k+1) every_time) since the last
      True answer (a time a hair, 1e-9 of an interval, below k every_time counts as reached, so rounding in
      t += dt does not skip an output; a step that jumps several intervals gives one output), or
    - `every_steps` is set and `step` is a multiple of it (never twice for the same step).
    The first call answers True (the initial state). Both None: never due. After a restart call
    `resume(time, step)` so that the state already on disk is not written again.
    """

    _SLOP = 1e-9

    def __init__(self, every_time: float | None = None, every_steps: int | None = None):
        if every_time is not None:
            if isinstance(every_time, bool) or not isinstance(every_time, (int, float)) or not (
                    math.isfinite(every_time) and every_time > 0):
                raise ValueError(f"output every_time = {every_time!r}: allowed a positive number of seconds or None")
            every_time = float(every_time)
        if every_steps is not None:
            if isinstance(every_steps, bool) or not isinstance(every_steps, (int, np.integer)) or every_steps < 1:
                raise ValueError(f"output every_steps = {every_steps!r}: allowed a positive integer or None")
            every_steps = int(every_steps)
        self.every_time = every_time
        self.every_steps = every_steps
        self._last_slot: int | None = None
        self._last_step: int | None = None

    def _slot(self, time: float) -> int:
        return math.floor(time / self.every_time + self._SLOP)

    def due(self, time: float, step: int) -> bool:
        """True when a snapshot is due at this (time, step); records the answer."""
        hit = False
        if self.every_time is not None:
            slot = self._slot(time)
            if self._last_slot is None or slot > self._last_slot:
                hit = True
        if self.every_steps is not None and step % self.every_steps == 0 and step != self._last_step:
            hit = True
        if hit:
            self.resume(time, step)
        return hit

    def resume(self, time: float, step: int) -> None:
        """Mark (time, step) as already written (after a restart from a snapshot)."""
        if self.every_time is not None:
            self._last_slot = self._slot(time)
        self._last_step = step


def _snapshot_writer(scene: dict, out: Path, domain, resumed: dict | None = None, diag=None, ledger=None):
    """A callable writing snapshots at the scene's output cadence, or None when output is off. Before each
    snapshot rank 0 publishes its run state (`snap_N.state.json`: step, time, the summed event counters and the
    diagnostics' history, collective), which a resume needs besides the particles."""
    cfg = scene["output"]
    if cfg["every_time"] <= 0 and cfg["every_steps"] <= 0:
        return None
    from ..io.snapshot import snapshot_name, write_run_state, write_snapshot  # h5py is a requirement
    sched = OutputSchedule(cfg["every_time"] or None, cfg["every_steps"] or None)
    toml_text = scene_text(scene, out)
    state = {"index": 0, "last_step": -1}
    if resumed is not None:
        from ..io.snapshot import list_snapshots, snapshot_index
        done = list_snapshots(out)
        state["index"] = snapshot_index(done[-1]) + 1 if done else 0
        state["last_step"] = int(resumed["step"])
        sched.resume(float(resumed["time"]), int(resumed["step"]))

    def write(sim, force=False):
        if sim.step == state["last_step"] or not (force or sched.due(sim.t, sim.step)):
            return
        meta = {"time": sim.t, "step": sim.step, "dt": sim.dt, "n_ranks": domain.size, "decomposition": domain.name,
                "scene_toml": toml_text, "code_version": __version__,
                "dt_next": sim.dt_next if sim.dt_next is not None else -1.0,
                "solid_density_by_material": [float(r) for r in sim.pl.table[:, 1]]}
        run_state = {"step": sim.step, "time": sim.t, "counters": sim.counters(),
                     "diagnostics": diag.state(sim) if diag is not None and hasattr(diag, "state") else None,
                     "energy_ledger": ledger.state(sim) if ledger is not None else None}
        failed = None
        if domain.is_root:
            try:
                write_run_state(out / snapshot_name(state["index"]), run_state)
            except OSError as e:
                failed = f"cannot write the run state beside snapshot {state['index']} in {out}: {e}"
        failed = domain.bcast(failed)  # every rank stops together
        if failed is not None:
            from ..io.snapshot import SnapshotError
            raise SnapshotError(failed)
        write_snapshot(out, state["index"], sim.snapshot_particles(), meta, comm=getattr(domain, "comm", None))
        state["index"] += 1
        state["last_step"] = sim.step

    return write


def default_out_dir(scene: dict) -> Path:
    return Path(os.environ.get("MPISPH_OUT", "runs")) / scene["scene"]["name"]
