"""The memory estimate (mpisph.solver.memory_estimate): the particle count of each shape against the built lattice,
and a refusal in one line of what exceeds the available memory."""
import pytest

from mpisph import jobs
from mpisph.scene import reader as scene
from mpisph.scene.geometry import build_bodies
from mpisph.errors import ConfigError
from mpisph.solver.memory_estimate import GIB, check_memory, estimate, estimate_particles, neighbours_per_particle


@pytest.mark.parametrize("name", ["default", "bead_drop_2d_reduced", "fragmentation"])
def test_particle_count_within_a_few_percent_of_the_built_set(name):
    sc = scene.load(jobs.path(name))
    built = build_bodies(sc)["x"].shape[0]
    # the lattice's surface layer: a sphere of 6-10 spacings per radius is within ~5 % of its volume count
    assert abs(estimate_particles(sc) / built - 1.0) < 0.06, (estimate_particles(sc), built)


def test_more_ranks_need_less_memory_each():
    sc = scene.load(jobs.path("default"), ["bodies.aggregate.spacing=2e-5"])
    one, four = estimate(sc, 1), estimate(sc, 4)
    assert four["run_bytes"] < one["run_bytes"]
    assert four["per_rank"] < one["per_rank"]


def test_a_scene_that_writes_snapshots_holds_one_more_copy_of_its_rows():
    """The writers build each file in memory: the owned rows of every field once more, at the moment of writing."""
    from mpisph.solver.memory_estimate import BASE_BYTES, _row_bytes
    from mpisph.solver.particles import FIELDS
    on = estimate(scene.load(jobs.path("default"), ["bodies.aggregate.spacing=2e-5"]), 2)
    off = estimate(scene.load(jobs.path("default"), ["bodies.aggregate.spacing=2e-5", "output.every_time=0"]), 2)
    assert off["snapshot_bytes"] == 0.0
    assert on["snapshot_bytes"] == _row_bytes(FIELDS, 3) * on["per_rank"]
    assert on["bytes_per_rank"] == BASE_BYTES + max(on["build_bytes"], on["run_bytes"] + on["snapshot_bytes"])
    assert on["bytes_per_rank"] > off["bytes_per_rank"]


def test_refusal_names_count_and_estimate():
    sc = scene.load(jobs.path("default"), ["bodies.aggregate.spacing=2.5e-6"])
    with pytest.raises(ConfigError) as e:
        check_memory(sc, 2, available=8 * GIB)
    msg = str(e.value)
    assert "\n" not in msg and "particles" in msg and "GiB per rank on 2 rank(s)" in msg and "8 GiB" in msg
    assert check_memory(scene.load(jobs.path("default")), 1, available=8 * GIB)["particles"] > 800


def test_neighbours_of_an_interior_particle_are_the_lattice_points_in_reach():
    # one body, h/dx = 1.3, skin 0.1: the points of the simple cubic lattice within 2.73 spacings, as the docstring says
    sc = scene.load(jobs.path("default"))
    assert len(sc["bodies"]) == 1 and sc["numerics"]["h_over_dx"] == 1.3 and sc["numerics"]["skin"] == 0.1
    assert neighbours_per_particle(sc["bodies"][0], sc) == 80.0
