"""Contact with a rigid wall (mpisph.solver.walls): a non-adhesive target pushes and never pulls; Coulomb friction
takes mu_f times the normal impulse from the sliding momentum, without the contact effect (the wall's own sinks say
how hard it pushes) and with it (the push of its image pairs, `mpisph.solver.power_meter.wall_pushed`)."""
import numpy as np
import pytest
from solver_helpers import elastic, make_sim, momentum, sliding_block_scene

DX = 1.0e-3  # m
G = 9.81  # m/s^2


def block_on_wall(adhesion: bool, friction: float = 0.0, gravity: bool = False, vx: float = 0.0,
                  contact: bool = False):
    """A 2D elastic block 12 x 4 DX whose bottom layer sits 0.6 DX above the wall y = 0 (inside the mirrors'
    reach, 1.3 DX): it touches the wall from the start."""
    block = {"name": "block", "shape": "rectangle", "material": "el", "spacing": DX, "size": [12 * DX, 4 * DX],
             "center": [0.0, 2.6 * DX], "velocity": [vx, 0.0]}
    wall = {"axis": "y", "position": 0.0, "adhesion": adhesion, "friction": friction}
    return make_sim(2, [block], walls=[wall], effects={"gravity": gravity, "contact": contact})


@pytest.mark.parametrize("adhesion", [False, True])
def test_wall_never_pulls_a_block_in_tension(adhesion):
    sim = block_on_wall(adhesion)
    assert abs(sim.p.x[:, 1].min() - 0.6 * DX) < 1e-12
    sim.p.rho[:] *= 0.998  # uniform tension: p = K0 (rho/rho0 - 1) = -2 kPa
    scale = np.sum(sim.p.m) * 1e-3  # momentum of the block at 1 mm/s
    py = [momentum(sim.p)[1]]
    while sim.step < 150:
        sim.advance()
        py.append(momentum(sim.p)[1])
    py = np.array(py)
    if adhesion:
        # the mirror image carries the block's tension: the wall holds the bottom layer and pulls the block
        assert py.min() < -1e-2 * scale
    else:
        # internal forces cancel pair by pair, so the body's momentum changes only by the wall's force; a wall
        # that never pulls leaves it non-decreasing along the normal, step after step (roundoff: 1e-12 of scale)
        assert np.all(np.diff(py) >= -1e-12 * scale)
        assert py[-1] >= 0.0


@pytest.mark.slow
@pytest.mark.parametrize("friction", [0.0, 0.4])
@pytest.mark.parametrize("contact", [False, True])
def test_coulomb_friction_takes_mu_times_the_normal_impulse(friction, contact):
    vx = 0.05  # m/s: still sliding at the end (mu_f g t = 8e-3 m/s after 2 ms)
    sim = block_on_wall(False, friction, gravity=True, vx=vx, contact=contact)
    sim.p.x[:, 1] += 0.35 * DX  # start 0.95 DX above the wall: it settles onto the wall under gravity
    p0 = momentum(sim.p)
    mass = np.sum(sim.p.m)
    while sim.t < 2.0e-3:
        sim.advance()
    p1 = momentum(sim.p)
    assert sim.p.v[:, 0].min() > 0.0  # every particle still slides: the friction cap never acted
    # momentum balance along the normal: the wall's normal impulse is dp_y + M g t
    normal_impulse = (p1[1] - p0[1]) + mass * G * sim.t
    assert normal_impulse > 0.5 * mass * G * sim.t  # the block rests on the wall for most of the run
    # Coulomb: while sliding, the tangential impulse is -mu_f times the normal impulse. The frictionless mirror
    # wall adds no net tangential force between two particles in contact (their mirror terms cancel in pairs),
    # so the identity holds to the few particles whose contact the non-adhesive test switches on and off
    dpx = p1[0] - p0[0]
    assert abs(dpx + friction * normal_impulse) < 1e-3 * mass * G * sim.t


def sliding_welded_block(weld_pressure: float, cohesion: float, t_end: float = 0.02):
    """The ledger's sliding block (`solver_helpers.sliding_block_scene`) with a welded contact's tangential hold:
    (t, centre-of-mass v_x, the simulation, its energy ledger)."""
    from mpisph.diagnostics.energy_ledger import EnergyLedger
    from mpisph.scene import reader as scene_mod
    from mpisph.solver.simulation import Simulation
    sim = Simulation(scene_mod.resolve(sliding_block_scene({"cohesion": cohesion}, weld_pressure)))
    ledger = EnergyLedger(sim)
    t, v = [], []
    while sim.t < t_end:
        sim.advance()
        ledger.update(sim)
        t.append(sim.t)
        v.append(np.sum(sim.p.m * sim.p.v[:, 0]) / np.sum(sim.p.m))
    return np.array(t), np.array(v), sim, ledger


def test_welded_first_layer_is_held_by_the_cohesion_and_the_rest_is_not():
    """A wall's cohesion c holds a welded particle within its own thickness l of the plane with the traction c on
    its area: the block's first layer (17 of its 85 particles, l = 0.5 mm: 8.5 mm of contact) welds under its own
    weight (~20 Pa at the bottom, weld pressure 5 Pa), so the block decelerates at c L / M while it slides, and the
    hold's energy is the ledger's friction entry. A block that never welds (weld pressure 1 kPa) slides on
    unheld."""
    c = 0.2  # Pa
    t, v, sim, ledger = sliding_welded_block(5.0, c)
    p = sim.p
    thick = np.sqrt(p.m / p.rho)
    held = (p.p_peak >= 5.0) & (p.x[:, 1] < thick)
    assert held.sum() == 17  # the first layer, all of it: 17 x 0.5 mm = 8.5 mm of contact
    after = t > 5e-3  # once it has landed and welded
    slope = np.polyfit(t[after], v[after], 1)[0]
    assert slope == pytest.approx(-c * np.sum(thick[held]) / np.sum(p.m), rel=0.01)
    r = ledger.result(sim)
    assert r["dissipated_friction_J"] > 0.0
    assert abs(r["residual_fraction"]) < 1e-4
    t, v, sim, _ = sliding_welded_block(1e3, c)
    assert sim.p.p_peak.max() < 1e3
    assert v[-1] == pytest.approx(0.5, abs=1e-6)
