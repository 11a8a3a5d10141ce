"""Porosity: the modified Sirono model (seed section 3, eq. 7-11; docs/PHYSICS.md: the Sirono model).

Per particle it keeps the stress-free density rho0' (kg/m^3) and the stored bulk modulus K(rho0') (Pa), which the
EOS reads (`eos_state`); after every step the committed update moves rho0' along Sigma(phi) in compressive flow
and T(phi) in tensile flow (`mpisph.physics.sirono.commit_all`). rho_c+ / rho_c- record the extreme densities.

With the damage effect on (compile-time option "damage", `options`), the Sirono tensile branch reads the strength
factor f (field `strength`: 1 - D, lower in an interface band; `mpisph.effects.damage`): a `prepare` term puts
p = clip(K (rho/rho0' - 1), f T, Sigma) into the stage pressure of Sirono rows (`sirono.stage_pressure_f`, after
the core's undamaged value and before any other effect reads it) and the commit uses `sirono.commit_all_damaged` (`[damage] criterion = "mean"`) or
`damage.commit_all_principal` (`"principal"`: the Rankine cap on the largest principal stress, which also moves
S). Off, neither exists in the compiled loops.
"""
from __future__ import annotations


from .. import materials as MT
from ..fieldspec import FieldSpec
from ..errors import ConfigError
from ..physics import sirono
from ..physics.damage import commit_all_principal
from ..physics.sirono import stage_pressure_f
from .base import MAT, P, RHO, TABLE, Build, Effect
from .compose import term


def damaged(opts) -> bool:
    """Whether the options tuple of porosity or plasticity carries the damage switch."""
    return "damage" in tuple(opts)[1:]


def damage_on(scene) -> bool:
    return bool(scene["effects"].get("damage", False))


class Porosity(Effect):
    def check(self, scene):
        if not any(m["eos"] == "sirono" for m in scene["materials"].values()):
            raise ConfigError("effects.porosity = true: needs a material with eos = 'sirono' (a Sigma(phi) curve); "
                              "none given")

    def check_off(self, scene):
        sir = [n for n, m in scene["materials"].items() if m["eos"] == "sirono"]
        if sir:
            raise ConfigError(f"materials.{sir[0]}: eos = 'sirono' needs effects.porosity = true")

    def options(self, scene):
        return (True, "damage") if damage_on(scene) else (True,)

    def stages(self, opts):
        return ("sirono",)

    def reads_for(self, opts):
        return self.reads + (("strength",) if damaged(opts) else ())

    def prepare(self, b: Build):
        if not damaged(b.options["porosity"]):
            return None
        R0P, KK, F = b.at["rho0p"], b.at["K"], b.at["strength"]

        @term
        def prepare(i, st):
            table, mat, rho, pres = st[TABLE], st[MAT], st[RHO], st[P]
            row = table[mat[i]]
            if row[MT.EOS] == sirono.SIRONO:
                pres[i] = stage_pressure_f(rho[i], st[R0P][i], st[KK][i], row, st[F][i])
        return self.compiled(b, prepare)

    def eos_state(self, b: Build):
        R0P, KK = b.at["rho0p"], b.at["K"]

        @term
        def eos_state(i, st):
            rho0p, K = st[R0P], st[KK]
            return rho0p[i], K[i]
        return self.compiled(b, eos_state)

    def initialise(self, p, hooks):
        p.rho0p[:], p.K[:], p.rho_cp[:], p.rho_cm[:] = sirono.initial_state(len(p), p.mat, p.rho, hooks.table)

    def commit(self, q, hooks, opts):
        n = q.n_local
        if damaged(opts) and hooks.scene["damage"]["criterion"] == "principal":
            commit_all_principal(n, q.mat, q.rho, q.rho0p, q.K, q.rho_cp, q.rho_cm, q.S, q.strength, q.damage_work,
                                 hooks.table, q.dim, hooks.counts)
            return
        if damaged(opts):
            sirono.commit_all_damaged(n, q.mat, q.rho, q.rho0p, q.K, q.rho_cp, q.rho_cm, q.strength, q.damage_work,
                                      hooks.table, hooks.counts)
            return
        sirono.commit_all(n, q.mat, q.rho, q.rho0p, q.K, q.rho_cp, q.rho_cm, hooks.table, hooks.counts)


#: the fields this effect introduces
SPECS = (
    FieldSpec("rho0p", "scalar", "float64", "kg/m^3", "Sirono reference density rho0' (stress-free density)"),
    FieldSpec("K", "scalar", "float64", "Pa", "Sirono stored bulk modulus K(rho0')"),
    FieldSpec("rho_cp", "scalar", "float64", "kg/m^3", "largest density reached in compressive flow (diagnostic)"),
    FieldSpec("rho_cm", "scalar", "float64", "kg/m^3", "smallest density reached in tensile flow (diagnostic)"),
)

EFFECT = Porosity("porosity", __doc__.splitlines()[0], field_specs=SPECS, fields=("rho0p", "K", "rho_cp", "rho_cm"),
                  reads=("rho0p", "K"), checked=("rho0p", "K"),
                  counters=("sirono_compressive_flow", "sirono_tensile_flow", "density_floor_clamps", "at_phi2"))
