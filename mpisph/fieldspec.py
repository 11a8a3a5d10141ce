"""What a per-particle field is (`FieldSpec`): declared by the core (`mpisph.solver.particles`) and by each effect
(`mpisph.effects.Effect.field_specs`), and what its shape is (`Shape`: SCALAR, VECTOR, TENSOR).

A shape is a tensor of order `rank` over the d space axes (d = 2 or 3). It says everything that depends on it:
- the array of n rows: (n,), (n, d) or (n, d, d) (`Shape.rows`), `Shape.width(d)` = d^rank float64 columns;
- how a wall's mirror image follows its source (`Shape.mirror`, `Shape.reflect`): across a plane normal to axis a,
  with s_a = -1 and s_b = 1 otherwise, T'_(b1..bk) = s_b1 ... s_bk T_(b1..bk): a scalar is copied, a vector
  v'_a = -v_a, a tensor T'_ab = s_a s_b T_ab;
- how VTU output pads it to 3D (`Shape.padded`, zeros on the missing axes) and flattens it (`Shape.vtk`): 1, 3
  or 9 components, row-major.
Where a shape is given by its name ('scalar', 'vector', 'tensor', as effects give it), `shape_of` resolves it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: the codes of the wall-mirror rules of the shapes (`Shape.mirror`), as `mpisph.solver.walls._mirror_rows` reads them;
#: the walls' own rules for the position and the velocity are codes 1 and 2 (`mpisph.solver.walls`)
MIRROR_COPY, MIRROR_TENSOR, MIRROR_VECTOR = 0, 3, 4


@dataclass(frozen=True)
class Shape:
    """The shape of a field or stage array with one row per particle: a tensor of order `rank` (0, 1, 2)."""

    name: str
    rank: int
    mirror: int  # code of the wall-mirror rule (MIRROR_COPY, MIRROR_VECTOR, MIRROR_TENSOR)

    def rows(self, n: int, dim: int) -> tuple[int, ...]:
        """Array shape of `n` rows in `dim` dimensions: (n,) + (dim,) * rank."""
        return (n,) + (dim,) * self.rank

    def width(self, dim: int) -> int:
        """Entries of one row (the stride of a row in a flat float64 view): dim^rank."""
        return dim ** self.rank

    def reflect(self, a: np.ndarray, rows, axis: int) -> None:
        """The mirror rule in numpy on `a[rows]`, in place: negate each index slot that equals the wall `axis`, one
        slot after the other (a vector: a[rows, axis]; a tensor: a[rows, axis, :], then a[rows, :, axis])."""
        for k in range(self.rank):
            at = [rows] + [slice(None)] * self.rank
            at[1 + k] = axis
            a[tuple(at)] *= -1.0

    def padded(self, a: np.ndarray) -> np.ndarray:
        """Rows padded to 3D with zeros, float64 (n,) + (3,) * rank; a scalar is returned as it is."""
        if self.rank == 0:
            return a
        d = a.shape[1]
        out = np.zeros((len(a),) + (3,) * self.rank)
        out[(slice(None),) + (slice(0, d),) * self.rank] = a
        return out

    def vtk(self, a: np.ndarray) -> np.ndarray:
        """The VTU point-data array: padded to 3D (`padded`) and flattened row-major to (n, 3^rank)."""
        if self.rank == 0:
            return a
        return self.padded(a).reshape(len(a), 3 ** self.rank)

    def __str__(self) -> str:
        return self.name


SCALAR = Shape("scalar", 0, MIRROR_COPY)
VECTOR = Shape("vector", 1, MIRROR_VECTOR)
TENSOR = Shape("tensor", 2, MIRROR_TENSOR)
#: every shape by name
SHAPES: dict[str, Shape] = {s.name: s for s in (SCALAR, VECTOR, TENSOR)}


def shape_of(shape, where: str = "shape") -> Shape:
    """The `Shape` that `shape` is or names ('scalar', 'vector', 'tensor'); ValueError naming `where` otherwise."""
    if isinstance(shape, Shape):
        return shape
    if isinstance(shape, str) and shape in SHAPES:
        return SHAPES[shape]
    raise ValueError(f"{where} = {shape!r}: allowed {', '.join(SHAPES)}")


def is_shape(shape) -> bool:
    """True when `shape` is a `Shape` or names one (and not e.g. one of the solver's single work buffers)."""
    return isinstance(shape, Shape) or (isinstance(shape, str) and shape in SHAPES)


def of_rank(ndim: int) -> Shape:
    """The shape of an array with `ndim` axes (rows first) whose field is not declared: 1 scalar, 2 vector, more
    tensor."""
    return SCALAR if ndim <= 1 else VECTOR if ndim == 2 else TENSOR


@dataclass(frozen=True)
class FieldSpec:
    """What a field is: `shape` a `Shape` (given as one or by its name, 'scalar', 'vector' (d), 'tensor' (d x d));
    `unit` is SI."""

    name: str
    shape: Shape
    dtype: str
    unit: str
    description: str

    def __post_init__(self):
        object.__setattr__(self, "shape", shape_of(self.shape, f"field {self.name!r}: shape"))
