"""Contact: bodies touch through an interface that pushes, and pulls only once it has welded (docs/PHYSICS.md,
"Contact between bodies").

Two particles of different pieces (different `[[bodies]]` entries), or a particle and the image of a wall that
is not adhesive, are an interface pair. Its normal stress across the pair axis e = (x_i - x_j)/r is

  t_n = e . (sigma_i + sigma_j)/2 . e,   sigma = S - p I   (Pa, tension positive)

An interface pair counts in full (continuity, velocity gradient, momentum) while it is in compression (t_n <= 0),
or once it has welded: both particles have been pressed to at least `[contact] weld_pressure` (Pa), recorded
per particle as the largest pressure it has had, `p_peak` (a wall image has its source's record). Between a porous
and a non-porous particle (dust on a glass bead) the porous one's record decides: glass is pressed as hard as the
dust it holds, and a rigid body's particles keep p = 0.
An open pair in tension is left out, except that an approaching one (v_ij . r_ij < 0) keeps its continuity and
velocity-gradient terms: approaching surfaces compress, which is how a contact starts from p = 0. So two
aggregates that have just touched hold each other only by compression, and a contact pressed to the weld
pressure holds with the strength of the material itself (the Sirono tensile branch). The default, 3 kPa, is the
project's parameter set, calibrated on one lab fact: the 0.2 m/s aggregate bounces, so its contact must not weld
(docs/VALIDATION.md); inf never welds.

The decision depends only on the pair (t_n, the weld test and v_ij . r_ij are symmetric in i, j), so the two
particles of a pair take the same one: momentum stays exactly conserved, and the results stay the same on any
rank count. A wall's images are the other body of their pairs: a free-slip wall under this effect is the
symmetry plane of a head-on collision of two equal bodies (seed 5.1.1), and equals that two-body run.

Surface attraction (`[contact] adhesion = "potential"`, docs/PHYSICS.md: the surface attraction): every
interface pair within the support, whatever the gate decides, also feels the pair potential of
`mpisph.physics.adhesion`, whose depth is the work of separation W_ij per unit area of contact:

  dv_i/dt += m_j s e,  dv_j/dt -= m_i s e,  s = c W_ij psi'(q) / (rho_i rho_j h_ij^(d+2)),  e = (x_i - x_j)/r

(c = c_d / S(h/dx), so that a flat cubic interface holds W per area at the scene's h/dx).

It is conservative: the energy W A a contact of area A gains on approach is paid back on separation, and what
keeps two bodies together is what the collision dissipated in between. With "bond" (the default) W is the
interface bond's, which needs effects.damage.

`contact_pairs` (a stage array) counts, for each owned row, its interface pairs within the kernel support in the
last evaluation. It is exported as `interface_pairs` (`Effect.exports`): the two-body bounce diagnostic's contact,
and an output array of the snapshots.
"""
from __future__ import annotations

import math
import warnings

from numba import njit

from ..fieldspec import FieldSpec
from ..errors import ConfigError
from ..materials import EOS, EOS_KINDS
from ..errors import SceneWarning
from .base import IRHO, MAT, P, PARAMS, TABLE, WALL_OF, WALL_TAB, Build, Effect, Export
from .base import M as MASS
from .compose import term
from ..physics import adhesion
from .damage import bonded

SIRONO = EOS_KINDS["sirono"]

#: `[contact] adhesion`: how a work of separation acts between bodies
ADHESION = ("bond", "potential")


def attracts(scene) -> bool:
    """Whether a scene's bodies feel the surface attraction: `[contact] adhesion = "potential"` and a material with
    a work of separation."""
    return scene.get("contact", {}).get("adhesion") == "potential" and any(
        m.get("work_of_separation") is not None for m in scene["materials"].values())


def potential_normalisation(scene) -> float:
    """c_d / S(h/dx): the surface attraction's constant, so that a flat cubic interface holds W per area
    (`mpisph.physics.adhesion.flat_lattice_sum`)."""
    dim = scene["scene"]["dim"]
    return adhesion.NORMALISATION[dim] / adhesion.flat_lattice_sum(dim, scene["numerics"]["h_over_dx"])


def interface_test(effect, b: Build):
    """njit (i, j, st) -> the wall index of j (-1 for a particle) where (i, j) is an interface pair (a particle of
    another piece, or the image of a wall that is not adhesive), else -2: the one test of the gate and the surface
    attraction."""
    PIECE = b.at["piece"]

    @njit(inline="always")
    def interface_wall(i, j, st):
        piece, wall_of, wall_tab = st[PIECE], st[WALL_OF], st[WALL_TAB]
        wk = wall_of[j] if j < wall_of.shape[0] else -1
        if wk < 0:
            if piece[i] == piece[j]:
                return -2
        elif wall_tab[wk, 2] != 0.0:
            return -2  # an adhesive wall is welded from the start: no interface
        return wk
    return effect.compiled(b, interface_wall)


