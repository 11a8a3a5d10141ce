"""Artificial viscosity (Monaghan & Gingold 1983; seed section 4.1 for the contact rule).

  Pi_ij = (-alpha_ij c_ij mu_ij + beta_ij mu_ij^2) / rho_ij  for v_ij . r_ij < 0, else 0
  mu_ij = h_ij v_ij . r_ij / (r_ij^2 + 0.01 h_ij^2)    (m/s);   dv_i/dt -= sum_j m_j Pi_ij grad W_ij

Modes: "all" takes alpha and beta from the materials; "contact" (the seed's rule) first sets per particle
alpha_i = alpha of its material, or the largest alpha of a neighbour of another material or of a wall with
`alpha` > 0 whose mirror row is a neighbour (stage `contact_alpha`, whose alpha the ghosts then receive).
mu_max (the largest |mu_ij| of an approaching pair with alpha_ij > 0) feeds the time step.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .. import materials as MT
from ..fieldspec import FieldSpec
from ..physics.kernels import SUPPORT
from ..errors import ConfigError
from .base import C, H, MAT, RHO, TABLE, X, Build, Effect
from .base import M as MASS
from .compose import term


class Viscosity(Effect):
    def options(self, scene):
        mats = scene["materials"].values()
        return (scene["effects"]["viscosity"], any(m["beta"] > 0 for m in mats))

    def mode(self, opts) -> str:
        return opts[0] if opts else "off"

    def fields_for(self, opts):
        return ("alpha",) if self.mode(opts) == "contact" else ()

    def reads_for(self, opts):
        return ("alpha", "alpha_scan", "offsets", "index", "wall_of", "wall_tab") if self.mode(opts) == "contact" \
            else ()

    def halo_for(self, opts):
        return {"contact_alpha": ("alpha",)} if self.mode(opts) == "contact" else {}

    def stages(self, opts):
        return ("contact_alpha", "viscosity") if self.mode(opts) == "contact" else ("viscosity",)

    def check(self, scene):
        mode = scene["effects"]["viscosity"]
        mats = scene["materials"].values()
        wall_alpha = any(w["alpha"] > 0 for w in scene["walls"])
        if not (any(m["alpha"] > 0 or m["beta"] > 0 for m in mats) or (wall_alpha and mode == "contact")):
            raise ConfigError(f"effects.viscosity = {mode!r}: needs a material with alpha > 0 or beta > 0"
                              " (or, for 'contact', a wall with alpha > 0)")
        if wall_alpha and mode != "contact":
            raise ConfigError(f"walls: alpha > 0 needs effects.viscosity = 'contact' (is {mode!r})")

    def check_off(self, scene):
        if any(w["alpha"] > 0 for w in scene["walls"]):
            raise ConfigError("walls: alpha > 0 needs effects.viscosity = 'contact' (is 'off')")

    def before_pairs(self, b: Build):
        if self.mode(b.options["viscosity"]) != "contact":
            return None
        DIM, AL, SCAN = b.dim, b.at["alpha"], b.at["alpha_scan"]
        OFF, IDX, WOF, WTAB = b.at["offsets"], b.at["index"], b.at["wall_of"], b.at["wall_tab"]
        # alpha_scan (a stage array: NaN in each new evaluation's arrays, i.e. after every list rebuild) records per
        # row whether its list holds a neighbour of another material or a wall image; rows without one keep their
        # own alpha without scanning their list again until the next rebuild (lists, materials and images are
        # fixed in between)

        @term
        def contact_alpha(n_own, st):
            x, h, mat, table, alpha, scan = st[X], st[H], st[MAT], st[TABLE], st[AL], st[SCAN]
            offsets, index, wall_of, wall_tab = st[OFF], st[IDX], st[WOF], st[WTAB]
            walls = wall_tab.shape[0] > 0
            for i in range(n_own):
                ai = table[mat[i], MT.ALPHA]
                if ai == 0.0 and scan[i] != 0.0:  # NaN (not scanned since the build) or a candidate seen
                    found = 0.0
                    for k in range(offsets[i], offsets[i + 1]):
                        j = index[k]
                        other, image = mat[j] != mat[i], walls and wall_of[j] >= 0
                        if not (other or image):
                            continue  # the cheap tests first: most neighbours are of the same material
                        found = 1.0
                        aj = table[mat[j], MT.ALPHA] if other else 0.0
                        if image:
                            aj = max(aj, wall_tab[wall_of[j], 3])
                        if aj <= ai:
                            continue
                        r2 = 0.0
                        for a in range(DIM):
                            r2 += (x[i, a] - x[j, a]) ** 2
                        s = SUPPORT * 0.5 * (h[i] + h[j])
                        if r2 < s * s:
                            ai = aj
                    scan[i] = found
                alpha[i] = ai
        return self.compiled(b, contact_alpha)

    def row(self, b: Build):
        S0 = b.sc["viscosity"]

        @term
        def row(i, st, sc, counters):
            sc[S0] = 0.0
        return self.compiled(b, row)

    def pair(self, b: Build):
        DIM, S0 = b.dim, b.sc["viscosity"]
        mode, beta = b.options["viscosity"]
        CONTACT = mode == "contact"
        BETA = bool(beta)
        AL = b.at["alpha"] if CONTACT else 0

        @term
        def pair(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sci, sc, accsi, accs):
            table, mat, c, rho, m, alpha = st[TABLE], st[MAT], st[C], st[RHO], st[MASS], st[AL]
            vr = 0.0
            for a in range(DIM):
                vr += dv[a] * dx[a]
            if vr < 0.0:
                if CONTACT:
                    aij = 0.5 * (alpha[i] + alpha[j])
                else:
                    aij = 0.5 * (table[mat[i], MT.ALPHA] + table[mat[j], MT.ALPHA])
                if aij == 0.0 and not BETA:
                    return  # no viscosity on this pair (the contact rule leaves most pairs without)
                mu = hij * vr / (r2 + 0.01 * hij * hij)
                pi_ij = -aij * 0.5 * (c[i] + c[j]) * mu
                if BETA:
                    pi_ij += 0.5 * (table[mat[i], MT.BETA] + table[mat[j], MT.BETA]) * mu * mu
                s = pi_ij / (0.5 * (rho[i] + rho[j]))
                si, sj = m[j] * s, m[i] * s
                for a in range(DIM):
                    accsi[sk, a] -= si * gw[a]
                    accs[j, 0, a] += sj * gw[a]
                if aij > 0.0:
                    if -mu > sci[S0]:
                        sci[S0] = -mu
                    if -mu > sc[j, S0]:
                        sc[j, S0] = -mu
        return self.compiled(b, pair)

    def finish(self, b: Build):
        S0 = b.sc["viscosity"]

        @term
        def finish(i, st, sc, acc, out):
            mu_max = out[2]
            mu_max[i] = sc[S0]
        return self.compiled(b, finish)


    def dt_limit(self, p, rates, table, opts):
        """min_i h_i / (c_i + 1.2 (alpha_i c_i + beta_i max_j |mu_ij|)) over the owned rows and its row: no Courant
        factor (with alpha = 1 it is 0.45 h/c, and the courant limit 0.3 h/c rules); alpha per particle with the
        contact rule, else the material's."""
        alpha = p.alpha[:p.n_local] if self.mode(opts) == "contact" else _NO_ALPHA
        return _viscosity_limit(p.h, rates.c, alpha, p.mat, table, rates.mu_max)


