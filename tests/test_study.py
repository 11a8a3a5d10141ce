"""Keys varied together in `python -m mpisph study` (mpisph/app/study.py parse_vary/cases/vary_keys)."""
import pytest

from mpisph.errors import ConfigError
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
    from mpisph import jobs
    from mpisph.scene import reader as scene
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


def test_observed_order_and_richardson_of_a_known_sequence():
    """M(h) = 1 + 3 h^2 at h = 0.4, 0.2, 0.1: order 2 and the Richardson estimate 1, to rounding."""
    from mpisph.app.converge import converged, observed_order
    keys = [0.4, 0.2, 0.1]
    vals = [1 + 3 * k * k for k in keys]
    o = observed_order(keys, vals)
    assert o["order"] == pytest.approx(2.0, rel=1e-12) and o["richardson"] == pytest.approx(1.0, rel=1e-12)
    assert observed_order(keys, [1.0, 2.0, 1.5])["order"] is None  # not monotone: no order
    assert observed_order([0.4, 0.2, 0.15], vals) is None  # ratios 2 and 1.33: no single ratio
    assert converged(1.0, 1.01, 0.02) and not converged(1.0, 1.05, 0.02) and not converged(None, 1.0, 0.5)


def test_converge_stops_when_the_observable_settles(tmp_path):
    """A ladder of one scene key whose observable does not depend on it (the time step's Courant factor for the
    first 5 steps' max filling factor is far below the tolerance): it stops after the second case and writes
    the table and plot."""
    import csv
    import json

    from mpisph.app.study import main
    out = tmp_path / "c"
    rc = main(["default", "--converge", "numerics.courant=0.3,0.29,0.28,0.27", "--metric", "max_filling_factor",
               "--tol", "0.05", "--max-steps", "5", "--out", str(out), "--set", "bodies.aggregate.radius=0.25e-3",
               "--set", "output.every_time=0"])
    assert rc == 0
    rows = list(csv.DictReader(open(out / "converge.csv")))
    assert len(rows) == 2  # converged at the second rung, the other two never ran
    res = json.loads((out / "converge.json").read_text())
    assert res["status"].startswith("converged") and (out / "converge.png").stat().st_size > 0
    assert not (out / "case_002").exists()


def test_converge_stops_at_the_budget(tmp_path):
    import json

    from mpisph.app.study import main
    out = tmp_path / "b"
    assert main(["default", "--converge", "numerics.courant=0.3,0.2", "--metric", "max_filling_factor",
                 "--tol", "1e-30", "--budget-cpu", "1e-9", "--max-steps", "3", "--out", str(out),
                 "--set", "bodies.aggregate.radius=0.25e-3", "--set", "output.every_time=0"]) == 0
    res = json.loads((out / "converge.json").read_text())
    assert res["status"].startswith("budget") and len(res["rows"]) == 1
