"""Sirono state machine (seed eq. 7, docs/PHYSICS.md: the Sirono model) on single particles: docs/PHYSICS.md check 1, commit_all."""
import math

import numpy as np
import pytest

from mpisph.materials import material_table, resolve_material
from mpisph.physics.sirono import commit_all, commit_particle, initial_state, stage_pressure
from mpisph.physics.strength import bulk_modulus, compressive_strength, tensile_strength

RHO_S = 2000.0
STEP = 0.01  # kg/m^3 per step: 5e-6 in phi, ~1/4 of the compressive elastic band at phi 0.15 (strain 1.2e-4)


def dust_row():
    return material_table([resolve_material("dust", {"eos": "sirono"})])[0]


def drive(state, rhos, row):
    """Commit each density of `rhos` in turn; returns the final state and per-step (rho, p, regime, state)."""
    out = []
    for rho in rhos:
        p, *new, regime = commit_particle(rho, *state, row)
        state = tuple(new)
        out.append((rho, p, regime, state))
    return state, out


def ramp(a, b, step=STEP):
    n = int(math.ceil(abs(b - a) / step))
    r = np.linspace(a, b, n + 1)[1:]
    r[-1] = b  # exact end point
    return r


def start(rho):
    return rho, bulk_modulus(rho, dust_row()), rho, rho


def onset(rho0p, k, row, strength, lo, hi):
    """Density where the elastic line K (rho/rho0' - 1) meets strength(phi), by bisection."""
    f = lambda r: k * (r / rho0p - 1.0) - strength(r / RHO_S, row)
    flo = f(lo)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if (f(mid) > 0) == (flo > 0):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def check_flow_steps(steps, row, regime, strength):
    for rho, p, reg, (rho0p, k, rho_cp, rho_cm) in steps:
        assert reg == regime
        phi = rho / RHO_S
        assert p == strength(phi, row)
        assert k == bulk_modulus(rho, row)
        assert rho0p == pytest.approx(rho / (1.0 + p / k), rel=1e-15)
        # the committed state reproduces p on the new elastic line (rounding of rho/rho0' - 1 ~ 1e-4: 1e-10 rel)
        assert stage_pressure(rho, rho0p, k, row) == pytest.approx(p, rel=1e-10)


def check_elastic_steps(steps, row, rho0p, k):
    for rho, p, reg, state in steps:
        assert reg == 0
        assert state[0] == rho0p and state[1] == k
        assert p == k * (rho / rho0p - 1.0)
        assert stage_pressure(rho, rho0p, k, row) == p


def test_compression_load_unload_reload():
    row = dust_row()
    rho_init = 0.15 * RHO_S
    state0 = start(rho_init)
    # load from phi 0.15 to 0.17
    state, load = drive(state0, ramp(rho_init, 340.0), row)
    i_y = next(i for i, s in enumerate(load) if s[2] != 0)
    rho_y = onset(rho_init, 3.0e5, row, compressive_strength, rho_init, 301.0)
    assert rho_y == pytest.approx(rho_init * (1 + 37.12 / 3.0e5), rel=1e-6)  # band Sigma/K = 1.2e-4
    assert load[i_y - 1][0] < rho_y <= load[i_y][0]
    check_elastic_steps(load[:i_y], row, rho_init, 3.0e5)
    check_flow_steps(load[i_y:], row, 1, compressive_strength)
    rho0p, k, rho_cp, rho_cm = state
    assert rho_cp == 340.0 and rho_cm == rho_init
    phi_perm = rho0p / RHO_S
    assert phi_perm == pytest.approx(340.0 / (1 + compressive_strength(0.17, row) / bulk_modulus(340.0, row)) / RHO_S,
                                     rel=1e-15)
    assert 0.15 < phi_perm < 0.17
    # unload exactly to rho0': p = 0 there; then a little further into (sub-|T|) tension
    state_u, unload = drive(state, ramp(340.0, rho0p, STEP / 7), row)
    assert unload[-1][0] == rho0p and unload[-1][1] == 0.0
    assert all(s[1] > 0 for s in unload[:-1])
    rho_low = rho0p - 0.3  # tensile onset at strain T/K = -2.1e-3, i.e. 0.7 kg/m^3 below rho0'
    state_u, tension = drive(state_u, ramp(rho0p, rho_low), row)
    check_elastic_steps(unload + tension, row, rho0p, k)
    assert tensile_strength(rho_low / RHO_S, row) < tension[-1][1] < 0
    # reload along the same elastic line back onto Sigma at the last plastic density (340)
    state_r, reload = drive(state_u, ramp(rho_low, 345.0), row)
    i_r = next(i for i, s in enumerate(reload) if s[2] != 0)
    assert 340.0 - 1e-9 <= reload[i_r][0] <= 340.0 + STEP
    check_elastic_steps(reload[:i_r], row, rho0p, k)
    check_flow_steps(reload[i_r:], row, 1, compressive_strength)
    assert state_r[2] == 345.0 and state_r[0] > rho0p


