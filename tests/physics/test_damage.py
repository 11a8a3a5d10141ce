"""Tensile damage (docs/PHYSICS.md: tensile damage) on single particles: linear softening over eps_f, the energy
|T| eps_f / 2 = G_f / w per volume, the snap-back guard, and the strength factor in the Sirono branch and von Mises."""
import math

import numpy as np
import pytest

from mpisph.materials import material_table, resolve_material
from mpisph.physics import damage
from mpisph.physics.plasticity import limit_all_damaged
from mpisph.physics.sirono import commit_all_damaged, stage_pressure, stage_pressure_f
from mpisph.physics.strength import damaged_shear_strength, shear_strength, tensile_strength

G_F = 0.05  # J/m^2
H = 1.0e-4  # m, the particle's smoothing length; band width w = H (band_width 1)


def flat_row():
    """Dust with a constant T (T_b = 0: |T| = 10^2.8 Pa) and a constant K (the floor at K0): the softening line is
    then exact in eps_t."""
    m = resolve_material("dust", {"eos": "sirono", "T_b": 0.0, "K_floor": 3.0e5, "fracture_energy": G_F,
                                  "shear_model": "tensile"})
    return material_table([m])[0]


def pull(row, eps_total, n_steps, margin=1.0):
    """Expand one particle (isotropically: no deviator) in n_steps equal strain steps; per step the committed
    (eps_t, p, D, work). eps_t = ln(rho0'_first flow / rho0')."""
    rho_i = 300.0
    one = lambda v: np.array([v])  # noqa: E731
    rho, rho0p, K, rcp, rcm = one(rho_i), one(rho_i), one(3.0e5), one(rho_i), one(rho_i)
    dmg, work, mat, h, f = one(0.0), one(0.0), np.zeros(1, dtype=np.int64), one(H), one(1.0)
    table = row[None, :].copy()
    counts, dcounts = np.zeros(4, dtype=np.int64), np.zeros(3, dtype=np.int64)
    out = []
    ref = None
    for k in range(1, n_steps + 1):
        rho[0] = rho_i * math.exp(-eps_total * k / n_steps)
        commit_all_damaged(1, mat, rho, rho0p, K, rcp, rcm, f, work, table, counts)
        damage.update_all(1, mat, h, rho, K, dmg, work, f, table, 1.0, margin, dcounts)
        assert f[0] == 1.0 - dmg[0]
        if counts[1] and ref is None:
            ref = rho0p[0] * (1.0 + 0.0)  # first tensile flow: eps_t counted from here (one step's strain late)
        p = stage_pressure_f(rho[0], rho0p[0], K[0], row, 1.0 - dmg[0])
        eps_t = math.log(ref / rho0p[0]) if ref is not None else 0.0
        out.append((eps_t, p, dmg[0], work[0]))
    return np.array(out), dcounts


def test_one_particle_softens_linearly_to_zero_and_dissipates_t_eps_f_over_two():
    row = flat_row()
    t_abs = -tensile_strength(0.15, row)
    eps_f = damage.fracture_strain(G_F, t_abs, H)
    assert eps_f == pytest.approx(2 * G_F / (t_abs * H))
    res, counts = pull(row, 1.5 * eps_f, 6000)
    eps_t, p, d, work = res.T
    soft = (d > 0) & (d < 1)
    assert soft.sum() > 3000
    # p = T (1 - eps_t / eps_f) on the softening branch: a straight line through (0, T) and (eps_f, 0)
    line = -t_abs * (1.0 - eps_t[soft] / eps_f)
    assert np.max(np.abs(p[soft] - line)) < 2e-3 * t_abs
    # failed past eps_f: no tension left, the dissipated work is |T| eps_f / 2 = G_f / w
    assert d[-1] == 1.0 and p[-1] == 0.0 and counts[damage.FAILED] == 1
    assert eps_t[np.argmax(d >= 1.0)] == pytest.approx(eps_f, rel=2e-3)
    assert work[-1] == pytest.approx(t_abs * eps_f / 2, rel=2e-3)
    assert work[-1] == pytest.approx(G_F / H, rel=2e-3)
    assert counts[damage.GUARDED] == 0  # eps_f = 0.32 >> |T| / K = 2e-3: no snap-back


