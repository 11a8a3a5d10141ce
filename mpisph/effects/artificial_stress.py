"""Artificial stress against the tensile instability (Monaghan 2000; Gray, Monaghan & Swift 2001).

  dv_i/dt += sum_j m_j f_ij^n (R_i + R_j)/(rho_i rho_j) . grad W_ij,   f_ij = W(r_ij) / W(dp)

R_i (Pa) from the principal stresses of sigma_i = S_i - p_i I (`mpisph.physics.artificial_stress`), epsilon and
the exponent n from the scene's [artificial_stress] table, dp the smallest initial spacing (m).
"""
from __future__ import annotations


from ..physics.kernels import w
from ..errors import ConfigError
from ..physics.artificial_stress import artificial_stress_tensor_into
from .base import H, P, PARAMS, Build, Effect
from .base import M as MASS
from .compose import term


class ArtificialStress(Effect):
    def options(self, scene):
        return (True, float(scene["artificial_stress"]["exponent"]))

    def values(self, scene):
        return (float(scene["artificial_stress"]["epsilon"]), min(b["spacing"] for b in scene["bodies"]))

    def check(self, scene):
        if not scene["effects"]["solid_stress"]:
            raise ConfigError("effects.artificial_stress = true: needs effects.solid_stress = true")

    def prepare(self, b: Build):
        DIM, SL, R, SIG, P0 = b.dim, b.at["Slim"], b.at["R"], b.at["sigma"], b.par["artificial_stress"]
        EVAL, EVEC = b.at["eigenvalues"], b.at["eigenvectors"]

        @term
        def prepare(i, st):
            Sl, pres, params, Rr, sg = st[SL], st[P], st[PARAMS], st[R], st[SIG]
            sig = sg[0]
            pi = pres[i]
            for a in range(DIM):
                for c in range(DIM):
                    sig[a, c] = Sl[i, a, c]
                sig[a, a] -= pi
            artificial_stress_tensor_into(sig, params[P0], DIM, Rr[i], st[EVAL][0], st[EVEC][0])
        return self.compiled(b, prepare)

    def row(self, b: Build):
        DIM, KIND, P0, S0 = b.dim, b.kernel, b.par["artificial_stress"], b.sc["artificial_stress"]

        @term
        def row(i, st, sc, counters):
            h, params = st[H], st[PARAMS]
            sc[S0] = 1.0 / w(params[P0 + 1], h[i], DIM, KIND)  # 1/W(dp, h_i), for the pairs of equal h
        return self.compiled(b, row)

    def pair(self, b: Build):
        DIM, KIND, R, P0, S0 = b.dim, b.kernel, b.at["R"], b.par["artificial_stress"], b.sc["artificial_stress"]
        AS_N = b.options["artificial_stress"][1]
        N_INT = int(AS_N) if AS_N == int(AS_N) and 1 <= AS_N <= 8 else 0  # small integer n: products, no pow

        @term
        def pair(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sci, sc, accsi, accs):
            Rr, params, m, h = st[R], st[PARAMS], st[MASS], st[H]
            if h[j] == h[i]:
                ratio = wr * sci[S0]
            else:
                ratio = wr / w(params[P0 + 1], hij, DIM, KIND)
            if N_INT > 0:
                fn = ratio
                for _ in range(N_INT - 1):
                    fn *= ratio
            else:
                fn = ratio ** AS_N
            mi, mj = m[i] * fn, m[j] * fn
            for a in range(DIM):
                s = 0.0
                for c in range(DIM):
                    s += (Rr[i, a, c] + Rr[j, a, c]) * inv_rr * gw[c]
                accsi[sk, a] += mj * s
                accs[j, 0, a] -= mi * s
        return self.compiled(b, pair)


EFFECT = ArtificialStress("artificial_stress", __doc__.splitlines()[0], params={"epsilon": 0.3, "exponent": 4.0},
                          positive=("epsilon",), stage_arrays={"R": "tensor", "sigma": "matrix",
                                                                   "eigenvalues": "triple", "eigenvectors": "matrix3"},
                          reads=("Slim", "R", "sigma", "eigenvalues", "eigenvectors"), scratch=1,
                          needs_w=True, ghost_arrays=("R",),
                          after=("solid_stress", "plasticity"))  # its prepare reads Slim, limited by plasticity