def test_tension_load_unload_reload():
    row = dust_row()
    rho_init = 0.15 * RHO_S
    state, load = drive(start(rho_init), ramp(rho_init, 280.0), row)
    i_y = next(i for i, s in enumerate(load) if s[2] != 0)
    rho_y = onset(rho_init, 3.0e5, row, tensile_strength, 298.0, rho_init)
    assert rho_y == pytest.approx(rho_init * (1 - 1050.0 / 3.0e5), abs=1e-3)  # band |T|/K = 3.5e-3
    assert load[i_y][0] <= rho_y < load[i_y - 1][0]
    check_elastic_steps(load[:i_y], row, rho_init, 3.0e5)
    check_flow_steps(load[i_y:], row, 2, tensile_strength)
    rho0p, k, rho_cp, rho_cm = state
    assert rho_cm == 280.0 and rho_cp == rho_init
    assert 280.0 / RHO_S < rho0p / RHO_S < 0.15  # permanent dilation
    # unload (compress) exactly to rho0': p = 0, then slightly beyond (below the Sigma band 9e-5 in strain)
    state_u, unload = drive(state, ramp(280.0, rho0p, STEP / 7), row)
    assert unload[-1][0] == rho0p and unload[-1][1] == 0.0
    assert all(s[1] < 0 for s in unload[:-1])
    rho_high = rho0p + 0.01
    state_u, comp = drive(state_u, ramp(rho0p, rho_high, STEP / 7), row)
    check_elastic_steps(unload + comp, row, rho0p, k)
    assert 0 < comp[-1][1] < compressive_strength(rho_high / RHO_S, row)
    # reload in tension back onto T at the last plastic density (280)
    state_r, reload = drive(state_u, ramp(rho_high, 275.0), row)
    i_r = next(i for i, s in enumerate(reload) if s[2] != 0)
    assert 280.0 - STEP <= reload[i_r][0] <= 280.0 + 1e-9
    check_elastic_steps(reload[:i_r], row, rho0p, k)
    check_flow_steps(reload[i_r:], row, 2, tensile_strength)
    assert state_r[3] == 275.0


def test_stage_pressure_is_the_clipped_trial_pressure():
    row = dust_row()
    rho0p, k = 300.0, 3.0e5
    for rho in (298.0, 299.0, 299.9, 300.0, 300.01, 300.1, 310.0):
        phi = rho / RHO_S
        trial = k * (rho / rho0p - 1.0)
        expect = min(max(trial, tensile_strength(phi, row)), compressive_strength(phi, row))
        assert stage_pressure(rho, rho0p, k, row) == expect
    assert stage_pressure(310.0, rho0p, k, row) == compressive_strength(0.155, row)  # clipped at Sigma
    assert stage_pressure(299.0, rho0p, k, row) == k * (299.0 / rho0p - 1.0)  # elastic, -1000 Pa > T
    assert stage_pressure(298.0, rho0p, k, row) == tensile_strength(0.149, row)  # clipped at T
    # a stage evaluation past Sigma leaves the committed path untouched: the next commit still sees rho0' = 300
    assert commit_particle(300.01, rho0p, k, 300.0, 300.0, row)[1:5] == (rho0p, k, 300.0, 300.0)


