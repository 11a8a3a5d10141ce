"""Parallel correctness as a physics fact: a run on 1, 2, 3, 4, 5 or 8 ranks gives the same numbers to the last bit
(positions, velocities, densities, stresses, Sirono state; the energy ledger's entries where a case has it) with slab
and with ORB decomposition.

Every run of every scene happens in ONE mpiexec launch (run_scene_dump.py --plan): COMM_WORLD is split into
sub-communicators of 1, 2, ... ranks that run side by side, oversubscribing the 2-core machine, which only costs
time. Each case runs at least 200 steps.
"""
import numpy as np
import pytest
from mpi_helpers import ROOT

CASES = {
    # 3D porous-porous collision: Sirono state machine, plasticity, tensorial correction
    "porous3d": ("jobs/porous_collision.toml", 200,
                 ["bodies.left.radius=0.2e-3", "bodies.right.radius=0.2e-3", "bodies.right.center=[0.21e-3, 0.03e-3, 0]",
                  "bodies.left.center=[-0.21e-3, 0, 0]"]),
    # 2D bead drop: rigid bead (exact rigid-body sums), contact viscosity (alpha halo), boundary particles, gravity
    "bead2d_rigid": ("jobs/bead_drop_2d.toml", 200,
                     ["bodies.dust.spacing=1.6e-4", "bodies.bead.spacing=1.6e-4", "bodies.dust.size=[3.2e-3, 1.6e-3]",
                      "bodies.dust.center=[0, -0.8e-3]", "materials.glass.rigid=true", "output.every_time=0"]),
    # two aggregates head-on through the contact effect (interface pairs across ranks, their pieces on ghosts)
    "contact3d": ("jobs/two_aggregates.toml", 200,
                  ["bodies.upper.radius=0.25e-3", "bodies.lower.radius=0.25e-3", "bodies.upper.center=[0, 0, 0.3e-3]",
                   "bodies.lower.center=[0, 0, -0.3e-3]", "output.every_time=0"]),
    # the same at 2 m/s with the interface bond (docs/PHYSICS.md: the interface bond): band sides, bond damage and
    # open flags on ghosts, the bond's work routed at the commit, the ledger's tallies of the work in tension
    "bond3d": ("jobs/two_aggregates.toml", 200,
               ["bodies.upper.radius=0.25e-3", "bodies.lower.radius=0.25e-3", "bodies.upper.center=[0, 0, 0.27e-3]",
                "bodies.lower.center=[0, 0, -0.27e-3]", "bodies.upper.velocity=[0, 0, -1.0]",
                "bodies.lower.velocity=[0, 0, 1.0]", "effects.damage=true", "materials.dust.fracture_energy=0.03",
                "materials.dust.work_of_separation=5e-5", "contact.weld_pressure=inf", "output.every_time=0",
                "diagnostics.energy_ledger=true"]),
    # the surface attraction (docs/PHYSICS.md): the pair potential across ranks, between bodies and with wall images
    "surface3d": ("jobs/two_aggregates.toml", 200,
                  ["bodies.upper.radius=0.25e-3", "bodies.lower.radius=0.25e-3", "bodies.upper.center=[0, 0, 0.27e-3]",
                   "bodies.lower.center=[0, 0, -0.27e-3]", "bodies.upper.velocity=[0, 0, -0.05]",
                   "bodies.lower.velocity=[0, 0, 0.05]", "contact.adhesion=potential",
                   "materials.dust.work_of_separation=5e-3", "contact.weld_pressure=inf", "output.every_time=0"]),
    # ... with the energy ledger: its power meter in the loops, its exact sums (the ledger's entries compared too)
    "surface_wall3d": ("jobs/default.toml", 200,
                       ["bodies.aggregate.radius=0.25e-3", "bodies.aggregate.center=[0, 0, 0.27e-3]",
                        "bodies.aggregate.velocity=[0, 0, -0.05]", "contact.adhesion=potential",
                        "materials.dust.work_of_separation=5e-3", "output.every_time=0",
                        "diagnostics.energy_ledger=true"]),
    # the tensorial correction's consistent form: C from a stage before the pairs, on ghosts and mirrored on images
    "consistent_wall3d": ("jobs/default.toml", 200,
                          ["bodies.aggregate.radius=0.25e-3", "bodies.aggregate.center=[0, 0, 0.28e-3]",
                           "tensorial_correction.form=consistent", "output.every_time=0"]),
    # 8.4 m/s onto a free-slip target with the welded contact's tangential hold (walls.cohesion: the weld record of
    # owned rows, the push of the images, the cut after the step) and the ledger's friction entry
    "hold_wall3d": ("jobs/fragmentation.toml", 200,
                    ["bodies.aggregate.radius=0.25e-3", "bodies.aggregate.center=[0, 0, 0.27e-3]",
                     "walls.0.slip=true", "walls.0.cohesion=1e3", "walls.0.alpha=0", "effects.viscosity=off",
                     "tensorial_correction.form=consistent", "output.every_time=0", "diagnostics.energy_ledger=true"]),
    # 3D aggregate on the glass target (wall ghosts of halo particles, the contact effect on their images)
    "wall3d": ("jobs/default.toml", 200, ["bodies.aggregate.radius=0.25e-3", "bodies.aggregate.center=[0, 0, 0.28e-3]",
                                         "output.every_time=0"]),
}
# (ranks, decomposition) compared with the 1-rank reference (the serial domain: its method is not used)
RUNS = [(2, "slab"), (2, "orb"), (3, "orb"), (3, "slab"), (4, "orb"), (5, "orb"), (5, "slab"), (8, "orb"),
        (8, "slab")]
RANKS = max(n for n, _ in RUNS)
TIMEOUT = 2400.0  # s for the one launch, a hang guard: 11 min were measured with 2-5 other simulations running


def run(mpi, name: str, ranks: int, method: str, out) -> dict:
    path, steps, sets = CASES[name]
    return mpi.dump_run(ROOT / path, steps, out / f"{name}_{method}_{ranks}.npz", ranks,
                        [*sets, f"decomposition.method={method}"])


@pytest.fixture(scope="module")
def dumps(mpi, tmp_path_factory):
    """Run every case once in one launch: first the 1-rank references (each compiles its scene's kernels into
    numba's cache, one scene per rank), then all multi-rank runs, packed into rounds of RANKS ranks."""
    out = tmp_path_factory.mktemp("rank_independence")
    plan = [[run(mpi, name, 1, "orb", out) for name in CASES],
            [run(mpi, name, n, method, out) for name in CASES for n, method in RUNS]]
    mpi.scene_dumps(plan, out, ranks=RANKS, timeout=TIMEOUT)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_bitwise_identical_on_1_to_8_ranks(name, dumps):
    def load(ranks, method):
        return dict(np.load(dumps / f"{name}_{method}_{ranks}.npz"))

    ref = load(1, "orb")
    assert ref["step"] >= 200
    moved = np.abs(ref["v"]).max() > 0 and np.isfinite(ref["x"]).all()
    assert moved
    for ranks, method in RUNS:
        got = load(ranks, method)
        assert got["fewest_owned"].size == ranks
        for k in set(ref) - {"fewest_owned"}:  # the per-rank particle counts differ by design
            assert np.array_equal(ref[k], got[k]), f"{name}: field {k} differs on {ranks} ranks ({method})"