_NO_ALPHA = np.zeros(0)  # `_viscosity_limit`: alpha from the material table


@njit(cache=True)
def _viscosity_limit(h, c, alpha, mat, table, mu_max):
    """(min dt, first row) of h_i / (c_i + 1.2 (alpha_i c_i + beta_i mu_max_i)) over the rows of mu_max (s)."""
    own_alpha = alpha.shape[0] > 0
    dtv, iv = np.inf, 0
    for i in range(mu_max.shape[0]):
        a_i = alpha[i] if own_alpha else table[mat[i], MT.ALPHA]
        sig = c[i] + 1.2 * (a_i * c[i] + table[mat[i], MT.BETA] * mu_max[i])
        if sig > 0.0:
            t = h[i] / sig
            if t < dtv:
                dtv, iv = t, i
    return dtv, iv


#: the fields this effect introduces
SPECS = (
    FieldSpec("alpha", "scalar", "float64", "1", "artificial viscosity alpha from the contact rule (seed 4.1)"),
)

EFFECT = Viscosity("viscosity", __doc__.splitlines()[0], field_specs=SPECS, default="off", choices=("off", "all", "contact"),
                   scratch=1, ghost_fields=("rho",), ghost_arrays=("c",),
                   stage_arrays={"alpha_scan": "scalar"},
                   bench=("all", {"alpha": 1.0, "beta": 2.0}))