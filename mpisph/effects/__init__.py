"""The effect registry: one ordered tuple of effects from which the run is built.

Every physical term a scene can switch on is one module in this package, holding one `Effect`. An effect
declares

- its scene key `effects.<name>` (a bool, or one of `choices`) and its own table `[<name>]` of parameters with
  defaults (`params`), which the scene schema is derived from;
- `options(scene)`: its compile-time constants (hashable), which become part of the pipeline's `Options`;
- `field_specs`: the fields it introduces (`mpisph.fieldspec.FieldSpec`: shape, dtype, unit), which join
  `mpisph.solver.particles.FIELDS`; a field's shape also sets its wall-mirror rule (a scalar is copied, a vector and a
  tensor are reflected);
- `fields` (per-particle, allocated and migrated), `integrated` (advanced by the integrator, each with its rate:
  the core's for x, v, rho and S, else the stage array named in `rates`), `stage_arrays`
  (scratch per evaluation, one row per owned + ghost row) and what its pair terms read on ghost rows:
  `ghost_fields` (particle fields as they are) and `ghost_arrays` (stage arrays that `prepare` computes). Each
  evaluation runs `prepare` on the owned rows only, then sends both to the ghosts in one message (and mirrors
  them on the walls' images); the halo fields it produces in a stage before the pairs go in `halo`;
- numba factories for its terms, each called with a `Build` (the constants of the composed loop) and returning
  an njit function, or None where the effect has no such term:
    `eos_state(i, st) -> (rho0p, K)`               the EOS's state (porosity)
    `before_pairs(n_own, st)`                      a stage over the owned rows (then a halo refresh)
    `prepare(i, st)`                               each owned row, before the pair loop (EOS-side work)
    `row(i, st, sc, counters)`                     every row (owned, ghost, wall image) before the pairs, sc its
                                                   own scratch row (reset it)
    `kinematic_pair(i, j, ck, vol_i, vol_j, dv, gw, st, sci, sc, Gsi, Gs)`   velocity-gradient terms (rates and
                                                   strain pass)
    `pair(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sci, sc, accsi, accs)`   momentum and other pair terms
                                                   (rates); wr = W(r, h_ij) where an effect `needs_w`, else 0
  The pair terms see each pair once (i the lower id; `mpisph.solver.pair_loop`) and add to both particles: to i's own
  sums, sink ck / sk of Gsi (sinks, d, d) and accsi (sinks, d), and its scratch row sci (slots), and to sink 0 of
  j's rows of the per-row sums Gs (n, sinks, d, d), accs (n, sinks, d) and scratch sc (n, slots): a momentum term
  with opposite signs and the partner's mass, a kinematic one with the partner's volume. (i's sums are its rows,
  held in buffers of their own for its turn, which do not alias the partners' rows.)
    `pair_gate(i, j, vr, dx, r2, st) -> 0|1|2`     which of a pair's terms count (contact between bodies)
    `interface_pair(i, j, r, hij, dx, st, accsi, accs)`   a momentum term of every pair within the support,
                                                   whatever the gate decides (the surface attraction)
    `correct(i, st, sc, Gs, drs, counters)`        after the pairs (rates; sc, Gs, drs the row's own): corrects
                                                   the summed velocity gradient Gs[0] and continuity drs[0]
                                                   (tensorial correction)
    `kinematic_correct(...)`                       the same in the strain pass
    `kinematic_finish(i, st, sc, G, out)`          after the pairs (rates and strain pass), out = (drho, dS)
    `finish(i, st, sc, acc, out)`                  after the pairs (rates), out = (dxdt, dvdt, mu_max)
  each compiled with `compiled(b, fn)`, which derives its numba cache id from the effect, the term and the build;
- Python hooks: `resolve(table, dim)` (its parameter table, completed), `check(scene)` (combinations it needs),
  `initialise(p, hooks)` (its fields of new particles), `commit(q, hooks, opts)` (after a step), `dt_limit(p,
  rates, table, opts)` (its limit on the time step, taken with the core's by `mpisph.solver.timestep`); the hooks
  get what they need handed down (`Hooks`: the scene, the material table, the effect's counters, a random field
  of position), never the simulation;
- `counters`: the names of the event counts it reports (summary.json's safeguards); its hooks add to
  `hooks.counts`;
- `exports` (`Export`): the per-particle quantities the rest of the code may read of it, each a stage array or a
  quantity derived from an evaluation, with its unit and description: diagnostics ask for them by exported name
  and the snapshot writer takes them all (`mpisph.effects.exports`);
- `after`: the effects whose stage data its terms need computed before them (e.g. a term reading the limited
  deviator `Slim` after plasticity's `prepare` limited it); they must come earlier in `REGISTRY`, which
  `check_order` checks when the loop is built (`enabled`).

Nothing outside this package names an effect: the integrator, the wall mirrors, the time step, the summary, the
diagnostics and the output read these declarations.

The pair loop (`mpisph.solver.pair_loop`) is one skeleton that calls the composition of the enabled effects' terms in
registry order; an effect that is off is not part of the composition (its code does not exist in the
compiled loop, and its fields are not allocated). `st` is the tuple of arrays the loop reads: the core arrays
at the fixed indices `CORE` below, then the arrays the enabled effects name in `reads`, at the indices
`Build.at[name]`; `sc` is a float scratch row per row in which each effect owns `scratch` slots starting at
`Build.sc[name]`; `params` (`st[PARAMS]`) holds the effects' scalar parameters from `values(scene)` at
`Build.par[name]`.

To add an effect: write its module with an `EFFECT = Effect(...)` (or subclass) and add it to `REGISTRY`.
Tests may add one for a while with `registered(effect)`.
"""
from __future__ import annotations

