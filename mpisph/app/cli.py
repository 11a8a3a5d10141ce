"""Command line: `python -m mpisph [run] [JOB.toml] [options]`, `bench`, `convert DIR`, `render DIR`.

Works alone or under `mpirun -n N`. Every error becomes one line `mpisph: error: ...` printed once, and on
several ranks the communicator is aborted so that no rank is left hanging.
"""
from __future__ import annotations

import argparse
import os
import sys

COMMANDS = ("run", "bench", "convert", "render", "study", "map")


def _run_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m mpisph [run]",
                                 description="Run a scene (TOML). Without JOB the default scene runs.")
    ap.add_argument("job", nargs="?", default=None, help="scene file, or the name of a shipped scene in jobs/")
    ap.add_argument("--out", default=None, help="output folder (default runs/<scene name>)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override a scene key (validated like the file); repeatable")
    ap.add_argument("--max-steps", type=int, default=None, help="stop after N steps")
    ap.add_argument("--resume", default=None, metavar="DIR", help="continue from the last complete snapshot in DIR")
    ap.add_argument("--quiet", action="store_true", help="no progress output")
    return ap


def _comm():
    """COMM_WORLD when started under an MPI launcher with several ranks, else None (mpi4py not imported)."""
    launched = any(k in os.environ for k in ("PMI_RANK", "PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "PMIX_RANK",
                                              "MPI_LOCALNRANKS", "HYDRA_CONTROL_FD", "SLURM_STEP_NUM_TASKS"))
    if not launched:
        return None
    from mpi4py import MPI
    return MPI.COMM_WORLD if MPI.COMM_WORLD.size > 1 else None


def cmd_run(argv: list[str], comm) -> int:
    from .. import scene as scene_mod
    from .run import default_out_dir, run_scene
    args = _run_parser().parse_args(argv)
    from ..materials import ConfigError
    if args.max_steps is not None and args.max_steps < 0:
        raise ConfigError(f"--max-steps = {args.max_steps}: must be >= 0")
    if args.resume:
        if args.job is not None or args.overrides:
            raise ConfigError("--resume DIR continues the run recorded in DIR: give no JOB and no --set with it")
        run_scene(None, args.out or args.resume, comm=comm, max_steps=args.max_steps, quiet=args.quiet,
                  resume=args.resume)
        return 0
    from ..jobs import scene_file
    sc = scene_mod.load(scene_file(args.job), args.overrides)
    out = args.out or sc["output"]["dir"] or default_out_dir(sc)
    run_scene(sc, out, comm=comm, max_steps=args.max_steps, quiet=args.quiet)
    return 0


def cmd_bench(argv: list[str], comm) -> int:
    from .bench import main as bench_main
    return bench_main(argv)


def cmd_convert(argv: list[str], comm) -> int:
    from ..io.vtu import main_convert
    return main_convert(argv)


def cmd_render(argv: list[str], comm) -> int:
    from ..io.render import main_render
    return main_render(argv, comm)


def dispatch(argv: list[str], comm) -> int:
    if argv and argv[0] in ("-h", "--help"):
        print(f"usage: python -m mpisph [{'|'.join(COMMANDS)}] ...   (default: run the default scene)\n")
        _run_parser().print_help()
        return 0
    if argv and argv[0] in COMMANDS:
        cmd, rest = argv[0], argv[1:]
    else:
        cmd, rest = "run", argv
    if cmd == "study":
        from .study import main as study_main
        return study_main(rest, comm)
    if cmd == "map":
        from .collision_map import main as map_main
        return map_main(rest, comm)
    return {"run": cmd_run, "bench": cmd_bench, "convert": cmd_convert, "render": cmd_render}[cmd](rest, comm)


def _show_scene_warnings(comm) -> None:
    """Print scene warnings as one line `mpisph: warning: ...`, once (rank 0: every rank resolves the scene)."""
    import warnings

    from ..scene_checks import SceneWarning
    default = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if not issubclass(category, SceneWarning):
            return default(message, category, filename, lineno, file, line)
        if comm is None or comm.rank == 0:
            print(f"mpisph: warning: {message}", file=sys.stderr, flush=True)
    warnings.showwarning = show


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    comm = _comm()
    _show_scene_warnings(comm)
    try:
        return dispatch(argv, comm)
    except SystemExit:
        raise
    except KeyboardInterrupt:
        print("mpisph: interrupted", file=sys.stderr, flush=True)
        if comm is not None:
            comm.Abort(130)
        return 130
    except BaseException as e:  # one line, once; abort the other ranks
        rank = comm.rank if comm is not None else 0
        collective = _is_collective(e)
        if comm is None or not collective or rank == 0:
            from ..errors import error_line
            print(error_line(e, None if comm is None or collective else rank), file=sys.stderr, flush=True)
            if os.environ.get("MPISPH_TRACEBACK"):
                import traceback
                traceback.print_exc()
        if comm is not None:
            if collective and rank != 0:
                import time
                time.sleep(2.0)  # let rank 0 print the shared message before the abort
            comm.Abort(1)
        return 1


def _is_collective(e: BaseException) -> bool:
    """Errors that every rank raises together (bad input, global checks): printed by rank 0 only."""
    from ..materials import ConfigError
    from ..simulation import NonFiniteError
    from ..timestep import StepCollapse
    return isinstance(e, (ConfigError, NonFiniteError, StepCollapse, FileNotFoundError))
