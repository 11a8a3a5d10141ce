"""From a resolved scene to the solver's pipeline, derived from the effect registry (`mpisph.effects`):
the compiled options, the fields to allocate, the fields the integrator advances, the fields and stage arrays the
pair terms read on ghost rows, where each effect's arrays, scratch and parameters sit, and the scalar parameters
themselves. (The halo fields of an effect's own stage travel with its compiled stage:
`mpisph.solver.pair_loop.make_loops`.)

Only what the scene enables is built: an effect that is off is absent from `Options` (its code is not compiled
in), allocates no field and adds nothing to the halo exchange.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import effects
from ..physics import kernels
from ..fieldspec import SCALAR, is_shape, shape_of
from ..effects import CORE
from ..materials import material_table
from .pair_loop import Options
from .particles import CORE_FIELDS, FIELDS

#: the integrated fields whose rates the core's loops compute (`mpisph.solver.local_solver.Derivatives`)
CORE_RATES = ("x", "v", "rho", "S")
#: the core's stage arrays (one row per particle, computed by `prepare`): p (Pa), c (m/s), 1/rho (m^3/kg), V (m^3)
CORE_STAGE_ARRAYS = {"pressure": SCALAR, "c": SCALAR, "irho": SCALAR, "vol": SCALAR}


@dataclass
class Pipeline:
    options: Options
    fields: tuple[str, ...]  # allocated per-particle fields
    integrated: tuple[str, ...]  # fields advanced by the integrator
    rates: dict  # integrated field of an effect -> the stage array holding its rate (the core's: x, v, rho, S)
    checked: tuple[str, ...]  # fields whose finiteness is checked after each step
    ghost_fields: tuple[str, ...]  # changing particle fields the pair terms read on ghost rows
    ghost_arrays: tuple[str, ...]  # stage arrays the pair terms read on ghost rows (computed by their owners)
    stage_arrays: dict  # name -> a Shape (or its name) or a work buffer's name: scratch arrays of one evaluation
    params: np.ndarray  # the effects' scalar parameters (see Options.par)
    table: np.ndarray
    max_neighbours: int
    rigid_bodies: tuple[int, ...]  # indices of rigid bodies
    stages: tuple[str, ...]  # names of the stages that run, in order, for logs and summary.json

    def effect_options(self):
        """(Effect, options) of the enabled effects in registry order."""
        return [(effects.by_name(n), o) for n, o in self.options.effects]


def build(scene: dict) -> Pipeline:
    dim = scene["scene"]["dim"]
    mats = list(scene["materials"].values())
    table = material_table(mats)
    rigid_ids = tuple(i for i, b in enumerate(scene["bodies"]) if scene["materials"][b["material"]]["rigid"])
    boundary = any(b["boundary_bottom"] > 0 or b["boundary_sides"] > 0 or b["keep_rim"] > 0 for b in scene["bodies"])
    enabled = effects.enabled(scene)  # in registry order, checked against the effects' `after`
    fields = list(CORE_FIELDS)
    integrated = ["x", "v", "rho"]
    checked = []
    ghost_fields = ["x", "v"]
    ghost_arrays = ["pressure", "irho", "vol"]  # the core's pair terms read p_j, 1/rho_j and V_j
    stage_arrays: dict = {}
    rates: dict = {}
    at = {name: i for i, name in enumerate(CORE)}
    sc: dict = {}
    par: dict = {}
    params: list[float] = []
    n_scratch = 0
    stages = ["neighbours", "eos"]
    for e, o in enabled:
        fields += [f for f in e.fields_for(o) if f not in fields]
        integrated += [f for f in e.integrated if f not in integrated]
        checked += [f for f in e.checked if f not in checked]
        ghost_fields += [f for f in e.ghost_fields_for(o) if f not in ghost_fields]
        ghost_arrays += [f for f in e.ghost_arrays if f not in ghost_arrays]
        stage_arrays.update(e.stage_arrays)
        rates.update(e.rates)
        for name in e.reads_for(o):
            if name not in at:
                at[name] = len(at)
        sc[e.name] = n_scratch
        n_scratch += e.scratch
        par[e.name] = len(params)
        params += list(e.values(scene))
        stages += list(e.stages(o))
    if boundary:
        fields.append("boundary")
    if any(b["keep_sponge"] > 0 for b in scene["bodies"]):
        fields.append("sponge_rate")
    if scene["decomposition"]["weights"] == "neighbours":
        fields.append("work")  # migrates with its particle, so the ORB/slab cuts can weigh by work
    if rigid_ids:
        fields.append("body")
        stages.append("rigid")
    if scene["walls"]:
        stages.append("walls")
    ledger = bool(scene["diagnostics"]["energy_ledger"])
    if ledger:  # the power meter's array (`mpisph.solver.power_meter`) and the deviator its shear channel reads
        at["ledger_acc"] = len(at)
        if "Slim" in stage_arrays:
            at.setdefault("Slim", len(at))
    # Coulomb friction at a wall under the contact effect: the push of its images, summed pair by pair
    wall_push = bool(scene["effects"].get("contact")) and any(w["friction"] > 0 or w["cohesion"] > 0
                                                              for w in scene["walls"])
    if wall_push:
        at["wall_acc"] = len(at)
    opts = Options(
        dim=dim,
        kernel=kernels.KERNELS[scene["numerics"]["kernel"]],
        boundary=boundary,
        n_walls=len(scene["walls"]) if (any(not w["adhesion"] or w["alpha"] > 0 for w in scene["walls"])
                                        or any(e.reads_walls for e, _ in enabled)) else 0,
        effects=tuple((e.name, o) for e, o in enabled),
        at=tuple(at.items()), sc=tuple(sc.items()), par=tuple(par.items()), n_scratch=n_scratch, ledger=ledger,
        wall_push=wall_push,
    )
    for name in ghost_arrays:
        kind = CORE_STAGE_ARRAYS.get(name, stage_arrays.get(name))
        if not is_shape(kind):
            raise ValueError(f"ghost array {name!r}: allowed a stage array of one row per particle (scalar, vector "
                             f"or tensor), not {kind!r}")
    for name in integrated:
        if name not in CORE_RATES and name not in rates:
            raise ValueError(f"integrated field {name!r}: no rate (the core's are {', '.join(CORE_RATES)}; an effect "
                             "names the stage array of its own fields' rates in Effect.rates)")
    for name, arr in rates.items():
        kind = stage_arrays.get(arr)
        if not is_shape(kind) or shape_of(kind) != FIELDS[name].shape:
            raise ValueError(f"rate of {name!r}: stage array {arr!r} must be a {FIELDS[name].shape} stage array")
    return Pipeline(opts, tuple(fields), tuple(integrated), rates, tuple(checked), tuple(ghost_fields),
                    tuple(ghost_arrays), stage_arrays,
                    np.asarray(params, dtype=float), table, int(scene["numerics"]["max_neighbours"]), rigid_ids,
                    tuple(stages))