def test_snap_back_guard_raises_the_band_energy_and_is_counted():
    row = flat_row()
    t_abs, k = -tensile_strength(0.15, row), 3.0e5
    g_small = 1e-4 * t_abs * t_abs / (2 * k) * H  # a G_f with eps_f = 1e-4 eps_0
    g, guarded = damage.band_energy(g_small, H, t_abs, k, 2.0)
    assert guarded and g == pytest.approx(2.0 * t_abs ** 2 / (2 * k))
    assert 2 * g / t_abs == pytest.approx(2.0 * t_abs / k)  # eps_f = margin x the elastic strain at the peak
    g2, guarded2 = damage.band_energy(G_F, H, t_abs, k, 2.0)
    assert not guarded2 and g2 == G_F / H
    row2 = row.copy()
    from mpisph.materials import FRACTURE_ENERGY
    row2[FRACTURE_ENERGY] = g_small
    res, counts = pull(row2, 0.02, 2000, margin=2.0)
    assert counts[damage.GUARDED] == 1 and counts[damage.FAILED] == 1
    assert res[-1, 3] == pytest.approx(g, rel=5e-3)  # it dissipates the guard's g, more than G_f / w


def test_damage_of_work_is_monotone_from_zero_to_one():
    g = 3.0
    w = np.linspace(0.0, 4.0, 41)
    d = np.array([damage.damage_of_work(x, g) for x in w])
    assert d[0] == 0.0 and np.all(np.diff(d) >= 0) and np.all(d[w >= g] == 1.0)
    assert damage.damage_of_work(0.75 * g, g) == pytest.approx(0.5)  # omega = g (1 - f^2)


def test_strength_factor_reaches_the_tensile_branch_and_von_mises_not_compression():
    row = material_table([resolve_material("dust", {"eos": "sirono", "fracture_energy": G_F})])[0]
    rho0p, K = 300.0, 3.0e5
    t = tensile_strength(0.149, row)
    assert stage_pressure_f(298.0, rho0p, K, row, 1.0) == stage_pressure(298.0, rho0p, K, row) == t
    assert stage_pressure_f(298.0, rho0p, K, row, 0.25) == 0.25 * t
    assert stage_pressure_f(298.0, rho0p, K, row, 0.0) == 0.0
    assert stage_pressure_f(310.0, rho0p, K, row, 0.0) == stage_pressure(310.0, rho0p, K, row) > 0  # compression
    y = shear_strength(0.15, row)
    assert damaged_shear_strength(0.15, row, 1.0) == y and damaged_shear_strength(0.15, row, 0.5) == 0.5 * y
    none = material_table([resolve_material("g", {"eos": "linear"})])[0]
    assert damaged_shear_strength(0.15, none, 0.0) == math.inf  # no strength model: nothing to soften


def test_von_mises_with_damage_counts_the_removed_deviatoric_work_in_tension_only():
    row = material_table([resolve_material("dust", {"eos": "sirono", "fracture_energy": G_F})])[0]
    table = row[None, :].copy()
    y = shear_strength(0.15, row)
    S = np.zeros((2, 3, 3))
    for i in range(2):
        S[i] = np.diag([-1.0, -1.0, 2.0]) * y  # sqrt(3 J2) = 3 y
    rho = np.array([299.0, 301.0])  # p < 0 (tension) and p > 0
    rho0p, K = np.array([300.0, 300.0]), np.array([3.0e5, 3.0e5])
    dmg, work = np.array([0.5, 0.5]), np.zeros(2)
    before = 0.5 * np.sum(S * S, axis=(1, 2))
    n = limit_all_damaged(2, np.zeros(2, dtype=np.int64), rho, rho0p, K, S, dmg, work, table, 3)
    assert n == 2
    j2 = 0.5 * np.sum(S * S, axis=(1, 2))
    y1 = shear_strength(301.0 / 2000.0, row)
    assert np.sqrt(3 * j2[1]) == pytest.approx(3 * y * (0.5 * y1) ** 2 / (3 * y) ** 2, rel=1e-12)  # BA onto Y/2
    mu = 0.5 * 3.0e5
    assert work[0] == pytest.approx((2 * before[0] - 2 * j2[0]) / (4 * mu), rel=1e-12) and work[1] == 0.0


