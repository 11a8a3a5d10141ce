"""Keys varied together in `python -m mpisph study` (mpisph/app/study.py parse_vary/cases/vary_keys)."""
import pytest

from mpisph.materials import ConfigError
from mpisph.app.study import cases, parse_vary, vary_keys


def test_keys_varied_together_move_in_step_and_cross_the_other_keys():
    vary = parse_vary(["bodies.dust.spacing,bodies.bead.spacing=[1e-4,1e-4],[5e-5,5e-5]",
                       "bodies.bead.velocity=[0,-0.2],[0,-0.4]"])
    assert vary_keys(vary) == ["bodies.dust.spacing", "bodies.bead.spacing", "bodies.bead.velocity"]
    grid = cases(vary)
    assert len(grid) == 4  # 2 tuples x 2 velocities, not 2 x 2 x 2
    for c in grid:
        d = dict(kv.split("=", 1) for kv in c)
        assert d["bodies.dust.spacing"] == d["bodies.bead.spacing"]
    assert {tuple(c) for c in grid} >= {("bodies.dust.spacing=5e-5", "bodies.bead.spacing=5e-5",
                                         "bodies.bead.velocity=[0,-0.4]")}


@pytest.mark.parametrize("bad", ["a.b,a.c=1,2", "a.b,a.c=[1],[2,3]", "a.b,a.c=[1,2,3]"])
def test_a_tuple_of_the_wrong_length_is_a_config_error(bad):
    with pytest.raises(ConfigError, match="varied together"):
        parse_vary([bad])


def test_study_runs_the_grid_and_reports_deviation_and_cost(tmp_path):
    """Serial end to end: 2 cases of a small wall-bounce scene, CSV with one row per case, the deviation from the
    reference (last) case exactly 0 for the reference itself, the lab deviation, and the Pareto PNG."""
    import csv

    from mpisph.app.study import main
    out = tmp_path / "s"
    rc = main(["default", "--vary", "numerics.courant=0.2,0.3", "--max-steps", "5", "--out", str(out),
               "--set", "bodies.aggregate.radius=0.25e-3", "--set", "output.every_time=0",
               "--lab", "max_filling_factor=0.3", "--metric", "max_filling_factor"])
    assert rc == 0
    rows = list(csv.DictReader(open(out / "study.csv")))
    assert [r["numerics.courant"] for r in rows] == ["0.2", "0.3"]
    assert float(rows[1]["max_filling_factor.rel_dev_from_reference"]) == 0.0
    lab = float(rows[0]["max_filling_factor.rel_dev_from_lab"])
    assert lab == (float(rows[0]["max_filling_factor"]) - 0.3) / 0.3
    assert all(int(r["steps"]) == 5 and float(r["cpu_time_s"]) >= 0 for r in rows)
    assert (out / "study.png").stat().st_size > 0 and (out / "case_000" / "summary.json").is_file()
    assert (out / "study_vs_key.png").stat().st_size > 0  # the metric against the varied key, with the lab line


def test_default_metric_is_the_lab_one_else_the_diagnostics_primary():
    from mpisph import jobs, scene
    from mpisph.app.study import default_metric
    sc = scene.load(jobs.path("default"))
    ref = {"impact_velocity_m_s": -0.2, "coefficient_of_restitution": 0.21}
    assert default_metric(sc, {}, ref) == "coefficient_of_restitution"  # not the first key, the impact speed
    assert default_metric(sc, {"max_filling_factor": 0.3}, ref) == "max_filling_factor"


@pytest.mark.slow
def test_study_on_two_ranks_splits_the_cases(mpi, tmp_path):
    """Under mpiexec -n 2 the two cases run side by side on one rank each (split communicator) and give the same
    diagnostics as the serial study, to the last bit (the run is rank-count independent)."""
    import json

    args = ["study", "default", "--vary", "numerics.courant=0.2,0.3", "--max-steps", "5",
            "--set", "bodies.aggregate.radius=0.25e-3", "--set", "output.every_time=0"]
    mpi.checked(mpi.run_mpisph(*args, "--out", tmp_path / "a", timeout=600))
    mpi.checked(mpi.run_mpisph(*args, "--out", tmp_path / "b", ranks=2, timeout=600))
    a = json.loads((tmp_path / "a" / "study.json").read_text())["rows"]
    b = json.loads((tmp_path / "b" / "study.json").read_text())["rows"]
    for ra, rb in zip(a, b):
        assert rb["particles"] == ra["particles"] and rb["steps"] == ra["steps"]
        assert rb["max_filling_factor"] == ra["max_filling_factor"]
        assert rb["rebound_velocity_m_s"] == ra["rebound_velocity_m_s"]
    for k in (0, 1):
        assert json.loads((tmp_path / "b" / f"case_{k:03d}" / "summary.json").read_text())["ranks"] == 1
