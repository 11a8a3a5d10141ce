"""The command line under mpirun: the default scene runs on 2 ranks and writes summary.json; bad input on
2 ranks gives one line, printed once, and every rank exits non-zero (no hang)."""
import json


def test_default_scene_on_two_ranks_writes_summary(mpi, tmp_path):
    r = mpi.run_mpisph("--max-steps", "3", "--out", tmp_path, ranks=2, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "scene 'default'" in r.stdout and str(tmp_path) in r.stdout
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["ranks"] == 2 and s["steps"] == 3 and s["particles"] == 895
    for key in ("scene", "simulated_time_s", "wall_time_s", "particle_steps_per_s", "diagnostics"):
        assert key in s
    assert s["simulated_time_s"] > 0
    assert "coefficient_of_restitution" in s["diagnostics"]
    assert (tmp_path / "scene.toml").is_file()
    # what the busiest rank sent: each of the 3 steps refreshes the ghosts (to the one other rank), and at least
    # the first build migrated rows and built the halo
    t = s["traffic_per_rank"]
    assert t["refresh"]["calls"] >= 3 and t["refresh"]["messages"] == t["refresh"]["calls"]
    assert t["refresh"]["bytes"] > 0 and t["halo"]["calls"] >= 1 and t["halo"]["bytes"] > t["halo"]["calls"]
    assert t["reduce"]["calls"] > 0 and t["reduce"]["messages"] == 0


def test_bad_input_on_two_ranks_is_one_line_once(mpi):
    r = mpi.run_mpisph("run", "jobs/porous_collision.toml", "--set", "numerics.courant=-1", ranks=2, timeout=240)
    assert r.returncode != 0
    errs = [l for l in r.stderr.splitlines() if l.startswith("mpisph: error")]
    assert errs == ["mpisph: error: numerics.courant = -1.0: must be > 0"], r.stderr