class Contact(Effect):
    def options(self, scene):
        extra = ("bond",) if bonded(scene) else (("potential", len(scene["materials"])) if attracts(scene) else ())
        return (True, bool(scene["effects"]["solid_stress"])) + extra

    def values(self, scene):
        """weld_pressure (Pa); with the surface attraction then its normalisation c_d / S(h/dx) and the W_ij matrix
        (J/m^2) row by row (`mpisph.physics.adhesion`)."""
        w = (float(scene["contact"]["weld_pressure"]),)
        if attracts(scene):
            w += (potential_normalisation(scene),)
            w += tuple(float(v) for v in adhesion.pair_work(list(scene["materials"].values())).ravel())
        return w

    def stages(self, opts):
        return ("contact",)

    def reads_for(self, opts):
        return ("piece", "p_peak", "contact_pairs") + (("Slim",) if opts[1] else ()) + (
            ("bond_damage", "bond_open", "bond_open_pairs", "bond_band_pairs", "bond_wall_pairs") if "bond" in opts
            else ())

    def ghost_fields_for(self, opts):
        return self.ghost_fields + (("bond_damage", "bond_open") if "bond" in opts else ())

    def resolve(self, table, dim):
        if table["adhesion"] not in ADHESION:
            raise ConfigError(f"contact.adhesion = {table['adhesion']!r}: allowed {', '.join(map(repr, ADHESION))} "
                              "(the interface bond, or the surface attraction)")
        return table

    def check_off(self, scene):
        for k, w in enumerate(scene["walls"]):
            if w["cohesion"] > 0.0:
                raise ConfigError(f"walls[{k}].cohesion = {w['cohesion']!r}: the welded contact's tangential hold "
                                  "needs effects.contact = true (welding); allowed 0 here")

    def check(self, scene):
        walls = [w for w in scene["walls"] if not w["adhesion"]]
        if len(scene["bodies"]) < 2 and not walls:
            warnings.warn("effects.contact = true: one body and no wall with adhesion = false: nothing to be in "
                          "contact with (the effect does no work)", SceneWarning, stacklevel=2)
        for k, w in enumerate(scene["walls"]):
            for key, what in (("friction", "Coulomb friction"), ("cohesion", "the welded contact's tangential hold")):
                if w[key] > 0.0 and (w["adhesion"] or not w["slip"]):
                    raise ConfigError(f"walls[{k}].{key} = {w[key]!r}: {what} acts on a free-slip, non-adhesive wall "
                                      "(slip = true, adhesion = false); allowed 0 here")
            if w["cohesion"] > 0.0 and not math.isfinite(scene["contact"]["weld_pressure"]):
                raise ConfigError(f"walls[{k}].cohesion = {w['cohesion']!r}: it holds welded particles, and "
                                  "contact.weld_pressure = inf never welds; allowed 0 here (or a finite weld_pressure)")
        mode = scene["contact"]["adhesion"]
        if mode == "potential" and not attracts(scene):
            raise ConfigError("contact.adhesion = 'potential': needs a material with work_of_separation (J/m^2, > 0)")
        pw = scene["contact"]["weld_pressure"]
        if not pw > 0.0:
            raise ConfigError(f"contact.weld_pressure = {pw!r}: allowed a pressure > 0 Pa (inf: never welds)")

    def prepare(self, b: Build):
        PK = b.at["p_peak"]

        @term
        def prepare(i, st):
            pk, pres = st[PK], st[P]
            if pres[i] > pk[i]:
                pk[i] = pres[i]
        return self.compiled(b, prepare)

    def row(self, b: Build):
        CNT = b.at["contact_pairs"]
        if "bond" in b.options["contact"]:
            OPN, BND, WLL = b.at["bond_open_pairs"], b.at["bond_band_pairs"], b.at["bond_wall_pairs"]

            @term
            def row(i, st, sc, counters):
                st[CNT][i] = 0.0
                st[OPN][i] = 0.0
                st[BND][i] = 0.0
                st[WLL][i] = 0.0
            return self.compiled(b, row, "_bond")

        @term
        def row(i, st, sc, counters):
            st[CNT][i] = 0.0
        return self.compiled(b, row)

    def pair_gate(self, b: Build):
        DIM = b.dim
        solid = b.options["contact"][1]
        PIECE, PK, CNT, PW = b.at["piece"], b.at["p_peak"], b.at["contact_pairs"], b.par["contact"]
        SL = b.at["Slim"] if solid else -1
        BOND = "bond" in b.options["contact"]
        BD = b.at["bond_damage"] if BOND else -1
        BO = b.at["bond_open"] if BOND else -1
        OPN = b.at["bond_open_pairs"] if BOND else -1
        BND = b.at["bond_band_pairs"] if BOND else -1
        WLL = b.at["bond_wall_pairs"] if BOND else -1

        if solid:
            @njit(inline="always")
            def deviatoric_normal(i, j, dx, r2, st):
                Sl = st[SL]
                s = 0.0
                for a in range(DIM):
                    for c in range(DIM):
                        s += dx[a] * dx[c] * (Sl[i, a, c] + Sl[j, a, c])
                return s / r2
        else:
            @njit(inline="always")
            def deviatoric_normal(i, j, dx, r2, st):
                return 0.0
        self.compiled(b, deviatoric_normal, variant=str(int(solid)))

        @njit(inline="always")
        def welded(i, j, st):
            pk, mat, table = st[PK], st[MAT], st[TABLE]
            por_i, por_j = table[mat[i], EOS] == SIRONO, table[mat[j], EOS] == SIRONO
            p_i = pk[i] if por_i or not por_j else math.inf  # the porous side decides a dust-glass pair
            p_j = pk[j] if por_j or not por_i else math.inf
            return min(p_i, p_j) >= st[PARAMS][PW]
        self.compiled(b, welded)

        interface_wall = interface_test(self, b)

        @term
        def gate(i, j, vr, dx, r2, st):
            wk = interface_wall(i, j, st)
            if wk == -2:
                return 2  # a pair of one body, or an adhesive wall's image
            piece = st[PIECE]
            cnt = st[CNT]
            cnt[i] += 1.0
            cnt[j] += 1.0  # a wall image's count is never read
            if BOND:
                bd, opn = st[BD], st[OPN]
                if bd[j] >= 1.0:  # partners whose band has failed: the interface is open beside them
                    opn[i] += 1.0
                if bd[i] >= 1.0:
                    opn[j] += 1.0
                mat, table = st[MAT], st[TABLE]  # the band side: one per interface (docs/PHYSICS.md)
                por_i = table[mat[i], EOS] == SIRONO
                if wk >= 0:
                    st[WLL][i] += 1.0
                else:
                    por_j = table[mat[j], EOS] == SIRONO
                    if por_i and (piece[i] < piece[j] or not por_j):
                        st[BND][i] += 1.0
                    elif por_j and (piece[j] < piece[i] or not por_i):
                        st[BND][j] += 1.0
            if welded(i, j, st):
                return 2
            pres = st[P]
            tn = deviatoric_normal(i, j, dx, r2, st) - (pres[i] + pres[j])  # 2 t_n
            if tn <= 0.0:
                return 2
            if BOND:
                bd, bo = st[BD], st[BO]
                if bd[i] < 1.0 and bd[j] < 1.0 and bo[i] == 0.0 and bo[j] == 0.0:
                    return 2  # a bonded interface holds in tension too, up to its band's strength
            return 1 if vr < 0.0 else 0
        return self.compiled(b, gate)

    def interface_pair(self, b: Build):
        opts = b.options["contact"]
        if "potential" not in opts:
            return None
        DIM, PW = b.dim, b.par["contact"]
        NM = opts[opts.index("potential") + 1]
        HP = DIM + 2
        interface_wall = interface_test(self, b)

        @term
        def interface_pair(i, j, r, hij, dx, st, accsi, accs):
            if interface_wall(i, j, st) == -2:
                return
            mat, irho, m = st[MAT], st[IRHO], st[MASS]
            par = st[PARAMS]
            wij = par[PW + 2 + mat[i] * NM + mat[j]]
            if wij == 0.0:
                return
            s = par[PW + 1] * wij * adhesion.dpsi(r / hij) * (irho[i] * irho[j]) / (hij ** HP * r)
            si, sj = m[j] * s, m[i] * s
            for a in range(DIM):
                accsi[0, a] += si * dx[a]
                accs[j, 0, a] -= sj * dx[a]
        return self.compiled(b, interface_pair)


#: the fields this effect introduces
SPECS = (
    FieldSpec("p_peak", "scalar", "float64", "Pa", "largest pressure the particle has had (the weld record)"),
)

#: what the rest of the code may read of it (by exported name)
EXPORTS = (
    Export(FieldSpec("interface_pairs", "scalar", "float64", "1",
                     "interface pairs of the particle within the kernel support in the step's last evaluation (a "
                     "particle of another body, or a wall image; output only)"), array="contact_pairs"),
)

EFFECT = Contact("contact", __doc__.splitlines()[0], field_specs=SPECS, params={"weld_pressure": 3.0e3, "adhesion": "bond"},
                 fields=("piece", "p_peak"),
                 stage_arrays={"contact_pairs": "scalar", "bond_open_pairs": "scalar", "bond_band_pairs": "scalar",
                               "bond_wall_pairs": "scalar"}, ghost_fields=("p_peak",),
                 reads_walls=True, exports=EXPORTS)