def pull_opening(row, eps_total, n_steps, dim=2, lateral=0.0):
    """Stretch one particle in uniaxial strain along the last axis (the elastic trial S += 2 mu de (n n - I/d),
    rho *= exp(-de)), committed with the principal (Rankine) criterion; `lateral` adds a constant lateral deviator
    (Pa) at the start. Per step (opening strain eps_c = sum of the returned de, sigma_1, D, work)."""
    from mpisph.physics.strength import shear_modulus
    one = lambda v: np.array([v])  # noqa: E731
    rho, rho0p, K, rcp, rcm = one(300.0), one(300.0), one(3.0e5), one(300.0), one(300.0)
    dmg, work, mat, h, f = one(0.0), one(0.0), np.zeros(1, dtype=np.int64), one(H), one(1.0)
    S = np.zeros((1, dim, dim))
    S[0, 0, 0], S[0, 1, 1] = lateral, -lateral
    table = row[None, :].copy()
    counts, dcounts = np.zeros(4, dtype=np.int64), np.zeros(3, dtype=np.int64)
    nz = np.zeros(dim)
    nz[-1] = 1.0
    de = eps_total / n_steps
    n_vec = np.zeros(3)
    out, eps_c = [], 0.0
    for _ in range(n_steps):
        mu = shear_modulus(K[0], row)
        rho[0] *= math.exp(-de)
        S[0] += 2.0 * mu * de * (np.outer(nz, nz) - np.eye(dim) / dim)
        p_tr = K[0] * (rho[0] / rho0p[0] - 1.0)
        s_tr = damage.largest_principal(p_tr, S, 0, dim, n_vec)
        damage.commit_all_principal(1, mat, rho, rho0p, K, rcp, rcm, S, f, work, table, dim, counts)
        p = K[0] * (rho[0] / rho0p[0] - 1.0)
        s1 = damage.largest_principal(p, S, 0, dim, n_vec)
        eps_c += (s_tr - s1) / (K[0] + 2.0 * mu * (1.0 - 1.0 / dim))
        damage.update_all(1, mat, h, rho, K, dmg, work, f, table, 1.0, 1.0, dcounts)
        out.append((eps_c, s1, dmg[0], work[0], n_vec[dim - 1] ** 2))
    return np.array(out), dcounts


@pytest.mark.parametrize("dim", [2, 3])
def test_principal_criterion_opens_normal_to_the_tension_softens_linearly_and_dissipates_g(dim):
    """Rankine: sigma_1 of -p I + S is capped at f |T|; the opening strain along the largest tension softens f
    linearly to zero at eps_f, and the particle dissipates exactly G_f / w when it fails."""
    row = flat_row()
    t_abs = -tensile_strength(0.15, row)
    eps_f = damage.fracture_strain(G_F, t_abs, H)
    res, counts = pull_opening(row, 1.5 * eps_f, 6000, dim)
    eps_c, s1, d, work, nzz = res.T
    d_before = np.concatenate([[0.0], d[:-1]])  # the damage the step's commit used
    assert np.all(s1 <= (1.0 - d_before) * t_abs * (1 + 1e-9) + 1e-9)  # never above the damaged strength
    soft = (d > 0) & (d < 1)
    assert soft.sum() > 3000 and np.all(nzz[soft] > 1.0 - 1e-9)  # opening along z, the tension's direction
    line = t_abs * (1.0 - eps_c[soft] / eps_f)
    assert np.max(np.abs(s1[soft] - line)) < 2e-3 * t_abs
    assert d[-1] == 1.0 and counts[damage.FAILED] == 1 and s1[-1] <= 1e-9 * t_abs
    assert work[-1] == pytest.approx(G_F / H, rel=2e-3)


def test_principal_return_caps_biaxial_tension_at_the_corner():
    """Equal tension in both directions (2D): the return repeats until neither principal value exceeds t."""
    S = np.zeros((1, 2, 2))
    k, mu, t = 3.0e5, 1.5e5, 500.0
    p, w = damage.principal_return(-2000.0, S, 0, k, mu, t, 2)
    n = np.zeros(3)
    s1 = damage.largest_principal(p, S, 0, 2, n)
    s2 = -p + np.trace(S[0]) - (s1 + p)
    assert s1 == pytest.approx(t, rel=1e-6) and s2 <= t * (1 + 1e-6)
    assert w > 0 and abs(np.trace(S[0])) < 1e-9  # S stays a deviator
    assert damage.principal_return(100.0, np.zeros((1, 2, 2)), 0, k, mu, t, 2) == (100.0, 0.0)  # compression


# ---- the interface bond (docs/PHYSICS.md: the interface bond) ------------------------------------------------
W_SEP = 2.0e-3  # J/m^2


def _bond_state(n=3):
    row = material_table([resolve_material("dust", {"eos": "sirono", "fracture_energy": G_F,
                                                    "work_of_separation": W_SEP})])[0]
    z = lambda: np.zeros(n)  # noqa: E731
    st = dict(mat=np.zeros(n, dtype=np.int64), h=np.full(n, H), rho=np.full(n, 300.0), K=np.full(n, 3.0e5),
              work=z(), mark=z(), band=z(), wall=z(), open=z(), bond=z(), bond_open=z(), bond_work=z(), damage=z(),
              strength=np.ones(n))
    return row[None, :].copy(), st


def _update_bonds(table, st, band=1.2, ratio=1.0, margin=2.0):
    counts = np.zeros(3, dtype=np.int64)
    damage.update_bonds(len(st["h"]), st["mat"], st["h"], st["rho"], st["K"], st["work"], st["mark"], st["band"],
                        st["wall"], st["open"], st["bond"], st["bond_open"], st["bond_work"], st["damage"],
                        st["strength"], table, band, ratio, margin, counts)
    return counts


