"""The installed package imports from any working directory, `python -m mpisph` works from the repository root
and from elsewhere, and the solver core does not pull in mpi4py (the layers of the README's Layout)."""
import pytest
from mpi_helpers import ROOT, run_python


def run(args, cwd, timeout=240):
    return run_python(*args, cwd=cwd, timeout=timeout)


@pytest.mark.parametrize("where", ["root", "elsewhere"])
def test_imports_and_module_entry(where, tmp_path):
    cwd = ROOT if where == "root" else tmp_path
    r = run(["-c", "import mpisph, mpisph.io, mpisph.decomposition, mpisph.jobs, mpisph.physics.sirono;"
             "print(mpisph.io.__name__, mpisph.jobs.path('default').name)"], cwd)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["mpisph.io", "default.toml"]
    r = run(["-m", "mpisph", "--help"], cwd)
    assert r.returncode == 0, r.stderr
    assert "default" in r.stdout and "--set" in r.stdout


def test_solver_core_does_not_import_mpi(tmp_path):
    code = ("import sys, mpisph.solver.simulation, mpisph.solver.local_solver, mpisph.solver.pair_loop, "
            "mpisph.app.cli;"
            "print('mpi4py' in sys.modules, 'h5py' in sys.modules)")
    r = run(["-c", code], tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["False", "False"]


def test_bad_scene_gives_one_line_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text((ROOT / "jobs" / "porous_collision.toml").read_text().replace("h_over_dx", "h_over_dxx"))
    r = run(["-m", "mpisph", "run", str(bad), "--max-steps", "1"], tmp_path)
    assert r.returncode == 1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "unknown key 'h_over_dxx'" in lines[0] and "did you mean 'h_over_dx'" in lines[0]
    r = run(["-m", "mpisph", "run", "jobs/porous_collision.toml", "--set", "materials.dust.phi0=1.2",
             "--max-steps", "1"], ROOT)
    assert r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1
    assert "materials.dust.phi0 = 1.2" in r.stderr and "0 < phi0 < 1" in r.stderr
