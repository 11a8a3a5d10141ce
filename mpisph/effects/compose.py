"""Composition of the effects' numba terms: `chain` calls two terms in order, `noop` stands for an absent one.

numba caches a closure on the pickled contents of its cells; a captured dispatcher pickles with a random
per-process id, which would make every composed function miss the cache. `stable` gives each dispatcher an id
derived from what it is (the effect, the term and the build), so the composition is found in the cache by the
next process. The cache folder itself is keyed on the package's sources (`mpisph/__init__.py`).
"""
from __future__ import annotations

import hashlib

from numba import njit

#: the decorator of every term: compiled into the loop that calls it (numba IR inlining, so the state tuple is
#: not passed through a call per pair), and cached
term = njit(cache=True, inline="always")

#: argument count of each kind of term (see mpisph.effects)
ARITY = {"prepare": 2, "row": 4, "correct": 6, "kinematic_correct": 6, "kinematic_pair": 12, "pair": 16,
         "kinematic_finish": 5, "finish": 5, "before_pairs": 2}


#: cache id -> (module, qualified name, code) of the function it was given to: one id, one function
_IDS: dict[str, tuple] = {}


def stable(dispatcher, key: str):
    """Give `dispatcher` a deterministic id built from `key` (see the module docstring); returns it.

    An id names one function: giving it to a different one raises ValueError (numba would load the first one's
    machine code for the second). The effects' ids are derived (`Effect.compiled`). numba pickles a dispatcher
    with its Python function by value, including the njit functions that function calls (transitively); those
    get ids from their module and name here too, before anything could have drawn a random one."""
    f = dispatcher.py_func
    who = (f.__module__, f.__qualname__, f.__code__.co_code)
    uid = "mpisph-" + hashlib.sha256(key.encode()).hexdigest()[:32]
    if _IDS.setdefault(uid, who) != who:
        raise ValueError(f"numba cache id {key!r} given to {f.__module__}.{f.__qualname__} is taken by "
                         f"{_IDS[uid][0]}.{_IDS[uid][1]}")
    _stable_globals(f)
    dispatcher._set_uuid(uid)
    return dispatcher


def _stable_globals(func) -> None:
    from numba.core.dispatcher import Dispatcher
    found = [func.__globals__.get(name) for name in func.__code__.co_names]
    found += [c.cell_contents for c in func.__closure__ or ()]
    for d in found:
        if isinstance(d, Dispatcher) and d.__dict__.get("_MemoMixin__uuid") is None:
            d._set_uuid(f"mpisph-global:{d.py_func.__module__}.{d.py_func.__qualname__}")
            _stable_globals(d.py_func)


def _ident(d) -> str:
    return d._uuid


def noop(kind: str):
    return _NOOPS[kind]


def chain(kind: str, f, g):
    """A term that runs f then g (both of kind `kind`).

    One copy per arity, spelt out: numba's `inline="always"` rejects `*args`, and the chain must be inlined so
    that the state tuple is not passed through a call per pair."""
    n = ARITY[kind]
    if n == 2:
        @term
        def h(a0, a1):
            f(a0, a1)
            g(a0, a1)
    elif n == 4:
        @term
        def h(a0, a1, a2, a3):
            f(a0, a1, a2, a3)
            g(a0, a1, a2, a3)
    elif n == 5:
        @term
        def h(a0, a1, a2, a3, a4):
            f(a0, a1, a2, a3, a4)
            g(a0, a1, a2, a3, a4)
    elif n == 6:
        @term
        def h(a0, a1, a2, a3, a4, a5):
            f(a0, a1, a2, a3, a4, a5)
            g(a0, a1, a2, a3, a4, a5)
    elif n == 12:
        @term
        def h(a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11):
            f(a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11)
            g(a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11)
    elif n == 16:
        @term
        def h(a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13, a14, a15):
            f(a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13, a14, a15)
            g(a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13, a14, a15)
    else:  # pragma: no cover - ARITY lists every kind
        raise ValueError(kind)
    return stable(h, f"chain:{kind}({_ident(f)},{_ident(g)})")


def compose(kind: str, terms: list):
    """The chain of `terms` (njit functions of kind `kind`) in order; the no-op when there is none."""
    out = None
    for t in terms:
        out = t if out is None else chain(kind, out, t)
    return noop(kind) if out is None else out


def _make_noops():
    @term
    def n2(a0, a1):
        pass

    @term
    def n4(a0, a1, a2, a3):
        pass

    @term
    def n5(a0, a1, a2, a3, a4):
        pass

    @term
    def n6(a0, a1, a2, a3, a4, a5):
        pass

    @term
    def n12(a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11):
        pass

    @term
    def n16(a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13, a14, a15):
        pass

    by_arity = {2: n2, 4: n4, 5: n5, 6: n6, 12: n12, 16: n16}
    for n, d in by_arity.items():
        stable(d, f"noop{n}")
    return {kind: by_arity[n] for kind, n in ARITY.items()}


_NOOPS = _make_noops()
