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
"""
from __future__ import annotations

from ..physics.correction import safeguarded_inverse_transpose
from .base import VOL, Build, Effect
from .compose import term
from .solid_stress import velocity_gradient_term


class TensorialCorrection(Effect):
    def options(self, scene):
        return (True,)

    def stages(self, opts):
        return ("correction",)

    def row(self, b: Build):
        DIM, S0 = b.dim, b.sc["tensorial_correction"]

        @term
        def row(i, st, sc, counters):
            for a in range(DIM * DIM):
                sc[S0 + a] = 0.0
        return self.compiled(b, row)

    def pair(self, b: Build):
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
            G = Gs[0]
            div = 0.0
            for a in range(DIM):
                for c in range(DIM):
                    div -= C[a, c] * G[a, c]  # R = -G_raw
                    s = 0.0
                    for b_ in range(DIM):
                        s += G[a, b_] * C[c, b_]
                    tmp[a, c] = s
            drs[0] = div
            for a in range(DIM):
                for c in range(DIM):
                    G[a, c] = tmp[a, c]
        return self.compiled(b, correct, variant=str(int(compute)))


EFFECT = TensorialCorrection("tensorial_correction", __doc__.splitlines()[0], reads=("Cm", "Mm"),
                             stage_arrays={"Cm": "tensor", "Mm": "matrix"}, scratch=9)
