"""Strong impact: compaction towards phi2 (issue 7, cases 1 and 6), 2D, calibrated Sigma curve (phi2 = 0.58).

A dust disc (R = 0.5 mm, phi0 = 0.15, 305 particles) hits a rigid mirror wall at 25 m/s (Mach 0.65 against
c_P = 38.7 m/s of the uncompacted dust), with Monaghan-Gingold viscosity alpha = 1 on all dust (a shock: without it
the same run gains 90 % kinetic energy and particles pass through the wall, see docs/stability.md).
One run of 500 steps (the contact layer reaches phi2 by step ~70, the disc has lost > 90 % of its kinetic energy by
step 400) is shared by the tests of this module.
"""
import numpy as np
import pytest
from stability_helpers import DX, RHO_S, all_finite, dust_sim, kinetic

from mpisph.scene import reader as scene_mod
from mpisph.app.run import run_scene
from mpisph.solver.timestep import StepCollapse

R = 0.5e-3  # m
V0 = 25.0  # m/s
STEPS = 500
PHI0, PHI2 = 0.15, 0.58
COURANT = 0.3


def raw_scene(**numerics):
    return {"scene": {"name": "compaction", "dim": 2, "t_end": 1.0},
            "numerics": {"courant": COURANT, **numerics},
            "effects": {"solid_stress": True, "porosity": True, "plasticity": True, "tensorial_correction": True,
                        "viscosity": "all"},
            "materials": {"dust": {"eos": "sirono", "alpha": 1.0}},
            "bodies": [{"name": "agg", "shape": "circle", "material": "dust", "radius": R, "spacing": DX,
                        "center": [0.0, R + DX], "velocity": [0.0, -V0]}],
            "walls": [{"axis": "y", "position": 0.0, "side": "below"}]}


def courant_limit(p) -> float:
    """C min_i h_i / c_i with c = sqrt((K + 2 mu (1 - 1/d))/rho), mu = K/2, d = 2 (docs/PHYSICS.md: time step), from the state."""
    c = np.sqrt((p.K + 2.0 * 0.5 * p.K * 0.5) / p.rho)
    return float(COURANT * np.min(p.h / c))


@pytest.fixture(scope="module")
def impact():
    from mpisph.solver.simulation import Simulation
    sim = Simulation(scene_mod.resolve(raw_scene()))
    h = sim.p.h[0]
    e0 = kinetic(sim.p)
    rec = {"ek": [], "phi_all": [], "phi_bulk": [], "phi_perm": [], "strain": [], "dt": [], "limit": [courant_limit(sim.p)],
           "finite": True, "h": h, "e0": e0}
    while sim.step < STEPS:
        sim.advance()
        q = sim.p
        phi = q.rho / RHO_S
        rec["ek"].append(kinetic(q) / e0)
        rec["phi_all"].append(phi.max())
        rec["phi_bulk"].append(phi[q.x[:, 1] > 2.0 * h].max())  # beyond the kernel support of the wall
        rec["phi_perm"].append(q.rho0p.max() / RHO_S)
        rec["strain"].append(float(np.max(q.rho / q.rho0p - 1.0)))  # elastic volumetric strain, largest
        rec["dt"].append(sim.dt)
        rec["limit"].append(courant_limit(q))
        rec["finite"] &= all_finite(q)
    rec = {k: np.asarray(v) if isinstance(v, list) else v for k, v in rec.items()}
    rec["ymin"] = float(sim.p.x[:, 1].min())
    rec["phi_mean"] = float(np.average(sim.p.rho / RHO_S, weights=sim.p.m))
    return rec


