"""Smoke test of `python -m mpisph bench solver`: it runs, writes its JSON, and counts what it claims to count.

No timing thresholds: the figures only have to be positive and finite. The pair count is checked exactly against
the cubic lattice (the block barely moves in two steps, and no lattice distance lies near the support 2.6 dx).
"""
import json
import math
from itertools import product
from pathlib import Path

import numpy as np
import pytest
from mpi_helpers import checked, run_mpisph

from mpisph.solver import pipeline
from mpisph.app.bench import STAGES, block_scene
from mpisph.solver.particles import FIELDS, field_shape

N = 2000  # requested; the block is the nearest odd cube, 13^3 = 2197
SIDE = 13
H_OVER_DX = 1.3


def lattice_pairs_per_particle(side: int, support: float) -> float:
    """Directed pairs |x_i - x_j| < support (in dx) of a side^3 cubic lattice, per particle (exact count)."""
    k = int(support)
    total = 0
    for d in product(range(-k, k + 1), repeat=3):
        if 0 < sum(a * a for a in d) < support * support:
            total += math.prod(side - abs(a) for a in d)
    return total / side ** 3


def run_bench(out: Path) -> dict:
    checked(run_mpisph("bench", "solver", "--n", N, "--steps", 1, "--repeats", 1, "--out", out, cwd=out.parent,
                       timeout=900))
    return json.loads(out.read_text())["solver"]


@pytest.mark.slow
def test_bench_solver_smoke(tmp_path):
    rec = run_bench(tmp_path / "bench.json")
    res = rec["results"]
    for key in ("fused_rates_pairs_per_cpu_s", "fused_rates_pairs_per_s", "fused_rates_pairs_per_s_in_steps",
                "reference_minimal_pair_pairs_per_cpu_s", "reference_gather_pairs_per_cpu_s",
                "neighbour_search_pairs_per_cpu_s", "particle_steps_per_s", "particle_steps_per_cpu_s", "step_s",
                "memory_bytes_per_particle", "memory_neighbour_lists_bytes_per_particle", "ru_maxrss_bytes"):
        assert isinstance(res[key], float) and math.isfinite(res[key]) and res[key] > 0, (key, res[key])
    assert set(res["stages_s_per_step"]) == set(STAGES) == set(res["stages_cpu_s_per_step"])
    assert all(math.isfinite(v) and v >= 0 for v in res["stages_cpu_s_per_step"].values())
    assert res["stages_cpu_s_per_step"]["fused_rates"] > 0
    # Verlet lists: the neighbour stage has a cost exactly on the timed steps that rebuilt the lists
    assert (res["stages_cpu_s_per_step"]["neighbours"] > 0) == (res["neighbour_rebuilds_in_timed_steps"] > 0)
    assert res["particles"] == SIDE ** 3
    # predictor-corrector evaluates the rates twice per step
    assert res["rates_evaluations_per_step"] == 2
    # the pair accounting is the lattice's exact count (support 2 h = 2.6 dx)
    expected = lattice_pairs_per_particle(SIDE, 2 * H_OVER_DX)
    assert abs(res["pairs_per_particle"] - expected) < 1e-9 * expected, (res["pairs_per_particle"], expected)
    # memory: the particle arrays are exactly the scene's fields; the neighbour lists hold >= one int32 per directed
    # pair (the full lists) and one per pair (the half lists)
    pl = pipeline.build(block_scene(N))
    per_particle = sum(int(np.prod(field_shape(f, 1, 3))) * np.dtype(FIELDS[f].dtype).itemsize for f in pl.fields)
    assert res["memory_particle_arrays_bytes_per_particle"] == per_particle
    assert res["memory_neighbour_lists_bytes_per_particle"] >= (4 + 2) * res["pairs_per_particle"]
    assert res["memory_bytes_per_particle"] >= per_particle + res["memory_neighbour_lists_bytes_per_particle"]
    assert rec["machine"]["cores"] >= 1 and rec["config"]["steps"] == 1


@pytest.mark.slow  # six launches of the default scene (two of them on 2 ranks): ~15-30 s on 2 loaded cores
def test_bench_scaling_runs_from_another_directory(tmp_path, mpi):
    """`bench scaling` from a folder that is not the repository: its shipped scene is found through mpisph.jobs,
    every case runs, and the JSON holds the figures."""
    out = tmp_path / "scaling.json"
    checked(run_mpisph("bench", "scaling", "--job", "default", "--steps", 2, "--out", out, cwd=tmp_path,
                       timeout=600))
    res = json.loads(out.read_text())
    assert res["job"] == "default" and res["steps"] == 2 and res["particles"] > 0
    assert set(res["cases"]) == {"orb", "slab"}
    for key in ("one_rank_s_per_step", "two_copies_s_per_step", "ceiling_speedup"):
        assert math.isfinite(res[key]) and res[key] > 0, (key, res[key])
    assert all(c["s_per_step"] > 0 for c in res["cases"].values())
    # the figures are the ratios they are documented as, round by round (one round here)
    r = res["rounds"][0]
    assert r["ceiling_speedup"] == 2 * r["one_rank_s_per_step"] / r["two_copies_s_per_step"]
    for c in r["cases"].values():
        assert c["speedup"] == r["one_rank_s_per_step"] / c["s_per_step"]
        assert c["fraction_of_ceiling"] == c["speedup"] / r["ceiling_speedup"]


@pytest.mark.slow
def test_bench_scaling_interleaved_steps_every_run_alike(tmp_path, mpi):
    """`bench scaling --interleaved`: one 2-rank job steps the one-rank run, the two copies and the 2-rank run in
    turn, block by block; each ends at the same step, and the JSON holds one time per block of each."""
    out = tmp_path / "interleaved.json"
    checked(run_mpisph("bench", "scaling", "--interleaved", "--job", "default", "--steps", 6, "--block", 2,
                       "--rounds", 1, "--out", out, cwd=tmp_path, timeout=600))
    res = json.loads(out.read_text())
    run = res["rounds"][0]
    assert run["steps"] == 6 and run["particles"] > 0 and run["decomposition"] == "orb"
    assert {k: len(v) for k, v in run["seconds_per_step"].items()} == {"one": 3, "copies": 3, "two": 3}
    assert set(run["steps_taken"].values()) == {run["warm_steps"] + 6}
    assert run["fraction_of_ceiling"] == run["two_copies_s_per_step"] / (2 * run["two_ranks_s_per_step"])
    assert res["per_round_fraction_of_ceiling"] == [run["fraction_of_ceiling"]]