def test_at_phi2_no_compaction_but_tension_flows():
    row = dust_row()
    rho = 0.6 * RHO_S
    k = bulk_modulus(rho, row)
    p, rho0p, k_new, rho_cp, rho_cm, regime = commit_particle(rho, rho / 1.01, k, rho, rho, row)
    assert regime == 0 and rho0p == rho / 1.01 and k_new == k
    assert p == pytest.approx(0.01 * k, rel=1e-12)  # 0.77 MPa, elastic, far above any finite Sigma nearby
    assert stage_pressure(rho, rho / 1.01, k, row) == p
    # Sigma = +inf only; tensile strength stays finite at phi >= phi2
    p, rho0p, _, _, rho_cm, regime = commit_particle(rho, rho * 1.01, k, rho, rho, row)
    assert regime == 2 and p == tensile_strength(0.6, row) and rho_cm == rho


def two_material_table():
    return material_table([resolve_material("dust", {"eos": "sirono"}),
                           resolve_material("glass", {"eos": "murnaghan"})])


def test_initial_state():
    table = two_material_table()
    mat = np.array([0, 0, 1], dtype=np.int32)
    rho = np.array([300.0, 460.0, 2540.0])
    rho0p, k, rho_cp, rho_cm = initial_state(3, mat, rho, table)
    assert np.array_equal(rho0p, rho) and np.array_equal(rho_cp, rho) and np.array_equal(rho_cm, rho)
    assert k[0] == 3.0e5 and k[1] == pytest.approx(3.0e5 * (460.0 / 300.0) ** 4, rel=1e-14) and k[2] == 5.0e9


def test_commit_all_counts_floor_and_skips_other_materials():
    table = two_material_table()
    row = table[0]
    # elastic, compressive flow, tensile flow, below the density floor (-> 20 kg/m^3, tensile), at phi2, glass
    mat = np.array([0, 0, 0, 0, 0, 1, 0], dtype=np.int32)
    rho = np.array([300.01, 305.0, 295.0, 10.0, 1200.0, 2600.0, 310.0])
    rho0p = np.array([300.0, 300.0, 300.0, 300.0, 1200.0, 2540.0, 300.0])
    k = np.array([3.0e5, 3.0e5, 3.0e5, 3.0e5, bulk_modulus(1200.0, row), 5.0e9, 3.0e5])
    rho_cp, rho_cm = rho0p.copy(), rho0p.copy()
    n = 6  # the last particle is a ghost: not committed
    expect = [commit_particle(max(rho[i], 20.0), rho0p[i], k[i], rho_cp[i], rho_cm[i], row) for i in range(5)]
    before = [a.copy() for a in (rho, rho0p, k, rho_cp, rho_cm)]
    counts = np.array([10, 20, 30, 40], dtype=np.int64)
    commit_all(n, mat, rho, rho0p, k, rho_cp, rho_cm, table, counts)
    assert counts.tolist() == [10 + 1, 20 + 2, 30 + 1, 40 + 1]
    assert rho[3] == 0.01 * RHO_S
    assert [e[5] for e in expect] == [0, 1, 2, 2, 0]
    for i in range(5):
        assert (rho0p[i], k[i], rho_cp[i], rho_cm[i]) == expect[i][1:5]
    for i in (5, 6):  # glass and ghost untouched
        for a, b in zip((rho, rho0p, k, rho_cp, rho_cm), before):
            assert a[i] == b[i]
