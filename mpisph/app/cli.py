"""Command line: `python -m mpisph [run] [JOB.toml] [options]`, `bench`, `convert DIR`, `render DIR`, `study`,
`map` (`COMMANDS`; `python -m mpisph --help` describes each).

Works alone or under `mpirun -n N`. Every error becomes one line `mpisph: error: ...` printed once, and on
several ranks the communicator is aborted so that no rank is left hanging. Before a run allocates anything, its
memory is estimated per rank and refused in one line when it exceeds the available memory
(`mpisph.solver.memory_estimate`).
"""
from __future__ import annotations

import argparse
import os
import sys

from .. import __version__

#: the subcommands and what each does (the top-level --help)
COMMANDS = {
    "run": "run a scene: a TOML file or a shipped scene's name (the default scene without JOB; options below)",
    "bench": "benchmarks, figures never gates: solver, effects, integrators, all, scaling, peer",
    "convert": "a run folder's HDF5 snapshots to VTU files and snapshots.pvd (ParaView)",
    "render": "a run folder's snapshots to off-screen PNG frames and a movie (pyvista)",
    "study": "what accuracy costs: a scene over a grid of --vary values (study.csv, table, study.png)",
    "map": "the collision-outcome map over one or two --vary keys, each case run until its outcome is decided",
}


def _run_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m mpisph [run]",
                                 description="Run a scene (TOML). Without JOB the default scene runs.")
    ap.add_argument("job", nargs="?", default=None, help="scene file, or the name of a shipped scene in jobs/")
    ap.add_argument("--out", default=None, help="output folder (default runs/<scene name>)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override a scene key (validated like the file); repeatable")
    ap.add_argument("--max-steps", type=int, default=None, help="stop after N steps")
    ap.add_argument("--resume", default=None, metavar="DIR", help="continue from the last complete snapshot in DIR")
    ap.add_argument("--overwrite", action="store_true", help="clear an earlier run's files in --out first")
    ap.add_argument("--quiet", action="store_true", help="no progress output")
    ap.add_argument("--list", action="store_true", help="list the shipped scenes (name and description)")
    ap.add_argument("--version", action="version", version=f"mpisph {__version__}")
    return ap


def _print_help() -> None:
    """The top-level help: one line per subcommand, then run's options."""
    width = max(map(len, COMMANDS))
    print(f"usage: python -m mpisph [{'|'.join(COMMANDS)}] ...   (default: run the default scene)\n")
    print(f"mpisph {__version__}: MPI-parallel solid-body SPH for collisions of porous dust aggregates.\n")
    print("commands (python -m mpisph COMMAND --help for each one's options):")
    for name, what in COMMANDS.items():
        print(f"  {name:<{width}}  {what}")
    print()
    _run_parser().print_help()


def _print_scenes() -> None:
    """`run --list`: every shipped scene's name and its one-line description."""
    from ..jobs import shipped
    scenes = shipped()
    width = max(len(n) for n, _ in scenes)
    for name, first in scenes:
        print(f"{name:<{width}}  {first}")


def _comm():
    """COMM_WORLD when started under an MPI launcher with several ranks, else None (mpi4py not imported)."""
    launched = any(k in os.environ for k in ("PMI_RANK", "PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "PMIX_RANK",
                                              "MPI_LOCALNRANKS", "HYDRA_CONTROL_FD", "SLURM_STEP_NUM_TASKS"))
    if not launched:
        return None
    from mpi4py import MPI
    return MPI.COMM_WORLD if MPI.COMM_WORLD.size > 1 else None


def cmd_run(argv: list[str], comm) -> int:
    from ..scene import reader as scene_mod
    from .run import default_out_dir, run_scene
    args = _run_parser().parse_args(argv)
    from ..errors import ConfigError
    if args.list:
        _print_scenes()
        return 0
    if args.max_steps is not None and args.max_steps < 0:
        raise ConfigError(f"--max-steps = {args.max_steps}: must be >= 0")
    if args.resume:
        if args.job is not None or args.overrides:
            raise ConfigError("--resume DIR continues the run recorded in DIR: give no JOB and no --set with it")
        if args.overwrite:
            raise ConfigError("--overwrite clears --out, --resume continues from the snapshots there: give one")
        run_scene(None, args.out or args.resume, comm=comm, max_steps=args.max_steps, quiet=args.quiet,
                  resume=args.resume)
        return 0
    from ..jobs import scene_file
    from ..solver.memory_estimate import check_memory
    sc = scene_mod.load(scene_file(args.job), args.overrides)
    if comm is not None:  # every node's answer on every rank: they refuse together
        from ..decomposition.node_memory import node_memory
        check_memory(sc, comm.size, nodes=node_memory(comm))
    else:
        check_memory(sc, 1)
    out = args.out or sc["output"]["dir"] or default_out_dir(sc)
    run_scene(sc, out, comm=comm, max_steps=args.max_steps, quiet=args.quiet, overwrite=args.overwrite)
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
        _print_help()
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

    from ..errors import SceneWarning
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
        if isinstance(e, BrokenPipeError) and comm is None:
            # the reader of stdout went away (`run --list | head`): nothing left to say, quietly
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 1
        rank = comm.rank if comm is not None else 0
        from ..decomposition.errors import all_arrived, is_collective
        collective = is_collective(e)
        if comm is None or not collective or rank == 0:
            from ..errors import error_line
            print(error_line(e, None if comm is None or collective else rank), file=sys.stderr, flush=True)
            if os.environ.get("MPISPH_TRACEBACK"):
                import traceback
                traceback.print_exc()
        if comm is not None:
            # an error every rank raised: once all have it (a loaded rank may be seconds behind), every rank ends
            # with 1 and rank 0's line reaches the terminal whole; any other error, or a rank that never comes,
            # aborts them all
            if collective and all_arrived(comm):
                return 1
            comm.Abort(1)
        return 1
