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
"""
import math

from numba import njit

from mpisph.materials import EOS, FRACTURE_ENERGY, RHO0
from mpisph.physics.sirono import SIRONO
from mpisph.physics.strength import tensile_strength

FAILED, GUARDED = 0, 1  # indices of the damage effect's counters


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
def update_all(n, mat, h, rho, K, damage, work, table, band, margin, counts):
    """D of particles 0..n-1 of Sirono materials with a finite fracture energy from their work (in place):
    D = max(D, damage_of_work(work, g)), g from `band_energy` with w = band h. counts[FAILED] += 1 when a
    particle reaches D = 1, counts[GUARDED] += 1 when a particle's damage starts with the guard's g."""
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
            if d_old == 0.0 and guarded:
                counts[GUARDED] += 1
            if d >= 1.0:
                counts[FAILED] += 1
