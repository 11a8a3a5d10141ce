"""Solid stress: the deviatoric stress S with Hooke's law and the Jaumann rate (seed eq. 2-6).

  momentum      dv_i/dt += sum_j m_j (S_i + S_j)/(rho_i rho_j) . grad W_ij                  (seed eq. 2, 3)
                (each pair once: j gets -m_i times i's term over m_j, `mpisph.solver.pair_loop`)
  velocity gradient G_i^ab = -sum_j V_j v_ij^a (C_i grad W_ij)^b
  Hooke/Jaumann dS_i/dt = 2 mu (eps - tr(eps)/d I) + Omega S - S Omega, eps = sym G, Omega = skew G (seed eq. 4-6)

S is integrated; the stage deviator `Slim` (S limited by von Mises when plasticity is on) is what the pair terms
read. With it the P-wave speed counts the shear modulus. Units: Pa, Pa/s.
"""
from __future__ import annotations

from numba import njit

from ..fieldspec import FieldSpec
from ..physics.eos import bulk_stiffness, p_wave_speed
from ..physics.strength import shear_modulus
from .base import C, MAT, P, RHO, TABLE, Build, Effect
from .base import M as MASS
from .compose import term


@njit(inline="always")  # compiled into the cached terms that call it
def stress_rate(i, G, mu_i, Slim, dS, dim):
    """dS_i = 2 mu (eps - tr(eps)/d I) + Omega S - S Omega, eps = (G + G^T)/2, Omega = (G - G^T)/2 (seed eq. 4-6).

    G^ab = dv^a/dx^b; with dR/dt = Omega R a rigid rotation carries S = R S0 R^T (sign fixed by
    tests/solver/test_rigid_rotation.py).
    """
    tr = 0.0
    for a in range(dim):
        tr += G[a, a]
    for a in range(dim):
        for b in range(dim):
            e = 0.5 * (G[a, b] + G[b, a])
            if a == b:
                e -= tr / dim
            rot = 0.0
            for k in range(dim):
                rot += 0.5 * (G[a, k] - G[k, a]) * Slim[i, k, b] - Slim[i, a, k] * 0.5 * (G[k, b] - G[b, k])
            dS[i, a, b] = 2.0 * mu_i * e + rot


def velocity_gradient_term(effect: Effect, b: Build):
    """`effect`'s pair term of the raw velocity gradient, G_raw^ac -= V_j v_ij^a (grad W_ij)^c, into sink ck of
    row i (its own sums Gsi), and its partner's, G_raw,j^ac -= V_i v_ij^a (grad W_ij)^c (as v_ji (x) grad_j W_ji =
    v_ij (x) grad_i W_ij), into sink 0 of row j."""
    DIM = b.dim

    @term
    def kinematic_pair(i, j, ck, vol_i, vol_j, dv, gw, st, sci, sc, Gsi, Gs):
        Gi, Gj = Gsi[ck], Gs[j, 0]
        for a in range(DIM):
            for c in range(DIM):
                d = dv[a] * gw[c]
                Gi[a, c] -= vol_j * d
                Gj[a, c] -= vol_i * d
    return effect.compiled(b, kinematic_pair)


class SolidStress(Effect):
    def options(self, scene):
        return (True,)

    def stages(self, opts):
        return ("hooke",)

    def prepare(self, b: Build):
        DIM, S, SL, EOS = b.dim, b.at["S"], b.at["Slim"], b.eos_state

        @term
        def prepare(i, st):
            Sl, Si, table, mat, c_, rho = st[SL], st[S], st[TABLE], st[MAT], st[C], st[RHO]
            for a in range(DIM):
                for c in range(DIM):
                    Sl[i, a, c] = Si[i, a, c]
            k_i = EOS(i, st)[1]
            c_[i] = p_wave_speed(rho[i], k_i, table[mat[i]], DIM, True)
        return self.compiled(b, prepare)

    def kinematic_pair(self, b: Build):
        return velocity_gradient_term(self, b)

    def pair(self, b: Build):
        tc = b.options.get("tensorial_correction", ())
        if len(tc) > 1 and tc[1] == "consistent":
            return self.consistent_pair(b)
        DIM, SL = b.dim, b.at["Slim"]

        @term
        def pair(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sci, sc, accsi, accs):
            Sl, m, pres = st[SL], st[MASS], st[P]
            mi, mj = m[i], m[j]
            pp = pres[i] + pres[j]
            for a in range(DIM):  # (sigma_i + sigma_j) . grad W with sigma = S - p I: the pressure force too
                s = -pp * gw[a]
                for c in range(DIM):
                    s += (Sl[i, a, c] + Sl[j, a, c]) * gw[c]
                s *= inv_rr
                accsi[sk, a] += mj * s
                accs[j, 0, a] -= mi * s
        return self.compiled(b, pair)

    def consistent_pair(self, b: Build):
        """The momentum term of the tensorial correction's consistent form: (sigma_i C_i + sigma_j C_j) . grad W_ij
        / (rho_i rho_j), C the correction matrices (`mpisph.effects.tensorial_correction`)."""
        DIM, SL, CC = b.dim, b.at["Slim"], b.at["Ccorr"]

        @term
        def pair(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sci, sc, accsi, accs):
            Sl, m, pres, Cc = st[SL], st[MASS], st[P], st[CC]
            mi, mj = m[i], m[j]
            for c in range(DIM):  # sigma_i (C_i g) + sigma_j (C_j g), sigma = S - p I, column by column
                ci, cj = 0.0, 0.0
                for b_ in range(DIM):
                    ci += Cc[i, c, b_] * gw[b_]
                    cj += Cc[j, c, b_] * gw[b_]
                for a in range(DIM):
                    t = Sl[i, a, c] * ci + Sl[j, a, c] * cj
                    if a == c:
                        t -= pres[i] * ci + pres[j] * cj
                    t *= inv_rr
                    accsi[sk, a] += mj * t
                    accs[j, 0, a] -= mi * t
        return self.compiled(b, pair, "_consistent")

    def kinematic_finish(self, b: Build):
        DIM, SL, EOS = b.dim, b.at["Slim"], b.eos_state

        @term
        def kinematic_finish(i, st, sc, G, out):
            table, mat, rho, Sl, dS = st[TABLE], st[MAT], st[RHO], st[SL], out[1]
            k_i = EOS(i, st)[1]
            row = table[mat[i]]
            mu_i = shear_modulus(bulk_stiffness(rho[i], k_i, row), row)
            stress_rate(i, G, mu_i, Sl, dS, DIM)
        return self.compiled(b, kinematic_finish)


#: the fields this effect introduces
SPECS = (
    FieldSpec("S", "tensor", "float64", "Pa", "deviatoric stress tensor (tension positive)"),
)

EFFECT = SolidStress("solid_stress", __doc__.splitlines()[0], field_specs=SPECS, default=True, fields=("S",), integrated=("S",),
                     stage_arrays={"Slim": "tensor"}, reads=("S", "Slim"), ghost_arrays=("Slim",),
                     absorbs_pressure=True)
