"""The command line (mpisph.app.cli): help, version, the scene list, and one-line refusals of bad input
before anything is allocated (a binary JOB, a misspelt scene name, out-of-range numerics and output keys, a
length that is not a number, a scene that does not fit in memory)."""
import pytest
from mpi_helpers import checked, run_mpisph

from mpisph import __version__
from mpisph.jobs import names


def one_line_error(*args, expect: str):
    r = run_mpisph(*args, timeout=240)
    lines = r.stderr.strip().splitlines()
    assert r.returncode != 0 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert expect in lines[0], lines[0]
    return lines[0]


def test_help_lists_every_command():
    out = checked(run_mpisph("--help", timeout=120)).stdout
    for cmd in ("run", "bench", "convert", "render", "study", "map"):
        assert f"  {cmd} " in out, cmd
    assert "--resume" in out and "--overwrite" in out


def test_version():
    assert checked(run_mpisph("run", "--version", timeout=120)).stdout.strip() == f"mpisph {__version__}"


def test_list_names_every_shipped_scene():
    out = checked(run_mpisph("run", "--list", timeout=120)).stdout
    listed = [line.split()[0] for line in out.strip().splitlines()[-len(names()):]]
    assert listed == names()


def test_hdf5_job_is_refused(tmp_path):
    f = tmp_path / "snap_000000.h5"
    f.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(100))
    one_line_error("run", f, expect="an HDF5 file")


def test_folder_job_is_refused(tmp_path):
    one_line_error("run", tmp_path, expect="is a folder")


def test_misspelt_scene_gets_a_suggestion():
    one_line_error("run", "defualt", expect="did you mean 'default'?")


@pytest.mark.parametrize("key,value,expect", [
    ("output.every_time", "-1", "output.every_time = -1"),
    ("output.every_steps", "-3", "output.every_steps = -3"),
    ("numerics.courant", "5", "numerics.courant = 5"),
    ("bodies.aggregate.radius", '"0.5 mm"', "must be a number (m)"),
])
def test_out_of_range_values_are_refused(key, value, expect):
    one_line_error("run", "default", "--set", f"{key}={value}", "--quiet", "--max-steps", "1", expect=expect)


def test_scene_too_large_for_memory_is_refused_before_allocating():
    # 2.5e-6 m spacing: ~3.4e7 particles, tens of GB; refused from the estimate in one line
    line = one_line_error("run", "default", "--set", "bodies.aggregate.spacing=2.5e-6", "--quiet",
                          expect="GiB per rank")
    assert "particles" in line and "available" in line
