"""Particles as a struct of arrays, and the registry of every per-particle field.

A `Particles` object holds one numpy array per field; the first axis is the particle. The first `n_local`
rows are the particles this rank owns; rows `n_local:` are ghosts (halo copies from other ranks or mirror
images at walls), whose contents are valid only for the fields the domain layer last refreshed.

Which fields exist is decided by the scene's effects (`mpisph.solver.pipeline`): a switched-off effect allocates
nothing. Each effect declares its own fields (`Effect.field_specs`); this module declares the core's. Units are
SI. In 2D, mass is per unit length (kg/m) and density stays kg/m^3.
"""
from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ..fieldspec import SCALAR, VECTOR, FieldSpec, Shape
from ..fieldspec import shape_of as _shape

#: the core's fields (every effect's own are in its module)
_SPECS = [
    FieldSpec("gid", SCALAR, "int64", "1", "global particle id, unique over all ranks"),
    FieldSpec("mat", SCALAR, "int32", "1", "material index into the scene's material table"),
    FieldSpec("x", VECTOR, "float64", "m", "position"),
    FieldSpec("v", VECTOR, "float64", "m/s", "velocity"),
    FieldSpec("m", SCALAR, "float64", "kg (3D), kg/m (2D)", "particle mass (per unit length in 2D)"),
    FieldSpec("h", SCALAR, "float64", "m", "smoothing length (kernel support 2h)"),
    FieldSpec("rho", SCALAR, "float64", "kg/m^3", "density, integrated with the continuity equation"),
    FieldSpec("boundary", SCALAR, "int8", "1", "1 for boundary particles whose acceleration is zeroed"),
    FieldSpec("sponge_rate", SCALAR, "float64", "1/s", "damping rate of a truncated body's sponge layer: v is "
              "multiplied by exp(-rate dt) after each step"),
    FieldSpec("body", SCALAR, "int32", "1", "rigid-body index, -1 for deformable particles"),
    FieldSpec("piece", SCALAR, "int32", "1", "index of the scene's [[bodies]] entry the particle was built in "
              "(the contact effect acts between different pieces)"),
    FieldSpec("work", SCALAR, "float64", "1", "pairs evaluated for the particle in the last evaluation: 1/2 per "
              "neighbour particle, 1 per wall image (load-balance weight)"),
    FieldSpec("rank", SCALAR, "int32", "1", "owning MPI rank (output only)"),
    FieldSpec("p", SCALAR, "float64", "Pa", "pressure of the step's last evaluation (output only; compression "
              "positive): the stress is sigma = -p I + S"),
    FieldSpec("x_build", VECTOR, "float64", "m", "position at the last neighbour-list build (snapshot only: a "
              "resumed run builds the same lists from it)"),
]
CORE_SPECS: dict[str, FieldSpec] = {s.name: s for s in _SPECS}


class _Fields(Mapping):
    """Every field a run can have: the core's (`CORE_SPECS`) and those the registered effects declare
    (`Effect.field_specs`), looked up in the registry as it is now (a test's `effects.registered` included)."""

    def __init__(self):
        self._cache = (None, CORE_SPECS)

    def _all(self) -> dict:
        from ..effects import REGISTRY
        key = tuple(id(e) for e in REGISTRY)
        if self._cache[0] != key:
            specs = dict(CORE_SPECS)
            for e in REGISTRY:
                for spec in e.field_specs:
                    if specs.setdefault(spec.name, spec) != spec:
                        raise ValueError(f"effect {e.name!r} declares field {spec.name!r} anew, differently")
            self._cache = (key, specs)
        return self._cache[1]

    def __getitem__(self, name: str) -> FieldSpec:
        return self._all()[name]

    def __iter__(self):
        return iter(self._all())

    def __len__(self) -> int:
        return len(self._all())


#: name -> FieldSpec of every field (core and effects'); `shape` also sets how a wall mirror treats it
FIELDS: Mapping[str, FieldSpec] = _Fields()

#: fields every scene has
CORE_FIELDS = ("gid", "mat", "x", "v", "m", "h", "rho")


def field_shape(name: str, n: int, dim: int) -> tuple[int, ...]:
    """Array shape of field `name` for `n` particles in `dim` dimensions."""
    return FIELDS[name].shape.rows(n, dim)


