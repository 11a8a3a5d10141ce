"""Plasticity: von Mises limiting of the deviatoric stress by the shear strength Y(phi) (docs/PHYSICS.md: the Sirono model).

In every stage the pair terms read S limited to |S| <= Y (`limit_deviator` on the stage copy `Slim`); after each
step the integrated S itself is limited (`limit_all`), counted in summary.json's `von_mises_limited`.

With the damage effect on (compile-time option "damage") both limit by Y_eff = (1 - D) Y (`damaged_shear_strength`,
`plasticity.limit_all_damaged`, which also adds the deviatoric work removed in tension to the damage work). The
interface bond's lower factor (field `strength`) is the tensile branch's only: a bonded interface under load is
no weaker in shear than the material (docs/PHYSICS.md: the interface bond).
"""
from __future__ import annotations


from .. import materials as MT
from ..errors import ConfigError
from ..physics import plasticity
from ..physics.plasticity import limit_deviator
from ..physics.strength import damaged_shear_strength, shear_strength
from .base import MAT, RHO, TABLE, Build, Effect
from .compose import term
from .porosity import damage_on, damaged


class Plasticity(Effect):
    def options(self, scene):
        return (True, "damage") if damage_on(scene) else (True,)

    def reads_for(self, opts):
        return self.reads + (("damage",) if damaged(opts) else ())

    def check(self, scene):
        if not scene["effects"]["solid_stress"]:
            raise ConfigError("effects.plasticity = true: needs effects.solid_stress = true (von Mises acts on S)")
        if not any(m["shear_model"] != "none" for m in scene["materials"].values()):
            raise ConfigError("effects.plasticity = true: needs a material with a strength model "
                              "(shear_model other than 'none')")

    def stages(self, opts):
        return ("von_mises",)

    def prepare(self, b: Build):
        DIM, SL = b.dim, b.at["Slim"]
        if damaged(b.options["plasticity"]):
            DMG = b.at["damage"]

            @term
            def prepare(i, st):
                table, mat, rho, Sl = st[TABLE], st[MAT], st[RHO], st[SL]
                row = table[mat[i]]
                if row[MT.SHEAR_MODEL] >= 0.0:
                    y = damaged_shear_strength(rho[i] / row[MT.RHO0], row, 1.0 - st[DMG][i])
                    limit_deviator(Sl, i, y, int(row[MT.LIMITER]), DIM)
            return self.compiled(b, prepare, "_damaged")

        @term
        def prepare(i, st):
            table, mat, rho, Sl = st[TABLE], st[MAT], st[RHO], st[SL]
            row = table[mat[i]]
            if row[MT.SHEAR_MODEL] >= 0.0:
                y = shear_strength(rho[i] / row[MT.RHO0], row)
                limit_deviator(Sl, i, y, int(row[MT.LIMITER]), DIM)
        return self.compiled(b, prepare)

    def commit(self, q, hooks, opts):
        if damaged(opts):
            hooks.counts[0] += plasticity.limit_all_damaged(q.n_local, q.mat, q.rho, q.rho0p, q.K, q.S,
                                                                     q.damage, q.damage_work, hooks.table, q.dim)
            return
        hooks.counts[0] += plasticity.limit_all(q.n_local, q.mat, q.rho, q.S, hooks.table, q.dim)


EFFECT = Plasticity("plasticity", __doc__.splitlines()[0], reads=("Slim",), counters=("von_mises_limited",),
                    after=("solid_stress",))  # its prepare limits the Slim that solid_stress's copied from S
