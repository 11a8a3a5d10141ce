"""Tensorial correction: kernel gradients made exact for linear fields (docs/PHYSICS.md: Solid SPH; Randles & Libersky 1996).

C_i = (M_i^T)^-1 with M_i^ab = sum_j V_j (x_j - x_i)^a dW_ij/dx_i^b; the continuity and velocity-gradient terms
use C_i grad W_ij (the momentum terms keep grad W_ij, so that they stay antisymmetric). The safeguard's resets
(`mpisph.physics.correction`) are counted in counters[0].

C_i is constant over row i's pairs, so it is applied to the sums once the pairs are done instead of pair by pair:
with R_i^ab = sum_j V_j v_ij^a (grad W_ij)^b (the uncorrected sums, R = -G_raw),
  G_i^ac = -sum_j V_j v_ij^a (C_i grad W_ij)^c = sum_b G_raw^ab C^cb,   div_i = sum_j V_j v_ij . C_i grad W_ij = sum_ab C^ab R^ab.
M_i is summed in the same pass over the pairs (no pass of its own), in the row's scratch (d^2 slots; each pair
adds -V_j (x_i - x_j) (x) grad W_ij to row i and -V_i (x_i - x_j) (x) grad W_ij to row j); C_i is kept in the stage
array Cm for the strain pass, whose positions are those of the rates call; Mm is a d x d work buffer.

Form "consistent" (`[tensorial_correction] form`; Bonet & Lok 1999): the momentum equation reads the corrected
gradient too, dv_i/dt = sum_j m_j (sigma_i C_i + sigma_j C_j) grad W_ij / (rho_i rho_j) (`solid_stress`), the
energy conjugate of the corrected velocity gradient: the stresses' work is the change of the elastic energy again,
pair by pair, and the pair force stays antisymmetric. C_i is then needed before the pairs: a stage of its own sums
M_i over the full lists (field `Ccorr`, sent to the ghosts and mirrored on the wall images; its resets in the
stage array Creset, counted at the correction). docs/PHYSICS.md ("Solid SPH": the correction's energy).
"""
from __future__ import annotations

import math

from numba import njit

from ..errors import ConfigError
from ..fieldspec import FieldSpec
from ..physics.correction import safeguarded_inverse_transpose
from ..physics.kernels import SUPPORT, dw_dr
from .base import H, INDEX, OFFSETS, VOL, X, Build, Effect
from .compose import term
from .solid_stress import velocity_gradient_term


#: `[tensorial_correction] form`
FORMS = ("kinematic", "consistent")


def consistent(opts) -> bool:
    """Whether the momentum equation reads the corrected gradient too (form "consistent")."""
    return len(opts) > 1 and opts[1] == "consistent"


@njit(inline="always")
def apply_correction(C, G, drs, tmp, dim):
    """The corrected sums of a row from its raw ones (module docstring): div = sum_ab C^ab R^ab into drs[0] and
    G^ac = sum_b G_raw^ab C^cb in place (R = -G_raw; tmp a d x d buffer)."""
    div = 0.0
    for a in range(dim):
        for c in range(dim):
            div -= C[a, c] * G[a, c]  # R = -G_raw
            s = 0.0
            for b_ in range(dim):
                s += G[a, b_] * C[c, b_]
            tmp[a, c] = s
    drs[0] = div
    for a in range(dim):
        for c in range(dim):
            G[a, c] = tmp[a, c]


