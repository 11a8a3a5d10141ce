"""Damage: tensile failure that costs a fracture energy G_f per crack area (docs/PHYSICS.md: tensile damage).

Per particle it keeps the damage D (0..1) and the inelastic work done in tension omega (J/m^3); after every step,
after the Sirono and von Mises commits (which add to omega: `sirono.commit_all_damaged`,
`plasticity.limit_all_damaged`), D = 1 - sqrt(1 - omega / g) with g = G_f / (b h) the energy a crack band of width
b h must dissipate (`mpisph.physics.damage`). Through the compile-time option "damage" of the porosity and
plasticity effects the Sirono tensile branch reads the strength factor f (field `strength`: T_eff = f T, stage
pressure and commit) and von Mises reads Y_eff = (1 - D) Y; compression is untouched. f = 1 - D, except in an
interface band (option "bond": a Sirono material with a work of separation, and the contact effect on), where
`damage.update_bonds` lowers it and takes the band's tensile work for the bond (docs/PHYSICS.md: the interface
bond). With the effect off no particle has the fields and nothing reads them.

Parameters: materials.<name>.fracture_energy G_f (J/m^2, every Sirono material); [damage] band_width b (the band
width in smoothing lengths, w = b h), snap_back_margin m (eps_f >= m |T| / K where the band is too wide) and
criterion ("mean": the Sirono tensile branch on the mean stress softens; "principal": the largest principal stress
of -p I + S is capped at (1 - D) |T| and opens the band normal to it, `damage.commit_all_principal`).
Bond parameters: materials.<name>.work_of_separation W (J/m^2), [damage] interface_band_width (in h) and
interface_strength (the band's peak as a fraction of |T|).
With the energy ledger (option "ledger") each particle also tallies the energy it has dissipated in tension, in J:
damage_energy (its crack band) and bond_energy (its interface band), sum of V dw over the commits
(`damage.tally_tensile_energy`); the ledger reports their sums apart from compaction and shear flow.
Counters: damage_failed (particles that reached D = 1, once each), damage_snap_back_guarded (particles whose
damage started with the guard's larger g: they over-dissipate), interface_bonds_opened (band particles whose bond
reached 1).
"""
from __future__ import annotations

import math

from ..errors import ConfigError
from ..fieldspec import FieldSpec
from ..physics import damage
from .base import Effect


def bonded(scene) -> bool:
    """Whether a scene's interfaces bond (docs/PHYSICS.md: the interface bond): the damage and contact effects on,
    `[contact] adhesion = "bond"` and a Sirono material with a work of separation."""
    eff = scene["effects"]
    if scene.get("contact", {}).get("adhesion", "bond") != "bond":
        return False
    return bool(eff.get("damage") and eff.get("contact")) and any(
        m["eos"] == "sirono" and m.get("work_of_separation") is not None for m in scene["materials"].values())


BOND_FIELDS = ("bond_damage", "bond_open", "bond_work")
#: the energy ledger's tallies (`diagnostics.energy_ledger`): the energy dissipated in tension, per particle (J),
#: by the crack band and (with the interface bond) by the interface band
TALLY_FIELDS = ("damage_energy", "bond_energy")


#: the interface band's width in smoothing lengths, w = b h (docs/ACCURACY.md: the interface bond)
INTERFACE_BAND_WIDTH = 1.2