import contextlib

from .base import (C, CORE, H, INDEX, IRHO, M, MAT, OFFSETS, P, PARAMS, RHO, TABLE, V, VOL,  # noqa: F401
                   SEQ, UP_IDX, UP_OFF, WALL_OF, WALL_TAB, X, Build, Effect, Export, Hooks)


def _registry():
    from . import (artificial_stress, contact, damage, gravity, plasticity, porosity, solid_stress,
                   tensorial_correction, variable_h, viscosity, xsph)
    return [porosity.EFFECT, solid_stress.EFFECT, plasticity.EFFECT,
            damage.EFFECT,  # after the porosity and plasticity commits, which add to its work
            tensorial_correction.EFFECT,
            viscosity.EFFECT, artificial_stress.EFFECT, xsph.EFFECT, gravity.EFFECT, contact.EFFECT,
            variable_h.EFFECT]  # variable_h last: its commit reads the density the others committed


#: the effects, in the order their terms run (one line per effect)
REGISTRY: list[Effect] = _registry()


def check_order(registry=None) -> None:
    """Raise ValueError (one line) where an effect of `registry` (default `REGISTRY`) comes before an effect it
    names in `after`, or names one that is not in the registry."""
    registry = REGISTRY if registry is None else list(registry)
    place = {e.name: k for k, e in enumerate(registry)}
    for k, e in enumerate(registry):
        for name in e.after:
            if name not in place:
                raise ValueError(f"effect {e.name!r}: after = {e.after!r} names {name!r}, not in the registry "
                                 f"(allowed: {', '.join(x.name for x in registry if x is not e)})")
            if place[name] > k:
                raise ValueError(f"effect {e.name!r} needs the stage data of {name!r} before it (after = "
                                 f"{e.after!r}) but comes before it in the registry: move {e.name!r} after "
                                 f"{name!r}")


def enabled(scene: dict) -> list:
    """(Effect, options) of the effects `scene` enables, in registry order, once the order is checked against
    the effects' `after` (`check_order`): what the loop is built from (`mpisph.solver.pipeline.build`)."""
    check_order()
    return [(e, e.options(scene)) for e in REGISTRY if e.enabled(scene)]


def by_name(name: str) -> Effect:
    for e in REGISTRY:
        if e.name == name:
            return e
    raise KeyError(name)


@contextlib.contextmanager
def registered(effect: Effect):
    """Add `effect` to the end of the registry for the duration of a `with` block (tests); its fields join
    `mpisph.solver.particles.FIELDS` with it, as every registered effect's do."""
    REGISTRY.append(effect)
    try:
        check_order()
        yield effect
    finally:
        REGISTRY.remove(effect)


check_order()  # the registry as it is written


def check_effects(scene: dict) -> None:
    """Each effect's combination checks: `check` when it is on, `check_off` when it is off."""
    for e in REGISTRY:
        if e.enabled(scene):
            e.check(scene)
        else:
            e.check_off(scene)
