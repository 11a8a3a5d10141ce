"""Tensorial correction: kernel gradients made exact for linear fields (SPEC section 1; Randles & Libersky 1996).

C_i = (M_i^T)^-1 with M_i^ab = sum_j V_j (x_j - x_i)^a dW_ij/dx_i^b, computed per owned row before its pairs (stage array Cm);
the continuity and velocity-gradient terms use C_i grad W_ij (the momentum terms keep grad W_ij, so that they
stay antisymmetric). The safeguard's resets (`mpisph.physics.correction`) are counted in counters[0].
"""
from __future__ import annotations

import math


from ..kernels import SUPPORT, dw_dr
from ..physics.correction import safeguarded_inverse_transpose
from .base import H, IRHO, M, X, Build, Effect
from .compose import stable, term


class TensorialCorrection(Effect):
    def options(self, scene):
        return (True,)

    def stages(self, opts):
        return ("correction",)

    def row(self, b: Build):
        DIM, KIND, CM, MM = b.dim, b.kernel, b.at["Cm"], b.at["Mm"]
        OFF, IDX = b.at["offsets"], b.at["index"]

        @term
        def row(i, st, sc, counters):
            x, h, m, irho, offsets, index, Cm = st[X], st[H], st[M], st[IRHO], st[OFF], st[IDX], st[CM]
            Mm = st[MM][0]
            for a in range(DIM):
                for c in range(DIM):
                    Mm[a, c] = 0.0
            for k in range(offsets[i], offsets[i + 1]):
                j = index[k]
                r2 = 0.0
                for a in range(DIM):
                    r2 += (x[i, a] - x[j, a]) ** 2
                r = math.sqrt(r2)
                hij = 0.5 * (h[i] + h[j])
                if r == 0.0 or r >= SUPPORT * hij:
                    continue
                f = dw_dr(r, hij, DIM, KIND) / r
                vj = m[j] * irho[j]
                for a in range(DIM):
                    for c in range(DIM):
                        Mm[a, c] += vj * (x[j, a] - x[i, a]) * f * (x[i, c] - x[j, c])
            if safeguarded_inverse_transpose(Mm, DIM, Cm[i]):
                counters[0] += 1
        return stable(row, "tcorr.row|" + b.key("tensorial_correction"))

    def gradient(self, b: Build):
        DIM, CM = b.dim, b.at["Cm"]

        @term
        def gradient(i, gw, cg, st):
            Cm = st[CM]
            for a in range(DIM):
                s = 0.0
                for c in range(DIM):
                    s += Cm[i, a, c] * gw[c]
                cg[a] = s
        return stable(gradient, "tcorr.gradient|" + b.key("tensorial_correction"))


EFFECT = TensorialCorrection("tensorial_correction", __doc__.splitlines()[0], reads=("offsets", "index", "Cm", "Mm"),
                             stage_arrays={"Cm": "tensor", "Mm": "matrix"})
