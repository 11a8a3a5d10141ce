"""One run per folder, and a resumed run that reports the whole run (mpisph.app.run).

The default scene (the 0.2 m/s bounce, 895 particles, ~2,000 steps) stopped at step 1000 and resumed gives the
uninterrupted run's summary and bounce history to the last bit; a finished run refuses to resume and keeps its
results; a folder holding an earlier run is refused unless --overwrite; a junk snapshot newer than the last good
one is named when a resume skips it; how often a run saves does not change its bits (2 ranks).
"""
import json

import numpy as np
import pytest
from mpi_helpers import checked, run_mpisph

from mpisph.jobs import path as job_path
from mpisph.app.run import resume_state, run_scene
from mpisph.io.snapshot import list_snapshots, read_snapshot
from mpisph.errors import ConfigError
from mpisph.scene.reader import load


def _default():
    return load(job_path("default"))


def _result(out):
    s = json.loads((out / "summary.json").read_text())
    return s, (out / "bounce.csv").read_bytes()


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    """The uninterrupted default scene (serial)."""
    out = tmp_path_factory.mktemp("straight")
    run_scene(_default(), out, quiet=True)
    return out


@pytest.mark.slow
def test_resume_reports_the_whole_run(straight, tmp_path):
    out = tmp_path / "cut"
    cut = run_scene(_default(), out, quiet=True, max_steps=1000).summary["diagnostics"]
    assert cut["restitution_status"] == "in contact" and cut["coefficient_of_restitution"] is None  # no e yet
    run_scene(None, out, quiet=True, resume=out)
    (a, csv_a), (b, csv_b) = _result(straight), _result(out)
    assert b["resumed_from"]["step"] <= 1000 < a["steps"]
    assert a["steps"] == b["steps"] and a["simulated_time_s"] == b["simulated_time_s"]
    da, db = a["diagnostics"], b["diagnostics"]
    assert da["restitution_status"] == "separated", da  # a real e, not the -1 of a lost history
    for k in ("coefficient_of_restitution", "impact_velocity_m_s", "rebound_velocity_m_s"):
        assert da[k] == db[k], k  # JSON floats: equal to the last bit
    assert a["safeguards"] == b["safeguards"]
    assert csv_a == csv_b  # the whole history, from t = 0


@pytest.mark.slow
def test_finished_run_refuses_resume_and_keeps_its_summary(straight):
    before = (straight / "summary.json").read_bytes()
    with pytest.raises(ConfigError, match="has ended"):
        run_scene(None, straight, quiet=True, resume=straight)
    assert (straight / "summary.json").read_bytes() == before


@pytest.mark.slow
def test_reused_out_is_refused_and_overwrite_leaves_one_run(tmp_path):
    sc = _default()
    run_scene(sc, tmp_path, quiet=True, max_steps=40)
    n_first = len(list_snapshots(tmp_path))
    with pytest.raises(ConfigError, match="holds an earlier run.*--overwrite"):
        run_scene(sc, tmp_path, quiet=True, max_steps=20)
    sc["output"]["every_steps"], sc["output"]["every_time"] = 5, 0.0
    run_scene(sc, tmp_path, quiet=True, max_steps=10, overwrite=True)
    snaps = list_snapshots(tmp_path)
    steps = [read_snapshot(p)[1]["step"] for p in snaps]
    assert steps == [0, 5, 10], (steps, n_first)  # only the new run's snapshots remain


def test_resume_names_the_snapshot_it_skips(tmp_path):
    sc = _default()
    sc["output"]["every_steps"], sc["output"]["every_time"] = 10, 0.0
    run_scene(sc, tmp_path, quiet=True, max_steps=20)
    last = list_snapshots(tmp_path)[-1]
    junk = tmp_path / "snap_000099.h5"
    junk.write_bytes(b"truncated")
    _, _, meta, state, notes = resume_state(tmp_path)
    assert meta["path"] == str(last) and state is not None
    assert any("snap_000099.h5" in n for n in notes), notes


@pytest.mark.slow
def test_output_schedule_does_not_change_the_bits(mpi, tmp_path):
    """300 steps on 2 ranks, saved every 3 steps and every 100: the last snapshots are identical."""
    runs = {}
    for every in (3, 100):
        out = tmp_path / f"every{every}"
        checked(mpi.run_mpisph("run", "default", "--max-steps", "300", "--set", f"output.every_steps={every}",
                               "--set", "output.every_time=0", "--quiet", "--out", out, ranks=2, timeout=600))
        a, meta = read_snapshot(list_snapshots(out)[-1])
        assert meta["step"] == 300
        o = np.argsort(a["gid"])
        runs[every] = {k: v[o] for k, v in a.items()}
    for k in runs[3]:
        assert np.array_equal(runs[3][k], runs[100][k]), k


def test_cli_refuses_reused_out_in_one_line(tmp_path):
    checked(run_mpisph("run", "default", "--max-steps", "5", "--quiet", "--out", tmp_path, timeout=300))
    r = run_mpisph("run", "default", "--max-steps", "5", "--quiet", "--out", tmp_path, timeout=300)
    lines = r.stderr.strip().splitlines()
    assert r.returncode != 0 and len(lines) == 1 and "--overwrite" in lines[0], r.stderr


@pytest.mark.slow
def test_summary_records_the_schedule(straight):
    """summary.json lists one evaluation's stages in order, each with what it sends to the ghosts, and their
    time (the solver's own stage clock)."""
    s = json.loads((straight / "summary.json").read_text())
    stages = [st["stage"] for st in s["schedule"]]
    assert stages == ["neighbours", "eos", "contact_alpha", "pairs"]
    sends = {st["stage"]: st["sends"] for st in s["schedule"]}
    assert {"x", "v", "pressure", "irho", "vol"} <= set(sends["eos"]) and sends["contact_alpha"] == ["alpha"]
    assert set(s["stage_seconds"]) == set(stages) and s["stage_seconds"]["pairs"] > 0
