"""Tensile damage with a crack band (docs/PHYSICS.md: tensile damage): the damage D in [0, 1] of a particle from
the inelastic work it has done in tension, regularised so that a crack dissipates the fracture energy G_f (J/m^2).

The strength factor f = 1 - D multiplies the Sirono tensile strength (T_eff = f T(phi)) and the shear strength
(Y_eff = f Y(phi)); compression is untouched. A particle is one crack band of width w = b h (b the band-width
factor, h its smoothing length; Bazant & Oh 1983), so it must dissipate g = G_f / w (J/m^3) by the time it fails.
Linear softening in the tensile plastic volumetric strain eps_t,

    p = f T,  f = 1 - eps_t / eps_f,  eps_f = 2 G_f / (|T| w),   dissipating  |T| eps_f / 2 = G_f / w  per volume,

is written in the work omega = integral of -p d eps_t (+ the deviatoric work von Mises removes in tension): then
omega = g (1 - f^2), i.e.

    D = 1 - sqrt(max(0, 1 - omega / g)),

which is the linear softening above on a purely volumetric path and dissipates exactly g on any path (the shear
part of a crack opening counted too). D never decreases.

Snap-back guard: the softening branch of a particle is stable only if it is longer than its elastic branch,
eps_f >= eps_0 = |T| / K (K the stored bulk modulus: the tensile branch acts on p against the volumetric strain),
i.e. w <= 2 K G_f / T^2 (about 2 l_ch, l_ch = E G_f / T^2). Where the band is wider the rule is
eps_f >= m eps_0 (m the margin, >= 1): g >= m T^2 / (2 K). Such a particle dissipates more than G_f / w (its band
over-dissipates); each is counted once, when its damage starts.

Criterion (`[damage] criterion`): "mean" softens the Sirono tensile branch itself, p >= f T on the mean stress
(`sirono.commit_all_damaged`: volumetric tensile flow). "principal" (Rankine) limits the largest principal stress
of sigma = -p I + S to f |T| instead (`commit_all_principal`): the inelastic strain of a step is a uniaxial opening
de n n along the largest tension's direction n, so the band forms normal to it,

    de = (sigma_1 - f |T|) / (K + 2 mu (1 - 1/d)),   p += K de,   S -= 2 mu de (n n - I / d),

and the work it dissipates is f |T| de (J/m^3), the same softening law in the opening strain. The mean stress stays
within the Sirono branch (-p <= sigma_1 <= f |T|); compression (Sigma) is the Sirono model's.
"""
import math

from numba import njit

import numpy as np

from mpisph.materials import EOS, FRACTURE_ENERGY, RHO0, WORK_OF_SEPARATION
from mpisph.physics.artificial_stress import symmetric_eigen3
from mpisph.physics.sirono import SIRONO, TENSILE_FLOW, _count, _floor, commit_particle_f
from mpisph.physics.strength import bulk_modulus, compressive_strength, shear_modulus, tensile_strength

FAILED, GUARDED, BOND_FAILED = 0, 1, 2  # indices of the damage effect's counters


@njit(cache=True)
def fracture_strain(g_f, t_abs, w):
    """eps_f = 2 G_f / (|T| w): the tensile plastic volumetric strain at which a band of width w (m) has failed."""
    return 2.0 * g_f / (t_abs * w)


@njit(cache=True)
def band_energy(g_f, w, t_abs, k, margin):
    """(g, guarded): the energy density a particle dissipates until it fails (J/m^3), g = max(G_f / w,
    margin T^2 / (2 K)), and whether the snap-back guard set it (g > G_f / w)."""
    g = g_f / w
    g_min = margin * t_abs * t_abs / (2.0 * k)
    if g < g_min:
        return g_min, True
    return g, False


@njit(cache=True)
def damage_of_work(omega, g):
    """D = 1 - sqrt(max(0, 1 - omega/g)) in [0, 1]: linear softening expressed in the dissipated work omega."""
    x = 1.0 - omega / g
    if x <= 0.0:
        return 1.0
    return 1.0 - math.sqrt(x)


def young_modulus(k: float, mu: float) -> float:
    """E = 9 K mu / (3 K + mu) (Pa) of an isotropic solid."""
    return 9.0 * k * mu / (3.0 * k + mu)


def characteristic_length(e: float, g_f: float, t_abs: float) -> float:
    """Hillerborg's l_ch = E G_f / T^2 (m)."""
    return e * g_f / (t_abs * t_abs)


