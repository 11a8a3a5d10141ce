"""MPIDomain at 1-3 ranks (mpiexec subprocesses with timeouts) and the run_guarded entry-point guard.

Each MPI script checks its facts on every rank and raises on a failure, which run_guarded turns into a
non-zero exit; rank 0 prints a result line on success.
"""
import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mpi_helpers import run_python

from mpisph.decomposition.errors import run_guarded
from mpisph.errors import error_line
from mpisph.errors import ConfigError

SCRIPTS = Path(__file__).parent / "mpi_scripts"
TIMEOUT = 180.0  # s: a few seconds on a quiet machine, much more while numba compiles on a loaded one


def run_mpi(mpi, n: int, script: str, *args, timeout: float = TIMEOUT) -> subprocess.CompletedProcess:
    return mpi.run_python(SCRIPTS / script, *args, ranks=n, timeout=timeout)


def ok(res: subprocess.CompletedProcess, prefix: str) -> str:
    assert res.returncode == 0, res.stdout + res.stderr
    lines = [s for s in res.stdout.splitlines() if s.startswith(prefix)]
    assert len(lines) == 1, res.stdout + res.stderr
    return lines[0]


@pytest.mark.parametrize("n, seed", [(2, 1), (3, 2), (3, 3)])
def test_parallel_cuts_equal_serial_reference(mpi, n, seed):
    ok(run_mpi(mpi, n, "mpi_cuts.py", seed), "cuts ok")


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("dim, method", [(2, "orb"), (3, "orb"), (3, "slab")])
def test_halo_equals_brute_force(mpi, n, dim, method):
    line = ok(run_mpi(mpi, n, "mpi_ghosts.py", dim, method, n + dim), "ghosts ok")
    assert int(line.split()[-1]) > 0


@pytest.mark.slow
@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("dim, method, seed", [(3, "orb", 1), (2, "slab", 2)])
def test_migration_conserves_and_refresh_is_selective(mpi, n, dim, method, seed):
    ok(run_mpi(mpi, n, "mpi_migrate.py", dim, method, seed), "migrate ok")


def load_script(name: str):
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_exact_sum_is_the_correctly_rounded_sum_on_any_rank_count(mpi):
    """On 1-3 ranks, each with a shuffled uneven share, exact_sum gives math.fsum's bits (the exact sum rounded
    once, an independent implementation)."""
    values = load_script("mpi_exact_sum").exact_sum_data(500, 4)
    fsum = np.array([math.fsum(values[:, c]) for c in range(3)])
    serial = " ".join(v.tobytes().hex() for v in (fsum, fsum[:1]))
    # the data are order-sensitive: plain sums in two orders give other bits, so equality below means something
    assert values.sum(axis=0).tobytes() != values[::-1].cumsum(axis=0)[-1].tobytes()
    for n in (1, 2, 3):
        res = run_mpi(mpi, n, "mpi_exact_sum.py", 500, 4)
        assert res.returncode == 0, res.stderr
        assert res.stdout.strip() == serial


def test_exception_on_one_rank_aborts_all(mpi):
    res = run_mpi(mpi, 2, "mpi_guarded.py", timeout=90.0)  # a hang would raise TimeoutExpired
    out = res.stdout + res.stderr
    assert res.returncode != 0
    assert out.count("mpisph: error: ") == 1
    assert "mpisph: error: deliberate failure on rank 1" in out
    assert "passed the barrier" not in out


class FakeComm:
    def __init__(self):
        self.aborted = None

    def Abort(self, code):
        self.aborted = code


def test_run_guarded_prints_one_line_and_aborts(capsys):
    comm = FakeComm()

    def fail():
        raise ConfigError("scene.toml [material] rho0 = -1: allowed a density > 0\n(second line)")

    run_guarded(fail, comm)
    err = capsys.readouterr().err
    assert comm.aborted == 1
    assert err == "mpisph: error: scene.toml [material] rho0 = -1: allowed a density > 0 (second line)\n"
    assert error_line(KeyError("x")) == "mpisph: error: KeyError: 'x'"
    assert run_guarded(lambda: 42, comm) == 42
    with pytest.raises(SystemExit):
        run_guarded(lambda: sys.exit(0), FakeComm())


def test_box_logic_does_not_import_mpi():
    code = ("import sys, mpisph.decomposition, mpisph.decomposition.orb, mpisph.decomposition.slab, "
            "mpisph.decomposition.ghosts; assert 'mpi4py' not in sys.modules")
    r = run_python("-c", code, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr


@pytest.mark.slow
@pytest.mark.parametrize("n", [1, 2])
@pytest.mark.parametrize("last", [0, 1])
def test_non_finite_value_stops_every_rank_naming_step_field_and_particle(mpi, n, last):
    """The check's collective part rides on the next step's first reduction; after the last step `run` does it."""
    line = ok(run_mpi(mpi, n, "mpi_non_finite.py", 123, 5, last), "non-finite ok")
    assert "step 5: non-finite rho of particle gid 123 at t = " in line
