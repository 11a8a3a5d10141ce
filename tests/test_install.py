"""A non-editable install (a wheel in a fresh venv) runs from the repository root, where the local `mpisph/` folder
shadows the installed copy, and from elsewhere; shipped scenes are found through `mpisph.jobs` from any directory.

Nothing is downloaded: the wheel is built without build isolation and installed without dependencies; the
fresh venv sees the dependencies of the test's own environment through a .pth line.
"""
import os
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

from mpisph.app.bench import scaling

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "NUMBA_NUM_THREADS": "1", "PYTHONNOUSERSITE": "1"}
ENV.pop("PYTHONPATH", None)
ENV.pop("MPISPH_OUT", None)


def run(cmd, cwd, timeout):
    return subprocess.run(cmd, cwd=cwd, env=ENV, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """Python of a fresh venv holding mpisph installed from a wheel of this checkout."""
    tmp = tmp_path_factory.mktemp("install")
    r = run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", str(tmp / "dist"),
             str(ROOT)], tmp, 300)
    assert r.returncode == 0, r.stderr[-2000:]
    wheel, = (tmp / "dist").glob("mpisph-*.whl")
    venv.create(tmp / "venv", with_pip=False)
    py = tmp / "venv" / "bin" / "python"
    site = Path(run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], tmp, 60).stdout.strip())
    # the dependencies come from this environment's site-packages; its editable mpisph finder (a .pth import
    # line there) is not run, since a .pth path entry does not process the .pth files of the folder it adds
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    r = run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps", "--no-index", str(wheel)],
            tmp, 300)
    assert r.returncode == 0, r.stderr[-2000:]
    where = run([str(py), "-c", "import mpisph; print(mpisph.__file__)"], tmp, 60).stdout.strip()
    assert Path(where).is_relative_to(site), where  # the wheel's copy, not the checkout
    return py


@pytest.mark.slow  # builds a wheel and a fresh venv
@pytest.mark.parametrize("where", ["root", "elsewhere"])
def test_wheel_runs_from_root_and_elsewhere(installed, where, tmp_path):
    cwd = ROOT if where == "root" else tmp_path
    r = run([str(installed), "-c", "import mpisph.io, mpisph.decomposition, mpisph.jobs; "
             "print(mpisph.io.__name__, mpisph.jobs.path('default').name)"], cwd, 120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split() == ["mpisph.io", "default.toml"]
    r = run([str(installed), "-m", "mpisph", "--help"], cwd, 120)
    assert r.returncode == 0 and "--set" in r.stdout, r.stderr[-2000:]
    # the default scene is found through mpisph.jobs and validated; a bad override stops it before any step
    r = run([str(installed), "-m", "mpisph", "run", "default", "--set", "numerics.courant=-1"], cwd, 120)
    assert r.returncode == 1 and r.stderr.strip() == "mpisph: error: numerics.courant = -1.0: must be > 0", r.stderr


def test_bench_scaling_finds_its_scene_from_anywhere(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    shipped = scaling.scene_file(scaling.DEFAULT_JOB)
    assert shipped.is_absolute() and shipped == (ROOT / "jobs" / "bouncing_aggregate.toml").resolve()
    # a file relative to the working directory becomes absolute: the runs it launches read that same file
    (tmp_path / "mine.toml").write_text(shipped.read_text())
    assert scaling.scene_file("mine.toml") == tmp_path / "mine.toml"