@pytest.mark.slow
def test_compaction_stays_finite_dissipative_and_compacts(impact):
    assert impact["finite"]
    # no external work (static frictionless wall, no gravity) and every non-elastic term dissipates (viscosity,
    # plastic flow); kinetic <= kinetic + elastic energy = E0 up to the time discretisation, <= 2 % in
    # tests/solver/test_collision_conservation.py. Measured: max 1.0 (falls from the first step), 0.059 at the end.
    assert impact["ek"].max() <= 1.02
    assert impact["ek"][-1] < 0.2  # the impact is stopped: the kinetic energy went into compaction
    # the dust compacts: contact layer at phi2, mass-averaged phi doubled (measured 0.606 and 0.41 after 500 steps)
    assert impact["phi_all"].max() > 0.5 and impact["phi_mean"] > 2 * PHI0
    # nothing passes the wall (measured lowest particle 4e-7 m above it: the contact layer is squeezed flat)
    assert impact["ymin"] > 0.0


def test_plastic_compaction_stops_at_phi2(impact):
    # Sigma = +inf at phi >= phi2: the permanent filling factor rho0'/rho_s (seed eq. 7, docs/PHYSICS.md: the Sirono model) never
    # passes phi2 (measured max 0.5703)
    assert impact["phi_perm"].max() < PHI2
    # away from the wall (beyond 2h of it) the filling factor stays below phi2 (measured max 0.52)
    assert impact["phi_bulk"].max() < PHI2


def test_beyond_phi2_the_contact_layer_is_only_elastically_compressed(impact):
    """Decided (docs/stability.md, case 1 at the wall): the model lets the contact layer pass phi2 elastically and
    only elastically. Sigma = +inf from phi2 on (eq. 10) stops the permanent compaction there (rho0'/rho_s <
    phi2, test above), and what the contact pressure adds is the elastic strain of compacted dust, rho/rho0' - 1
    = p/K(rho0') (eq. 7): a compacted aggregate's grains still deform. Measured: phi 0.606 at rho0'/rho_s 0.570,
    an elastic strain of 6.3 % (p ~ 4 MPa ~ rho c v of the compacted layer on K = 6.4e7 Pa). The bound: phi <=
    phi2 (1 + the largest elastic strain), and that strain below 10 %, where the elastic (small-strain) branch of
    eq. 7 still holds; a run whose layer passed phi2 by plastic flow, or by a strain of order one, fails."""
    assert impact["phi_all"].max() > PHI2  # the layer does pass phi2 (else this test says nothing)
    assert impact["phi_all"].max() <= PHI2 * (1.0 + impact["strain"].max()) + 1e-12
    assert impact["strain"].max() < 0.10


def test_time_step_follows_the_stiffening_dust(impact):
    dt, limit = impact["dt"], impact["limit"]
    # every step is within the Courant limit of the state it starts from (K(rho) ~ rho^4, seed eq. 15)
    assert np.all(dt <= limit[:-1] * (1 + 1e-12))
    # c ~ sqrt(K/rho) ~ rho^1.5: from phi 0.15 to 0.55 the limit falls by (0.55/0.15)^1.5 = 7; the step follows
    # it (measured min dt = 6.7e-8 s against an initial Courant limit 5.0e-7 s: a factor 7.5)
    assert dt.min() < limit[0] / 5
    # once the contact layer is compacted the sound speed is what limits: dt equals the current Courant limit
    compacted = impact["phi_all"][:-1] > 0.5
    assert compacted.sum() > 100
    assert np.allclose(dt[1:][compacted], limit[1:-1][compacted], rtol=1e-12, atol=0.0)


def test_step_collapse_during_compaction_stops_the_run(tmp_path):
    # dt_min between the initial step (1.3e-7 s, halo-skin limited) and the compacted one (6.7e-8 s): the run must
    # stop mid-way with one line naming the limit, instead of running on (step 0 is covered by tests/test_failures.py)
    sc = scene_mod.resolve(raw_scene(dt_min=1.0e-7))
    with pytest.raises(StepCollapse) as err:
        run_scene(sc, tmp_path, quiet=True)
    msg = str(err.value)
    assert "\n" not in msg and "numerics.dt_min" in msg and "sound speed" in msg and "particle gid" in msg
    step = int(msg.split(":")[0].split()[1])
    assert 0 < step < STEPS
    assert list(tmp_path.glob(f"failed_step_{step}_rank_0.npz"))  # what the rank had is kept
