"""What the effects let the rest of the code read: each effect's `exports` (`mpisph.effects.base.Export`), by
exported name. Diagnostics ask for a quantity by that name (`values`), never by the effect or its stage array; the
snapshot writer takes every enabled effect's exports of an evaluation (`arrays`). One declaration serves both.

An exported quantity belongs to one evaluation (its values are those the last evaluation's terms computed) and
to the owned rows; it is output, not state: a resumed run recomputes it (`names` lists what a reader skips).
"""
from __future__ import annotations

import numpy as np

from .. import effects


def declared() -> dict:
    """exported name -> (Effect, Export) over the whole registry; raises ValueError where two effects export one
    name."""
    out = {}
    for e in effects.REGISTRY:
        for x in e.exports:
            if x.spec.name in out:
                raise ValueError(f"exported name {x.spec.name!r}: declared by effects {out[x.spec.name][0].name!r} "
                                 f"and {e.name!r}; allowed one effect per name")
            out[x.spec.name] = (e, x)
    return out


def names() -> tuple[str, ...]:
    """Every name an effect of the registry exports (a snapshot's output-only arrays among them)."""
    return tuple(declared())


def available(pl) -> dict:
    """exported name -> Export of the effects the pipeline `pl` enables."""
    on = {e.name for e, _ in pl.effect_options()}
    return {k: x for k, (e, x) in declared().items() if e.name in on}


def provider(name: str) -> str:
    """The name of the effect that exports `name` (for a message: 'effects.<it> = true'); KeyError if none."""
    return declared()[name][0].name


def values(name: str, pl, ev, n: int):
    """The exported quantity `name` of the evaluation `ev` (`mpisph.solver.local_solver.Evaluation`, its `arrays` by name) for
    the first `n` (owned) rows, as the spec's dtype; None when there is no evaluation yet. Raises KeyError with a
    one-line message when no enabled effect of `pl` exports `name`."""
    x = available(pl).get(name)
    if x is None:
        who = declared().get(name)
        hint = f"needs effects.{who[0].name} = true" if who else f"allowed: {', '.join(names()) or 'none'}"
        raise KeyError(f"exported quantity {name!r}: not exported by the enabled effects ({hint})")
    if ev is None:
        return None
    if x.array:
        a = ev.arrays[x.array][:n]
    else:
        a = x.derive(ev.arrays, n)
    return np.ascontiguousarray(a, dtype=x.spec.dtype)


def arrays(pl, ev, n: int) -> dict:
    """{exported name: values} of every export of the effects `pl` enables, for the evaluation `ev` and the
    first `n` (owned) rows: what a snapshot writes beside the particles' fields ({} before any evaluation)."""
    if ev is None:
        return {}
    return {k: values(k, pl, ev, n) for k in available(pl)}
