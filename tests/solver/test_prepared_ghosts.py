"""`prepare` runs on the owned rows only; the wall images get their stage values (p, 1/rho, V, the limited
deviator) by reflection of their sources' (`mpisph.solver.local_solver`). They must be the bits the image would compute itself
from its own mirrored fields, in the default scene during the contact (Sirono clipping and von Mises limiting
active). Ghosts of other ranks get their owners' values: the rank-independence tests compare whole runs."""
import numpy as np
import pytest

from mpisph.scene import reader as scene_mod
from mpisph.jobs import scene_file
from mpisph.solver.simulation import Simulation

RAW = ("rho", "S", "rho0p", "K")  # what the EOS and the effects' prepare terms read


@pytest.fixture(scope="module")
def in_contact():
    """The default scene (895 particles) 400 steps in: in contact with the wall, which mirrors its lowest rows
    (without the contact viscosity, so that c is a stage array no image needs)."""
    sets = ["output.every_time=0", "effects.viscosity=off", "walls.0.alpha=0"]
    sim = Simulation(scene_mod.load(scene_file("default"), sets))
    for _ in range(400):
        sim.advance()
    q = sim.halo()
    sim.evaluate(q)
    return sim, q


@pytest.mark.slow
def test_images_get_the_stage_values_they_would_compute(in_contact):
    sim, q = in_contact
    ev = sim.solver.last
    n, n_all = q.n_local, len(q)
    assert n_all > n  # wall images exist
    shipped = {name: ev.arrays[name].copy() for name in sim.pl.ghost_arrays}
    assert set(shipped) >= {"pressure", "irho", "vol", "Slim"}
    assert (np.abs(shipped["Slim"][:n]).sum(axis=(1, 2)) > 0).sum() > n // 2  # a stressed body: not vacuous
    assert (shipped["pressure"][n:] != 0).any()  # images in compression
    sim.walls.refresh(q, RAW)  # give the images their sources' raw fields, then let every row prepare itself
    sim.solver.prepare(n_all, ev.st)
    for name, before in shipped.items():
        assert np.isfinite(before).all(), name  # every image row was written
        assert np.array_equal(before, ev.arrays[name]), name


def test_rows_no_refresh_writes_stay_nan(in_contact):
    """A stage array that no pair term reads on images (c without viscosity) is not sent: its image rows are NaN,
    so a term that read them undeclared would give a non-finite rate, never a stale value."""
    sim, q = in_contact
    sim.solver.last = None  # a fresh evaluation (the other test lets every row prepare)
    sim.evaluate(q)
    ev = sim.solver.last
    assert "c" not in sim.pl.ghost_arrays
    assert np.isfinite(ev.arrays["c"][:q.n_local]).all()
    assert np.isnan(ev.arrays["c"][q.n_local:]).all()