class TensorialCorrection(Effect):
    def options(self, scene):
        return (True, scene["tensorial_correction"]["form"])

    def values(self, scene):
        return ()

    def resolve(self, table, dim):
        if table["form"] not in FORMS:
            raise ConfigError(f"tensorial_correction.form = {table['form']!r}: allowed {', '.join(map(repr, FORMS))} "
                              "(the continuity and velocity gradient corrected, or the momentum equation too)")
        return table

    def check(self, scene):
        if scene["tensorial_correction"]["form"] == "consistent" and not scene["effects"]["solid_stress"]:
            raise ConfigError("tensorial_correction.form = 'consistent': needs effects.solid_stress = true (the "
                              "corrected momentum equation is the stress term's)")

    def stages(self, opts):
        return ("correction",)

    def fields_for(self, opts):
        return ("Ccorr",) if consistent(opts) else ()

    def reads_for(self, opts):
        return self.reads + (("Ccorr", "Creset") if consistent(opts) else ())

    def halo_for(self, opts):
        return {"correction": ("Ccorr",)} if consistent(opts) else {}

    def before_pairs(self, b: Build):
        if not consistent(b.options["tensorial_correction"]):
            return None
        DIM, KIND, CC, RS, MM = b.dim, b.kernel, b.at["Ccorr"], b.at["Creset"], b.at["Mm"]

        @term
        def correction(n_own, st):
            x, h, vol, offsets, index = st[X], st[H], st[VOL], st[OFFSETS], st[INDEX]
            Cc, reset, tmp = st[CC], st[RS], st[MM][0]
            for i in range(n_own):
                for a in range(DIM):
                    for c in range(DIM):
                        tmp[a, c] = 0.0
                for k in range(offsets[i], offsets[i + 1]):  # the full list: (cell, gid) order on any rank count
                    j = index[k]
                    r2 = 0.0
                    for a in range(DIM):
                        r2 += (x[i, a] - x[j, a]) ** 2
                    r = math.sqrt(r2)
                    hij = 0.5 * (h[i] + h[j])
                    if r == 0.0 or r >= SUPPORT * hij:
                        continue
                    fv = vol[j] * dw_dr(r, hij, DIM, KIND) / r
                    for a in range(DIM):
                        for c in range(DIM):
                            tmp[a, c] -= fv * (x[i, a] - x[j, a]) * (x[i, c] - x[j, c])
                reset[i] = 1.0 if safeguarded_inverse_transpose(tmp, DIM, Cc[i]) else 0.0
        return self.compiled(b, correction)

    def row(self, b: Build):
        if consistent(b.options["tensorial_correction"]):
            return None
        DIM, S0 = b.dim, b.sc["tensorial_correction"]

        @term
        def row(i, st, sc, counters):
            for a in range(DIM * DIM):
                sc[S0 + a] = 0.0
        return self.compiled(b, row)

    def pair(self, b: Build):
        if consistent(b.options["tensorial_correction"]):
            return None  # M comes from the stage before the pairs
        DIM, S0 = b.dim, b.sc["tensorial_correction"]

        @term
        def pair(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sci, sc, accsi, accs):
            vol = st[VOL]
            vi, vj = vol[i], vol[j]
            Mi, Mj = sci, sc[j]
            for a in range(DIM):  # M^ab += V_j (x_j - x_i)^a (grad W_ij)^b, dx = x_i - x_j: symmetric
                for c in range(a, DIM):  # (grad W_ij = f dx), so the upper triangle is summed and mirrored after
                    d = dx[a] * gw[c]
                    Mi[S0 + a * DIM + c] -= vj * d
                    Mj[S0 + a * DIM + c] -= vi * d
        return self.compiled(b, pair)

    def kinematic_pair(self, b: Build):
        if "solid_stress" in b.options:
            return None  # solid stress sums the raw velocity gradient already
        return velocity_gradient_term(self, b)

    def correct(self, b: Build):
        return self._apply(b, compute=True)

    def kinematic_correct(self, b: Build):
        return self._apply(b, compute=False)

    def _apply(self, b: Build, compute: bool):
        if consistent(b.options["tensorial_correction"]):
            return self._apply_consistent(b, compute)
        DIM, CM, MM, S0 = b.dim, b.at["Cm"], b.at["Mm"], b.sc["tensorial_correction"]
        COMPUTE = compute

        @term
        def correct(i, st, sc, Gs, drs, counters):
            Cm, tmp = st[CM], st[MM][0]
            C = Cm[i]
            if COMPUTE:
                for a in range(DIM):
                    for c in range(a, DIM):
                        tmp[a, c] = sc[S0 + a * DIM + c]
                        tmp[c, a] = tmp[a, c]
                if safeguarded_inverse_transpose(tmp, DIM, C):
                    counters[0] += 1
            apply_correction(C, Gs[0], drs, tmp, DIM)
        return self.compiled(b, correct, variant=str(int(compute)))

    def _apply_consistent(self, b: Build, compute: bool):
        """The consistent form's correction of the sums: C_i from the stage before the pairs (`Ccorr`); its resets
        counted once per row in `rates`."""
        DIM, CC, RS, MM = b.dim, b.at["Ccorr"], b.at["Creset"], b.at["Mm"]
        COUNT = compute

        @term
        def correct(i, st, sc, Gs, drs, counters):
            C, tmp = st[CC][i], st[MM][0]
            if COUNT and st[RS][i] != 0.0:
                counters[0] += 1
            apply_correction(C, Gs[0], drs, tmp, DIM)
        return self.compiled(b, correct, variant="_consistent" + str(int(compute)))


#: the fields this effect introduces
SPECS = (
    FieldSpec("Ccorr", "tensor", "float64", "1", "correction matrix C_i of the consistent form, from the stage "
              "before the pairs (ghosts and wall images receive it)"),
)

EFFECT = TensorialCorrection("tensorial_correction", __doc__.splitlines()[0], reads=("Cm", "Mm"),
                             stage_arrays={"Cm": "tensor", "Mm": "matrix", "Creset": "scalar"}, scratch=9,
                             params={"form": "kinematic"}, field_specs=SPECS)
