"""The one harness for tests that start processes: where `mpiexec` is, the environment every child gets, and
launching with a timeout (an uncaught error on one MPI rank hangs the others, so nothing runs without one).

Tests get it through the `mpi` fixture of tests/conftest.py, which skips when no `mpiexec` is installed; the
module itself is importable from any test (pyproject.toml puts tests/ on the path).
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENE_DUMP = ROOT / "tests" / "decomposition" / "mpi_scripts" / "run_scene_dump.py"
# one thread per rank (numba's default of one per core makes two ranks run four threads on two cores); unbuffered,
# so what a rank printed before an MPI_Abort still arrives
ENV = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}


def find_mpiexec() -> str | None:
    """The venv's own mpiexec (the `mpich` extra installs it beside python), else the first one on PATH."""
    exe = Path(sys.executable).parent / "mpiexec"
    return str(exe) if exe.exists() else shutil.which("mpiexec")


MPIEXEC = find_mpiexec()


def command(*argv, ranks: int | None = None) -> list[str]:
    """`python ARGV...`, under `mpiexec -n RANKS` when ranks is given (ranks=1 still goes through mpiexec)."""
    py = [sys.executable, *map(str, argv)]
    if ranks is None:
        return py
    if MPIEXEC is None:
        raise RuntimeError("no mpiexec: install the `mpich` extra")
    return [MPIEXEC, "-n", str(ranks), *py]


def run_python(*argv, timeout: float, ranks: int | None = None, cwd: Path | str = ROOT) -> subprocess.CompletedProcess:
    """Run `python ARGV...` (on `ranks` MPI ranks if given) with stdin closed and the output captured as text.

    `timeout` (s) has no default: every child states how long it may take on a loaded machine.
    """
    return subprocess.run(command(*argv, ranks=ranks), cwd=cwd, env=ENV,
                          stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=timeout)


def run_mpisph(*args, timeout: float, ranks: int | None = None, cwd: Path | str = ROOT) -> subprocess.CompletedProcess:
    """`python -m mpisph ARGS...`, serial or on `ranks` ranks (see run_python)."""
    return run_python("-m", "mpisph", *args, timeout=timeout, ranks=ranks, cwd=cwd)


def checked(res: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    """`res` if it exited 0, else an assertion error with the end of its output."""
    assert res.returncode == 0, (res.stdout + res.stderr)[-3000:]
    return res


def dump_run(scene: Path | str, steps: int, out: Path | str, ranks: int, sets: list[str] = (),
             effect: str | None = None) -> dict:
    """One run of a scene_dumps plan: SCENE for STEPS steps on RANKS ranks with `sets` overrides, saved to OUT;
    `effect` ("FILE.py:NAME") registers an effect a test module defines for the run."""
    run = {"scene": str(scene), "steps": steps, "out": str(out), "ranks": ranks, "sets": list(sets)}
    return {**run, "effect": effect} if effect else run


def scene_dumps(phases: list[list[dict]], folder: Path, *, ranks: int, timeout: float) -> None:
    """Many scene runs (dump_run) in one launch of `ranks` ranks (run_scene_dump.py --plan splits COMM_WORLD
    into a communicator per run): each run saves its gid-sorted fields to its .npz; the phases run one after the
    other. The plan is kept as folder/plan.json."""
    plan = folder / "plan.json"
    plan.write_text(json.dumps(phases, indent=1))
    checked(run_python(SCENE_DUMP, "--plan", plan, ranks=ranks, timeout=timeout))