@njit(cache=True)
def update_all(n, mat, h, rho, K, damage, work, strength, table, band, margin, counts):
    """D of particles 0..n-1 of Sirono materials with a finite fracture energy from their work (in place):
    D = max(D, damage_of_work(work, g)), g from `band_energy` with w = band h, and the strength factor
    strength = min(strength, 1 - D) where D grew. counts[FAILED] += 1 when a particle reaches D = 1,
    counts[GUARDED] += 1 when a particle's damage starts with the guard's g."""
    for i in range(n):
        row = table[mat[i]]
        if row[EOS] != SIRONO or not math.isfinite(row[FRACTURE_ENERGY]):
            continue
        d_old = damage[i]
        if d_old >= 1.0 or work[i] <= 0.0:
            continue
        t_abs = -tensile_strength(rho[i] / row[RHO0], row)
        g, guarded = band_energy(row[FRACTURE_ENERGY], band * h[i], t_abs, K[i], margin)
        d = damage_of_work(work[i], g)
        if d > d_old:
            damage[i] = d
            strength[i] = min(strength[i], 1.0 - d)  # an interface bond's lower factor stays (`update_bonds`)
            if d_old == 0.0 and guarded:
                counts[GUARDED] += 1
            if d >= 1.0:
                counts[FAILED] += 1


@njit(cache=True)
def bond_strength(t_abs, k, w_sep, w, ratio, margin):
    """The peak strength factor s of an interface band (its strength s |T| in Pa, t_abs = |T|): s = min(ratio,
    sqrt(2 K W / (margin w)) / |T|). The second bound is Bazant & Oh's strength reduction for a band wider than
    its material allows: the band of width w (m) dissipates W / w (J/m^3) and stays stable (eps_f >= margin x the
    elastic strain at its peak) because its peak is lowered, not because its energy is raised."""
    return min(ratio, math.sqrt(2.0 * k * w_sep / (margin * w)) / t_abs)


@njit(cache=True)
def update_bonds(n, mat, h, rho, K, work, mark, band_pairs, wall_pairs, open_pairs, bond, bond_open, bond_work, damage,
                 strength, table, band, ratio, margin, counts):
    """The interface bond of particles 0..n-1 (docs/PHYSICS.md: the interface bond), before `update_all`.

    One side of each interface is its band: of two Sirono particles of different bodies the one of the lower body
    index, of a Sirono and another particle the Sirono one (band_pairs[i] > 0: such partners within its kernel
    support in the step's last evaluation), and a Sirono particle facing a wall's images (wall_pairs[i] > 0: the
    wall is the symmetry plane, the images the other body, so the particle holds half the interface's work). The
    tensile work a band particle's commits added since the last call (work[i] - mark[i], J/m^3) is the
    interface's while the bond holds (bond[i] < 1 and bond_open[i] = 0; once open the work is the body's, as any
    particle's): it moves to bond_work[i], and the bond damage is bond[i] = max(bond[i], damage_of_work(bond_work[i],
    W' / w)), w = band h, W' = W (W / 2 facing a wall only), W the material's work of separation. Its strength
    factor (the tensile branch's; von Mises keeps 1 - damage) is strength = min(1 - damage, s (1 - bond)), s from
    `bond_strength`, until its interface is open (bond = 1 or bond_open = 1); then 1 - damage again, since the
    gate holds no tension across an open interface. bond_open[i] = 1 where the particle had an interface partner
    whose bond has failed (open_pairs[i] > 0), band side or not: its interface pairs are open, also those that span
    the failed layer (up to 2h), without spreading further (a particle opened so has not failed). A particle out of
    every band is bonded afresh (bond = bond_work = 0, strength = 1 - damage), so surfaces that touch again bond
    again. mark = work afterwards. counts[BOND_FAILED] += 1 when a bond reaches 1."""
    for i in range(n):
        row = table[mat[i]]
        if row[EOS] != SIRONO or not math.isfinite(row[WORK_OF_SEPARATION]):
            continue
        bond_open[i] = 1.0 if open_pairs[i] > 0.0 else 0.0
        if band_pairs[i] > 0.0 or wall_pairs[i] > 0.0:
            w_sep = row[WORK_OF_SEPARATION] if band_pairs[i] > 0.0 else 0.5 * row[WORK_OF_SEPARATION]
            dw = work[i] - mark[i]
            if dw != 0.0 and bond[i] < 1.0 and bond_open[i] == 0.0:  # an open interface holds no tension: the
                work[i] = mark[i]  # work of a band particle whose bond has opened is its body's (its crack band's)
                bond_work[i] += dw
            w = band * h[i]
            if bond[i] < 1.0 and bond_work[i] > 0.0:
                b = damage_of_work(bond_work[i], w_sep / w)
                if b > bond[i]:
                    bond[i] = b
                    if b >= 1.0:
                        counts[BOND_FAILED] += 1
            if bond[i] >= 1.0 or bond_open[i] > 0.0:
                strength[i] = 1.0 - damage[i]  # open: the gate holds no tension across; the body beside is intact
            else:
                t_abs = -tensile_strength(rho[i] / row[RHO0], row)
                s = bond_strength(t_abs, K[i], w_sep, w, ratio, margin)
                strength[i] = min(1.0 - damage[i], s * (1.0 - bond[i]))
        else:
            bond[i] = 0.0
            bond_work[i] = 0.0
            strength[i] = 1.0 - damage[i]
        mark[i] = work[i]


