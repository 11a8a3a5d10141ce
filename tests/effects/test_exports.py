"""What an effect exports (mpisph/effects/exports.py, `Effect.exports`): one declaration, read by the diagnostics by
exported name and written by the output for the owned rows. Facts asserted: the contact effect's `interface_pairs`
are its stage array's owned rows of the last evaluation (each particle's count of particles of the other block
within 2 h_ij, against a brute-force count), they are written to a snapshot with their unit and read back; a name no enabled effect exports is
refused with one line that says which effect to enable; a derived export is computed from the evaluation; an
export is a stage array or derived, not both; two effects cannot export one name."""
from types import SimpleNamespace

import numpy as np
import pytest
from solver.solver_helpers import elastic, make_sim, rates_now

from mpisph import effects
from mpisph.effects import Effect, Export, exports
from mpisph.fieldspec import FieldSpec
from mpisph.solver.particles import FIELDS, Particles

DX = 1.0e-3  # m


def pressed_blocks(contact: bool):
    """Two 3 x 3 x 3 elastic blocks one spacing apart along x (their facing layers interact), compressed."""
    box = {"shape": "box", "material": "el", "spacing": DX, "size": [3 * DX * 0.999] * 3}
    bodies = [{**box, "name": "a", "center": [-1.5 * DX, 0.0, 0.0]}, {**box, "name": "b", "center": [1.5 * DX, 0.0, 0.0]}]
    sim = make_sim(3, bodies, materials={"el": elastic()}, effects={"contact": contact})
    sim.p.rho[:] = 1010.0
    rates_now(sim)
    return sim


@pytest.fixture(scope="module")
def contact_sim():
    return pressed_blocks(True)


def test_the_contact_effect_exports_its_interface_pairs(contact_sim):
    sim = contact_sim
    n = sim.p.n_local
    ev = sim.solver.last
    assert "interface_pairs" in exports.available(sim.pl) and exports.provider("interface_pairs") == "contact"
    got = exports.values("interface_pairs", sim.pl, ev, n)
    assert got.shape == (n,) and got.dtype == np.float64
    assert np.array_equal(got, ev.arrays["contact_pairs"][:n])
    x, h, piece = sim.p.x[:n], sim.p.h[:n], sim.p.piece[:n]
    d = np.linalg.norm(x[:, None] - x[None], axis=-1)
    across = ((d < h[:, None] + h[None]) & (piece[:, None] != piece[None])).sum(axis=1)  # brute force, 2 h_ij
    assert across.max() > 0 and (across == 0).any() and np.array_equal(got, across)
    assert exports.values("interface_pairs", sim.pl, None, n) is None  # no evaluation yet: nothing to read


def test_the_output_writes_the_exports_of_the_owned_rows(contact_sim, tmp_path):
    """What `Simulation.snapshot_particles` adds: `exports.arrays` beside the fields, written and read back."""
    from mpisph.io.snapshot import read_snapshot, write_snapshot
    sim = contact_sim
    n = sim.p.n_local
    out = exports.arrays(sim.pl, sim.solver.last, n)
    assert list(out) == ["interface_pairs"] and exports.arrays(sim.pl, None, n) == {}
    assert FIELDS["interface_pairs"].unit == "1"  # its spec joined the fields' (unit and description for writers)
    arrays = {**{k: a[:n] for k, a in sim.p.arrays.items()}, **out}
    path = write_snapshot(tmp_path, 0, Particles(3, arrays, n), {"time": 0.0, "step": 0, "dt": 1e-7, "decomposition": "serial", "scene_toml": ""})
    back, _ = read_snapshot(path)
    assert np.array_equal(back["interface_pairs"], out["interface_pairs"])
    assert "interface_pairs" in exports.names()  # output only: what a resumed run does not read back as state


def test_a_name_no_enabled_effect_exports_is_refused():
    sim = pressed_blocks(False)
    assert exports.arrays(sim.pl, sim.solver.last, sim.p.n_local) == {}
    with pytest.raises(KeyError, match="'interface_pairs': not exported by the enabled effects \\(needs "
                                       "effects.contact = true\\)"):
        exports.values("interface_pairs", sim.pl, sim.solver.last, sim.p.n_local)
    with pytest.raises(KeyError, match="'nothing_such'.*allowed: .*interface_pairs"):
        exports.values("nothing_such", sim.pl, sim.solver.last, sim.p.n_local)


def test_a_derived_export_is_computed_from_the_evaluation():
    spec = FieldSpec("toy_speed2", "scalar", "float64", "m^2/s^2", "|v|^2 of the evaluation")
    toy = Effect("toy_export", "exports a derived quantity",
                 exports=(Export(spec, derive=lambda arrays, n: np.einsum("ij,ij->i", arrays["v"][:n],
                                                                          arrays["v"][:n])),))
    assert spec in toy.field_specs
    v = np.arange(12.0).reshape(4, 3)
    ev = SimpleNamespace(arrays={"v": v})
    pl = SimpleNamespace(effect_options=lambda: [(toy, ())])
    with effects.registered(toy):
        got = exports.values("toy_speed2", pl, ev, 3)  # 3 owned rows of 4
        assert FIELDS["toy_speed2"].unit == "m^2/s^2"
    assert np.array_equal(got, (v[:3] ** 2).sum(axis=1))


def test_an_export_is_one_thing_and_one_name_has_one_effect():
    spec = FieldSpec("toy_q", "scalar", "float64", "1", "toy")
    with pytest.raises(ValueError, match="either the stage array it is .* not both"):
        Export(spec, array="contact_pairs", derive=lambda a, n: a)
    with pytest.raises(ValueError, match="not neither"):
        Export(spec)
    with pytest.raises(ValueError, match="export 'toy_q' is stage array 'contact_pairs', not one of its own"):
        Effect("toy_q", "exports another effect's stage array", exports=(Export(spec, array="contact_pairs"),))
    twin = Effect("toy_twin", "exports the contact effect's name", stage_arrays={"toy_n": "scalar"},
                  exports=(Export(FieldSpec("interface_pairs", "scalar", "float64", "1", "the same"), array="toy_n"),))
    with effects.registered(twin):
        with pytest.raises(ValueError, match="exported name 'interface_pairs': declared by effects 'contact' and "
                                             "'toy_twin'"):
            exports.declared()
