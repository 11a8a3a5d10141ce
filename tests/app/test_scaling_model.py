"""`bench traffic` and `bench model` (mpisph/app/bench/scaling_model.py): the model's pieces on figures with a known
answer, and the two commands end to end on the default scene (2 ranks, one counted step). No timing is asserted:
the end-to-end test checks what the counts must be, never how fast anything ran."""
import json
import math

import numpy as np
import pytest
from mpi_helpers import checked, run_mpisph

from mpisph.app.bench import scaling_model as sm
from mpisph.decomposition.traffic import PURPOSES


def _traffic(**figs):
    t = {k: {"calls": 0, "messages": 0, "bytes": 0} for k in PURPOSES}
    for k, v in figs.items():
        t[k] = dict(zip(("calls", "messages", "bytes"), v))
    return t


def test_network_seconds_are_latencies_and_bytes_over_the_bandwidth():
    alpha, beta = 2e-6, 1e10
    t = _traffic(refresh=(2, 6, 1_000_000), reduce=(3, 0, 48))
    got = sm.net_seconds(t, 16, alpha, beta)
    expect = 6 * alpha + 1e6 / beta + 4 * (3 * alpha + 48 / beta)  # log2(16) = 4 rounds per Allreduce
    assert got == pytest.approx(expect, rel=1e-12)
    assert sm.net_seconds(t, 1, alpha, beta) == 0.0  # one rank sends nothing


def _run(ranks, n, pairs, rows, a, b, c, d, rebuild_fraction=0.25):
    fig = lambda v: {"mean": v, "max": v}  # noqa: E731
    quiet = a * pairs + b * rows + c
    return {"ranks": ranks, "particles": n, "owned": fig(rows), "mirrors": fig(0.0), "ghosts": fig(0.0),
            "pairs": fig(pairs), "cpu_s": fig(quiet), "loop_cpu_s": fig(a * pairs),
            "rebuild_cpu_s": fig(quiet + d * rows), "rebuild_fraction": rebuild_fraction}


def test_calibration_recovers_the_costs_of_synthetic_runs():
    a, b, c, d = 16e-9, 400e-9, 4e-4, 2e-6
    runs = [_run(1, n, 150.0 * n * (1 - 0.3 * n ** (-1 / 3)), n, a, b, c, d) for n in (900, 4000, 11000, 30000)]
    cal = sm.calibrate(runs)
    assert cal["a_s_per_pair"] == pytest.approx(a, rel=1e-9)
    assert cal["b_s_per_row"] == pytest.approx(b, rel=1e-6)
    assert cal["c_s_per_step"] == pytest.approx(c, rel=1e-6)
    assert cal["d_s_per_row_rebuild"] == pytest.approx(d, rel=1e-6)
    with pytest.raises(SystemExit, match="needs >= 2 one-rank runs"):
        sm.calibrate(runs[:1])


def _summary_traffic(**figs):
    """A `summarise` record's traffic: each figure as {mean, max}."""
    return {k: {q: {"mean": v, "max": v} for q, v in fig.items()} for k, fig in _traffic(**figs).items()}


def test_extrapolated_ghosts_follow_the_cube_shell_through_the_reference():
    ref = {"ranks": 8, "particles": 8000, "reach_over_dx": 2.0, "owned": {"mean": 1000.0, "max": 1100.0},
           "ghosts": {"mean": 500.0, "max": 600.0}, "mirrors": {"mean": 0.0, "max": 0.0},
           "pairs": {"mean": 1.6e5, "max": 1.7e5}, "per_step": _summary_traffic(refresh=(2, 6, 6e5)),
           "per_rebuild": _summary_traffic()}
    one = {**ref, "ranks": 1, "owned": {"mean": 8000.0, "max": 8000.0}, "ghosts": {"mean": 0.0, "max": 0.0},
           "pairs": {"mean": 1.2e6, "max": 1.2e6}}
    assert sm.extrapolate([one, ref], 8, 8000) is ref  # a measured rank count: its own counts
    shell = lambda n: (n ** (1 / 3) + 4.0) ** 3 - n  # noqa: E731
    far = sm.extrapolate([one, ref], 64, 8000)
    assert far["ghosts"]["mean"] == pytest.approx(500.0 * shell(125.0) / shell(1000.0), rel=1e-12)
    assert far["owned"]["max"] == pytest.approx(125.0 * 1.1, rel=1e-12)
    assert far["per_step"]["refresh"]["messages"]["max"] == 6  # held at the reference's
    assert far["per_step"]["refresh"]["bytes"]["max"] == pytest.approx(6e5 * far["ghosts"]["max"] / 600.0, rel=1e-12)
    alone = sm.extrapolate([one, ref], 1, 30000)  # one rank of another size: no ghosts and no imbalance
    assert alone["ghosts"]["mean"] == 0.0 and alone["owned"]["max"] == 30000.0
    assert alone["pairs"]["max"] == pytest.approx(30000 * 1.2e6 / 8000, rel=1e-12)


@pytest.mark.slow
def test_traffic_and_model_end_to_end(mpi, tmp_path):
    sp = 5e-4 / 6  # the default scene's spacing (m)
    for k, spacing in enumerate((sp, sp * 1.5)):  # two one-rank calibration runs of different sizes
        checked(run_mpisph("bench", "traffic", "--job", "default", "--ranks", 1, "--steps", 2, "--set",
                           f"bodies.0.spacing={spacing}", "--out", tmp_path / f"cal{k}.json", timeout=600))
    checked(run_mpisph("bench", "traffic", "--job", "default", "--ranks", 2, "--steps", 1, "--out",
                       tmp_path / "two.json", timeout=600))
    two = json.loads((tmp_path / "two.json").read_text())["runs"][0]
    assert two["ranks"] == 2 and two["particles"] == 895
    assert two["owned"]["mean"] * 2 == pytest.approx(895)
    assert two["ghosts"]["mean"] > 0
    refresh = two["per_step"]["refresh"]
    # every refresh sends each ghost's row once, to the one other rank
    assert refresh["messages"]["mean"] == refresh["calls"]["mean"] > 0
    raw = json.loads((tmp_path / "raw" / "two_p2.json").read_text())
    ghosts = sum(r["steps"][0]["ghosts"] for r in raw["per_rank"])
    sent = sum(r["steps"][0]["traffic"]["refresh"]["bytes"] for r in raw["per_rank"])
    calls = raw["per_rank"][0]["steps"][0]["traffic"]["refresh"]["calls"]
    assert sent % (8 * ghosts) == 0 and sent > 0  # whole float64 rows of the ghosts
    assert two["per_rebuild"]["halo"]["calls"]["mean"] == 1  # the forced rebuild built one halo
    cal = ",".join(str(tmp_path / f"cal{k}.json") for k in range(2))
    out = tmp_path / "model"
    checked(run_mpisph("bench", "model", "--traffic", f"default={tmp_path / 'two.json'}", "--calibration", cal,
                       "--out", out, timeout=600))
    res = json.loads((out / "scaling_model.json").read_text())["problems"]["default"]
    strong = res["strong"]
    assert [r["ranks"] for r in strong] == list(sm.RANKS_MODEL)
    assert all(math.isfinite(r["step_s"]) and r["step_s"] > 0 for r in strong)
    assert strong[0]["efficiency"] == 1.0 and strong[0]["net_s"] == 0.0
    assert (out / "scaling_model.png").stat().st_size > 0
    assert calls >= 1