@njit(cache=True)
def tally_tensile_energy(n, m, rho, work, before, mark, last, energy, bond_energy, bond):
    """The energy (J) the commits of this step dissipated in tension, per particle 0..n-1, for the energy ledger
    (docs/PHYSICS.md: the energy ledger). Called after `update_bonds` and `update_all`, with `before` = work and
    `mark` = last as they were before `update_bonds` (J/m^3): the work added since the last call is
    before - mark; the share `update_bonds` moved to the interface band (before - work) is the interface bond's,
    the rest (work - mark) the crack band's. Each is dissipated at this commit's volume V = m / rho (m^3):
    energy += V (work - mark), bond_energy += V (before - work) where `bond`. Then last = work."""
    for i in range(n):
        vol = m[i] / rho[i]
        bulk = work[i] - mark[i]
        if bulk != 0.0:
            energy[i] += vol * bulk
        if bond:
            moved = before[i] - work[i]
            if moved != 0.0:
                bond_energy[i] += vol * moved
        last[i] = work[i]


CRITERIA = ("mean", "principal")  # [damage] criterion: the Sirono mean-stress branch, or Rankine's largest
# principal stress


@njit(cache=True)
def largest_principal(p, S, i, dim, n):
    """The largest principal value (Pa) of sigma = -p I + S[i] (d x d), its unit direction written into n[:dim]."""
    if dim == 1:
        n[0] = 1.0
        return -p + S[i, 0, 0]
    if dim == 2:
        a, b, c = S[i, 0, 0], 0.5 * (S[i, 0, 1] + S[i, 1, 0]), S[i, 1, 1]
        m, r = 0.5 * (a + c), math.sqrt(0.25 * (a - c) ** 2 + b * b)
        if r == 0.0:
            n[0], n[1] = 1.0, 0.0
        elif a >= c:  # (b, s1 - a) and (s1 - c, b) are both eigenvectors; take the better conditioned one
            x, y = m + r - c, b
            q = math.sqrt(x * x + y * y)
            n[0], n[1] = x / q, y / q
        else:
            x, y = b, m + r - a
            q = math.sqrt(x * x + y * y)
            n[0], n[1] = x / q, y / q
        return -p + m + r
    sym = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            sym[a, b] = 0.5 * (S[i, a, b] + S[i, b, a])
    vals, vecs = np.empty(3), np.empty((3, 3))
    symmetric_eigen3(sym, vals, vecs)
    k = 0
    for j in range(1, 3):
        if vals[j] > vals[k]:
            k = j
    for a in range(3):
        n[a] = vecs[a, k]
    return -p + vals[k]


@njit(cache=True)
def principal_return(p, S, i, K, mu, t, dim):
    """Return sigma = -p I + S[i] onto sigma_1 <= t (Pa, t >= 0) by uniaxial openings de n n along the largest
    principal direction: de = (sigma_1 - t) / (K + 2 mu (1 - 1/d)), p += K de, S[i] -= 2 mu de (n n - I/d), repeated
    (up to 16 times) while another direction then exceeds t (biaxial tension: the corner). S[i] in place; returns
    (p, the work t x sum de in J/m^3)."""
    n = np.zeros(3)
    m = K + 2.0 * mu * (1.0 - 1.0 / dim)
    work = 0.0
    for _ in range(16):
        s1 = largest_principal(p, S, i, dim, n)
        if s1 <= t * (1.0 + 1e-12):
            break
        de = (s1 - t) / m
        p += K * de
        for a in range(dim):
            for b in range(dim):
                S[i, a, b] -= 2.0 * mu * de * (n[a] * n[b] - (1.0 / dim if a == b else 0.0))
        work += t * de
    return p, work


@njit(cache=True)
def commit_all_principal(n, mat, rho, rho0p, K, rho_cp, rho_cm, S, strength, work, table, dim, counts):
    """The Sirono commit (`sirono.commit_all_damaged`'s counts and floor) with the Rankine tensile criterion:
    compressive flow on Sigma as in the Sirono model; otherwise the elastic trial p_tr = K (rho/rho0' - 1), S is
    returned onto sigma_1 <= strength[i] |T(phi)| (`principal_return`), rho0' = rho / (1 + p / K(rho)) holds the
    returned p (tensile flow: K = K(rho), rho_c- = min) and the return's work is added to work[i] (J/m^3)."""
    for i in range(n):
        row = table[mat[i]]
        if row[EOS] != SIRONO:
            continue
        _floor(i, rho, row, counts)
        r = rho[i]
        phi = r / row[RHO0]
        p_tr = K[i] * (r / rho0p[i] - 1.0)
        if p_tr >= compressive_strength(phi, row):
            _, rho0p[i], K[i], rho_cp[i], rho_cm[i], regime = commit_particle_f(
                r, rho0p[i], K[i], rho_cp[i], rho_cm[i], row, strength[i])
            _count(regime, counts)
            continue
        t = -strength[i] * tensile_strength(phi, row)
        p, dw = principal_return(p_tr, S, i, K[i], shear_modulus(K[i], row), t, dim)
        if dw > 0.0 or p != p_tr:
            k_new = bulk_modulus(r, row)
            rho0p[i] = r / (1.0 + p / k_new)
            K[i] = k_new
            rho_cm[i] = min(rho_cm[i], r)
            work[i] += dw
            _count(TENSILE_FLOW, counts)