class Damage(Effect):
    def options(self, scene):
        """(True,), then "bond" where the interfaces bond, "ledger" where the energy ledger tallies the energy
        dissipated in tension (fields damage_energy, and bond_energy with "bond")."""
        return ((True,) + (("bond",) if bonded(scene) else ())
                + (("ledger",) if scene["diagnostics"]["energy_ledger"] else ()))

    def fields_for(self, opts):
        bond, ledger = "bond" in opts, "ledger" in opts
        return (self.fields + (BOND_FIELDS if bond else ()) + (("damage_mark",) if bond or ledger else ())
                + (TALLY_FIELDS[:2 if bond else 1] if ledger else ()))

    def values(self, scene):
        return ()

    def check_off(self, scene):
        if scene["effects"].get("contact") and scene.get("contact", {}).get("adhesion") == "potential":
            return  # the surface attraction needs no damage
        for name, m in scene["materials"].items():
            if m.get("work_of_separation") is not None:
                raise ConfigError(f"materials.{name}.work_of_separation = {m['work_of_separation']!r}: needs "
                                  "effects.damage = true (an interface band fails as a crack band does) or "
                                  "contact.adhesion = 'potential' (the surface attraction)")

    def check(self, scene):
        eff = scene["effects"]
        if not eff["porosity"]:
            raise ConfigError("effects.damage = true: needs effects.porosity = true (the damage softens the Sirono "
                              "tensile branch)")
        if not eff["plasticity"]:
            raise ConfigError("effects.damage = true: needs effects.plasticity = true (a damaged particle loses its "
                              "shear strength through von Mises, Y_eff = (1 - D) Y)")
        for name, m in scene["materials"].items():
            if m["eos"] != "sirono":
                continue
            if m.get("fracture_energy") is None:
                raise ConfigError(f"materials.{name}.fracture_energy: effects.damage = true needs the fracture "
                                  "energy G_f (J/m^2, a finite number > 0) of every sirono material")
            if m["shear_model"] == "none":
                raise ConfigError(f"materials.{name}.shear_model = 'none': effects.damage = true needs a shear "
                                  "strength model (a damaged particle must lose its shear strength: Y_eff = (1-D) Y)")
        margin = scene["damage"]["snap_back_margin"]
        if not (math.isfinite(margin) and margin >= 1.0):
            raise ConfigError(f"damage.snap_back_margin = {margin!r}: allowed a finite number >= 1 (eps_f >= margin x "
                              "the elastic strain at the peak)")
        crit = scene["damage"]["criterion"]
        if crit not in damage.CRITERIA:
            raise ConfigError(f"damage.criterion = {crit!r}: allowed {', '.join(map(repr, damage.CRITERIA))} (the "
                              "Sirono mean-stress branch, or the largest principal stress)")
        ratio = scene["damage"]["interface_strength"]
        if not (math.isfinite(ratio) and ratio <= 1.0):
            raise ConfigError(f"damage.interface_strength = {ratio!r}: allowed 0 < ratio <= 1 (the interface band's "
                              "peak strength as a fraction of the material's |T(phi)|)")
        for key in ("band_width", "interface_band_width"):
            if not math.isfinite(scene["damage"][key]):
                raise ConfigError(f"damage.{key} = {scene['damage'][key]!r}: must be finite (> 0, in h)")
        for name, m in scene["materials"].items():
            if m.get("work_of_separation") is not None and not eff["contact"]:
                raise ConfigError(f"materials.{name}.work_of_separation = {m['work_of_separation']!r}: needs "
                                  "effects.contact = true (the work opens an interface between bodies)")

    def initialise(self, p, hooks):
        p.strength[:] = 1.0

    def commit(self, q, hooks, opts):
        par = hooks.scene["damage"]
        n, margin = q.n_local, float(par["snap_back_margin"])
        bond, ledger = "bond" in opts, "ledger" in opts
        if ledger:  # the work and its mark as they were before the interface band takes its share
            before, mark = q.damage_work, q.damage_mark
            if bond:  # update_bonds moves the band's share and resets the mark: keep copies
                before, mark = before[:n].copy(), mark[:n].copy()
        if bond:  # the interface band's work first, so that the bulk damage below never sees it
            damage.update_bonds(n, q.mat, q.h, q.rho, q.K, q.damage_work, q.damage_mark,
                                hooks.stage("bond_band_pairs"), hooks.stage("bond_wall_pairs"),
                                hooks.stage("bond_open_pairs"), q.bond_damage, q.bond_open, q.bond_work, q.damage,
                                q.strength, hooks.table, float(par["interface_band_width"]),
                                float(par["interface_strength"]), margin, hooks.counts)
        damage.update_all(n, q.mat, q.h, q.rho, q.K, q.damage, q.damage_work, q.strength, hooks.table,
                          float(par["band_width"]), margin, hooks.counts)
        if ledger:
            damage.tally_tensile_energy(n, q.m, q.rho, q.damage_work, before, mark, q.damage_mark, q.damage_energy,
                                        q.bond_energy if bond else q.damage_energy, bond)


#: the fields this effect introduces
SPECS = (
    FieldSpec("damage", "scalar", "float64", "1", "tensile damage D (0 intact, 1 failed); strength factor 1 - D"),
    FieldSpec("damage_work", "scalar", "float64", "J/m^3", "inelastic work done in tension (drives the damage)"),
    FieldSpec("strength", "scalar", "float64", "1", "strength factor f = 1 - max(D, bond damage) that the tensile "
              "branch and von Mises read"),
    FieldSpec("bond_damage", "scalar", "float64", "1", "damage of the interface bond the particle belongs to (0 "
              "bonded, 1 open; 0 away from every contact)"),
    FieldSpec("bond_open", "scalar", "float64", "1", "1 where a particle's interface partner has failed: its interface "
              "pairs are open (0 otherwise)"),
    FieldSpec("bond_work", "scalar", "float64", "J/m^3", "inelastic tensile work done in an interface band (drives "
              "the bond damage)"),
    FieldSpec("damage_mark", "scalar", "float64", "J/m^3", "damage_work at the last commit (what the work of a step "
              "is told apart by: the interface band's share, the energy ledger's tallies)"),
    FieldSpec("damage_energy", "scalar", "float64", "J", "energy dissipated in tension by the particle's crack band, "
              "sum of V d(damage_work) over the commits (with the energy ledger)"),
    FieldSpec("bond_energy", "scalar", "float64", "J", "energy dissipated in tension by the particle's interface band, "
              "sum of V d(bond_work) over the commits (with the energy ledger and the interface bond)"),
)

EFFECT = Damage("damage", __doc__.splitlines()[0], field_specs=SPECS, fields=("damage", "damage_work", "strength"),
                params={"band_width": 1.0, "snap_back_margin": 2.0, "criterion": "principal",
                        "interface_band_width": INTERFACE_BAND_WIDTH, "interface_strength": 1.0},
                positive=("band_width", "interface_band_width", "interface_strength"), checked=("damage", "damage_work"),
                counters=("damage_failed", "damage_snap_back_guarded", "interface_bonds_opened"),
                bench=(True, {"fracture_energy": 0.01}))