def test_a_band_particle_takes_the_tensile_work_as_the_interface_and_fails_at_w_per_band():
    """Particle 0 is a band particle of another body, 1 faces a wall only (half the work), 2 is in no band: the
    work the commits added moves to the bond for 0 and 1 and stays the bulk's for 2; the bond fails when the band
    has taken W / w (W / 2w facing a wall)."""
    table, st = _bond_state()
    st["band"][0], st["wall"][1] = 2.0, 3.0
    w = 1.2 * H
    g = W_SEP / w
    st["work"][:] = 0.5 * g  # the step's commits added this much to each particle's damage work
    _update_bonds(table, st)
    assert st["work"][0] == 0.0 and st["work"][1] == 0.0 and st["work"][2] == 0.5 * g  # routed / kept
    assert st["bond_work"][0] == 0.5 * g and st["bond_work"][2] == 0.0
    assert st["bond"][0] == pytest.approx(damage.damage_of_work(0.5 * g, g))
    assert st["bond"][1] == 1.0  # the wall side holds W / 2: it has failed
    assert np.array_equal(st["mark"], st["work"])
    s0 = damage.bond_strength(-tensile_strength(0.15, table[0]), 3.0e5, W_SEP, w, 1.0, 2.0)
    assert st["strength"][0] == pytest.approx(s0 * (1.0 - st["bond"][0]), rel=1e-15)
    assert st["strength"][1] == 1.0  # open: the body beside it is intact again
    assert st["strength"][2] == 1.0 and st["bond"][2] == 0.0
    st["work"][0] += 0.6 * g
    counts = _update_bonds(table, st)
    assert st["bond"][0] == 1.0 and counts[damage.BOND_FAILED] == 1 and st["strength"][0] == 1.0


def test_a_particle_out_of_every_band_bonds_afresh_and_a_failed_partner_opens_its_pairs():
    table, st = _bond_state(2)
    st["band"][:] = 1.0
    st["work"][:] = 10.0 * W_SEP / (1.2 * H)
    _update_bonds(table, st)
    assert np.all(st["bond"] == 1.0)
    st["band"][:] = 0.0
    st["open"][1] = 1.0  # particle 1 still sees a failed partner across (it is on the other side now)
    _update_bonds(table, st)
    assert st["bond"][0] == 0.0 and st["bond_work"][0] == 0.0 and st["bond_open"][0] == 0.0
    assert st["bond_open"][1] == 1.0 and st["bond"][1] == 0.0


def test_the_band_strength_is_lowered_where_the_band_would_snap_back():
    """Bazant & Oh's strength reduction: the band dissipates W / w and is stable (eps_f >= margin x the elastic
    strain at its peak) because its peak s |T| is at most sqrt(2 K W / (margin w))."""
    t, k, w = 1000.0, 1.0e4, 1.0e-4
    assert damage.bond_strength(t, k, 1.0, w, 1.0, 2.0) == 1.0  # a tough interface: the material's strength
    s = damage.bond_strength(t, k, 1.0e-4, w, 1.0, 2.0)
    assert s == pytest.approx(math.sqrt(2 * k * 1.0e-4 / (2.0 * w)) / t) and s < 1.0
    eps_f = 2.0 * (1.0e-4 / w) / (s * t)  # linear softening from s |T| over the band's energy W / w
    assert eps_f >= 2.0 * s * t / k * (1.0 - 1e-12)
    assert damage.bond_strength(t, k, 1.0, w, 0.8, 2.0) == 0.8  # the interface_strength ratio caps it


def test_tensile_energy_tally_books_each_steps_work_at_its_volume_and_splits_the_interface_share():
    """The ledger's tally: a particle's dissipated energy is the sum over commits of V times the work added since
    the last one (not V_end times the total work), and the share the interface band took goes to the bond."""
    m, n = np.array([2e-9, 2e-9]), 2
    work, last = np.zeros(n), np.zeros(n)
    energy, bond_energy = np.zeros(n), np.zeros(n)
    for rho, dw in ((300.0, 10.0), (250.0, 30.0)):  # the particle expands as it opens
        before, mark = work + dw, last.copy()
        work = before.copy()
        work[1] = mark[1]  # particle 1 is an interface band's: update_bonds moved its step's work to the bond
        damage.tally_tensile_energy(n, m, np.full(n, rho), work, before, mark, last, energy, bond_energy, True)
    v1, v2 = 2e-9 / 300.0, 2e-9 / 250.0
    assert energy[0] == pytest.approx(10.0 * v1 + 30.0 * v2, rel=1e-15) and bond_energy[0] == 0.0
    assert energy[0] < 40.0 * v2  # V_end times the total overstates an opening particle's energy
    assert bond_energy[1] == pytest.approx(10.0 * v1 + 30.0 * v2, rel=1e-15) and energy[1] == 0.0
    assert np.array_equal(last, work)