def shape_of(kind: Shape | str, n: int, dim: int) -> tuple[int, ...]:
    """Array shape of `n` rows of a `mpisph.fieldspec.Shape` (or its name): (n,), (n, d) or (n, d, d)."""
    return _shape(kind).rows(n, dim)


class Particles:
    """Struct of arrays: `p.x`, `p.rho`, ... ; `p.names` lists the allocated fields.

    `n_local` rows are owned; `len(p)` counts owned + ghost rows.
    """

    def __init__(self, dim: int, arrays: dict[str, np.ndarray], n_local: int | None = None):
        if dim not in (2, 3):
            raise ValueError(f"dim = {dim!r}: allowed 2 or 3")
        self.dim = dim
        self.arrays = dict(arrays)
        n = len(next(iter(self.arrays.values()))) if self.arrays else 0
        for k, a in self.arrays.items():
            if len(a) != n:
                raise ValueError(f"field {k!r} has {len(a)} rows, expected {n}")
        self.n_local = n if n_local is None else n_local
        self._views = {}  # float_row_views: names -> (the arrays, their row views)

    @classmethod
    def empty(cls, dim: int, n: int, names) -> "Particles":
        """Zero-filled particles with the given fields (gid set to -1, body to -1)."""
        arrays = {}
        for k in names:
            arrays[k] = np.zeros(field_shape(k, n, dim), dtype=FIELDS[k].dtype)
        if "gid" in arrays:
            arrays["gid"][:] = -1
        if "body" in arrays:
            arrays["body"][:] = -1
        return cls(dim, arrays, n)

    def __getattr__(self, name):
        try:
            return self.__dict__["arrays"][name]
        except KeyError:
            raise AttributeError(name) from None

    def __len__(self) -> int:
        return len(self.arrays["gid"])

    def __contains__(self, name: str) -> bool:
        return name in self.arrays

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.arrays)

    def owned(self) -> "Particles":
        """A copy holding only the owned rows."""
        return Particles(self.dim, {k: a[: self.n_local].copy() for k, a in self.arrays.items()})

    def take(self, idx) -> "Particles":
        """A copy of rows `idx` (all become owned)."""
        return Particles(self.dim, {k: a[idx].copy() for k, a in self.arrays.items()})

    def float_row_views(self, names) -> tuple | None:
        """The named fields as (n, w) float64 views (w = the product of the trailing shape; not reshape(n, -1):
        n may be 0), for the numba row copies of the halo and the wall mirrors; None unless every one is a
        C-contiguous float64 array (a reshape would otherwise copy).

        Kept per `names` while the same arrays are in place (every halo refresh asks again for the same views)."""
        names = tuple(names)
        arrays = tuple(self.arrays[k] for k in names)
        hit = self._views.get(names)
        if hit is not None and all(a is b for a, b in zip(hit[0], arrays)):
            return hit[1]
        if not all(a.dtype == np.float64 and a.flags.c_contiguous for a in arrays):
            views = None
        else:
            views = tuple(a.reshape(len(a), math.prod(a.shape[1:])) for a in arrays)
        self._views[names] = (arrays, views)
        return views

    def sorted_by_gid(self) -> "Particles":
        """Owned rows reordered by global id (for comparisons across rank counts)."""
        order = np.argsort(self.gid[: self.n_local], kind="stable")
        return self.take(order)


def row_views(arrays, n_rows: int, who: str) -> tuple:
    """(n_rows, w) float64 views of the arrays of `arrays`, (name, array, ...) tuples, each C-contiguous with one
    row per particle row (w = the product of its trailing shape; a 2-D array is its own view). Raises ValueError
    naming the first array that is not."""
    out = []
    for name, a, *_ in arrays:
        if not (isinstance(a, np.ndarray) and a.ndim >= 1 and a.dtype == np.float64 and a.flags.c_contiguous
                and len(a) == n_rows):
            raise ValueError(f"{who}: array {name!r} must be a C-contiguous float64 array of {n_rows} rows (one per "
                             f"particle row), not {getattr(a, 'dtype', type(a))} of shape {getattr(a, 'shape', None)}")
        out.append(a if a.ndim == 2 else a.reshape(n_rows, math.prod(a.shape[1:])))
    return tuple(out)
