"""XSPH: particles move with a smoothed velocity (Monaghan 1989).

  dx_i/dt = v_i + eps_x sum_j (m_j / rho_ij) (v_j - v_i) W_ij,   rho_ij = (rho_i + rho_j)/2,  eps_x = xsph.epsilon
"""
from __future__ import annotations


from .base import PARAMS, RHO, Build, Effect
from .base import M as MASS
from .compose import term


class Xsph(Effect):
    def options(self, scene):
        return (True,)

    def values(self, scene):
        return (float(scene["xsph"]["epsilon"]),)

    def row(self, b: Build):
        DIM, S0 = b.dim, b.sc["xsph"]

        @term
        def row(i, st, sc, counters):
            for a in range(DIM):
                sc[S0 + a] = 0.0
        return self.compiled(b, row)

    def pair(self, b: Build):
        DIM, S0 = b.dim, b.sc["xsph"]

        @term
        def pair(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sci, sc, accsi, accs):
            rho, m = st[RHO], st[MASS]
            wij = wr / (0.5 * (rho[i] + rho[j]))
            wi, wj = wij * m[j], wij * m[i]
            for a in range(DIM):
                sci[S0 + a] -= wi * dv[a]
                sc[j, S0 + a] += wj * dv[a]
        return self.compiled(b, pair)

    def finish(self, b: Build):
        DIM, S0, P0 = b.dim, b.sc["xsph"], b.par["xsph"]

        @term
        def finish(i, st, sc, acc, out):
            params, dxdt = st[PARAMS], out[0]
            eps = params[P0]
            for a in range(DIM):
                dxdt[i, a] += eps * sc[S0 + a]
        return self.compiled(b, finish)


EFFECT = Xsph("xsph", __doc__.splitlines()[0], params={"epsilon": 0.5}, scratch=3, needs_w=True,
              ghost_fields=("rho",))
