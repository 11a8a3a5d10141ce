"""mpisph.errors: the one formatter of error lines, and the same line from the command line, the MPI entry guard
and the snapshot reader for the same exception."""
import ast
import warnings

import pytest
from mpi_helpers import ROOT

from mpisph.app import cli
from mpisph.decomposition.errors import run_guarded
from mpisph.errors import MAX_CHARS, error_line, one_line
from mpisph.io.snapshot import SnapshotError
from mpisph.errors import ConfigError
from mpisph.solver.timestep import StepCollapse


@pytest.mark.parametrize("exc, line", [
    (ConfigError("scene.toml [material] rho0 = -1: allowed > 0\n(second line)"),
     "scene.toml [material] rho0 = -1: allowed > 0 (second line)"),
    (SnapshotError("snap_000001.h5: incomplete"), "snap_000001.h5: incomplete"),
    (StepCollapse("numerics.dt_min: dt 1e-9 at step 3"), "numerics.dt_min: dt 1e-9 at step 3"),  # mpisph's own
    (FileNotFoundError("no shipped scene 'x'"), "no shipped scene 'x'"),
    (SystemExit("stopped by the user"), "stopped by the user"),
    (KeyError("x"), "KeyError: 'x'"),  # a bare key needs its type
    (RuntimeError("NetCDF: HDF error"), "RuntimeError: NetCDF: HDF error"),  # a library's error
    (TypeError("  spread\n over\tlines "), "TypeError: spread over lines"),
    (RuntimeError(), "RuntimeError"),
])
def test_one_line(exc, line):
    assert one_line(exc) == line
    assert error_line(exc) == f"mpisph: error: {line}"
    assert error_line(exc, rank=3) == f"mpisph: error (rank 3): {line}"


def test_long_messages_are_cut():
    text = one_line(ValueError("x" * 5000))
    assert len(text) == MAX_CHARS and text.endswith(" ...")


class FakeComm:
    rank, size = 0, 1
    aborted = None

    def Abort(self, code):
        self.aborted = code


@pytest.mark.parametrize("exc", [KeyError("x"), ConfigError("a\nb"), RuntimeError("lib")])
def test_cli_and_mpi_guard_print_the_same_line(exc, monkeypatch, capsys):
    def fail(*_):
        raise exc
    monkeypatch.setattr(cli, "dispatch", fail)
    monkeypatch.setattr(warnings, "showwarning", warnings.showwarning)  # cli.main replaces it; restored after
    monkeypatch.setenv("NUMBA_NUM_THREADS", "1")
    monkeypatch.delenv("MPISPH_TRACEBACK", raising=False)
    assert cli.main([]) == 1
    from_cli = capsys.readouterr().err
    comm = FakeComm()
    run_guarded(lambda: fail(), comm)
    assert comm.aborted == 1
    assert from_cli == capsys.readouterr().err == error_line(exc) + "\n"


def test_no_other_module_formats_error_lines():
    """No second formatter comes back: no function of that name, and no `type(exc).__name__` of a caught exception
    outside errors.py."""
    sources = [*(ROOT / "mpisph").rglob("*.py"), *(ROOT / "io").rglob("*.py"), *(ROOT / "decomposition").rglob("*.py")]
    offenders = []
    for path in sources:
        if path == ROOT / "mpisph" / "errors.py":
            continue
        tree = ast.parse(path.read_text(), str(path))
        caught = {n.name for n in ast.walk(tree) if isinstance(n, ast.ExceptHandler) and n.name}
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef) and node.name.strip("_") in ("one_line", "error_line"):
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno} def {node.name}")
            if (isinstance(node, ast.Attribute) and node.attr == "__name__" and isinstance(node.value, ast.Call)
                    and isinstance(node.value.func, ast.Name) and node.value.func.id == "type"
                    and any(isinstance(a, ast.Name) and a.id in caught for a in node.value.args)):
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno} type(...).__name__")
    assert not offenders, offenders
