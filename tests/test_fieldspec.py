"""A field's shape is one object (`mpisph.fieldspec.Shape`): its rows, its wall-mirror rule and its VTU mapping,
asked by the particles, the walls, the solver's stage arrays, the pipeline's rate check and the VTU output."""
from dataclasses import replace

import numpy as np
import pytest

from mpisph import effects
from mpisph.solver import pipeline, walls
from mpisph.scene import reader as scene
from mpisph.effects.base import Effect
from mpisph.fieldspec import SCALAR, SHAPES, TENSOR, VECTOR, FieldSpec, Shape, is_shape, of_rank, shape_of
from mpisph.solver.particles import FIELDS, field_shape
from mpisph.solver.local_solver import field_shape_of


def test_names_resolve_to_the_three_shapes():
    assert [shape_of(n) for n in ("scalar", "vector", "tensor")] == [SCALAR, VECTOR, TENSOR]
    assert shape_of(TENSOR) is TENSOR and shape_of("vector") is VECTOR
    assert is_shape("tensor") and is_shape(SCALAR) and not is_shape("matrix") and not is_shape(2)
    with pytest.raises(ValueError, match=r"^stage = 'matrix': allowed scalar, vector, tensor$"):
        shape_of("matrix", "stage")
    assert [of_rank(k) for k in (1, 2, 3)] == [SCALAR, VECTOR, TENSOR]


def test_a_fieldspec_holds_the_object_whether_given_it_or_its_name():
    named, given = FieldSpec("q", "vector", "float64", "m", "q"), FieldSpec("q", VECTOR, "float64", "m", "q")
    assert named.shape is VECTOR and named == given
    with pytest.raises(ValueError, match=r"field 'q': shape = 'vectr': allowed scalar, vector, tensor"):
        FieldSpec("q", "vectr", "float64", "m", "q")
    assert all(isinstance(s.shape, Shape) and s.shape in SHAPES.values() for s in FIELDS.values())
    assert FIELDS["S"].shape is TENSOR and FIELDS["x"].shape is VECTOR and FIELDS["rho"].shape is SCALAR


@pytest.mark.parametrize("dim", [2, 3])
def test_rows_and_width(dim):
    assert (SCALAR.rows(5, dim), VECTOR.rows(5, dim), TENSOR.rows(5, dim)) == ((5,), (5, dim), (5, dim, dim))
    assert (SCALAR.width(dim), VECTOR.width(dim), TENSOR.width(dim)) == (1, dim, dim * dim)
    assert field_shape("S", 4, dim) == (4, dim, dim) and field_shape_of("vector", 4, dim) == (4, dim)
    assert field_shape_of(TENSOR, 0, dim) == (0, dim, dim) and field_shape_of("matrix", 7, dim) == (1, dim, dim)
    with pytest.raises(ValueError, match="stage array kind 'vec'"):
        field_shape_of("vec", 4, dim)


@pytest.mark.parametrize("dim", [2, 3])
def test_reflect_is_the_sign_rule_of_a_tensor_of_its_order(dim):
    """T'_(b1..bk) = s_b1 ... s_bk T_(b1..bk), s = -1 on the wall axis, on the chosen rows only."""
    rng = np.random.default_rng(1)
    for axis in range(dim):
        s = np.ones(dim)
        s[axis] = -1.0
        for shape, sign in ((SCALAR, 1.0), (VECTOR, s), (TENSOR, np.outer(s, s))):
            a = rng.standard_normal(shape.rows(6, dim))
            b = a.copy()
            shape.reflect(b, slice(2, 5), axis)
            assert np.array_equal(b[2:5], a[2:5] * sign) and np.array_equal(b[:2], a[:2])
            assert np.array_equal(b[5:], a[5:])


def test_mirror_codes_are_the_walls_rules():
    assert (SCALAR.mirror, VECTOR.mirror, TENSOR.mirror) == (walls.COPY, walls.VECTOR, walls.STRESS)
    assert len({walls.COPY, walls.POSITION, walls.VELOCITY, walls.STRESS, walls.VECTOR}) == 5
    assert walls.mirror_kind("S") == walls.STRESS and walls.mirror_kind("rho") == walls.COPY


def test_vtk_pads_2d_to_3d_and_flattens_row_major():
    rng = np.random.default_rng(2)
    v, t, c = rng.standard_normal((4, 2)), rng.standard_normal((4, 2, 2)), np.arange(4, dtype=np.int32)
    pv, pt = VECTOR.vtk(v), TENSOR.vtk(t)
    assert pv.shape == (4, 3) and np.array_equal(pv[:, :2], v) and not pv[:, 2].any()
    assert pt.shape == (4, 9) and np.array_equal(pt.reshape(4, 3, 3)[:, :2, :2], t)
    assert not pt.reshape(4, 3, 3)[:, 2, :].any() and not pt.reshape(4, 3, 3)[:, :, 2].any()
    assert SCALAR.vtk(c) is c  # a scalar goes out as it is, its dtype kept
    t3 = rng.standard_normal((3, 3, 3))
    assert np.array_equal(TENSOR.vtk(t3), t3.reshape(3, 9)) and TENSOR.padded(t).shape == (4, 3, 3)


RAW = {"scene": {"dim": 2}, "effects": {"solid_stress": False, "shapeq": True},
       "materials": {"gas": {"eos": "linear", "K0": 1e4, "rho0": 1000.0}},
       "bodies": [{"shape": "rectangle", "material": "gas", "center": [0.0, 0.0], "size": [2e-3, 2e-3],
                   "spacing": 5e-4}]}
TOY = Effect("shapeq", "a vector field integrated with a stage array of its rate",
             field_specs=(FieldSpec("shapeq_q", VECTOR, "float64", "m/s", "toy"),), fields=("shapeq_q",),
             integrated=("shapeq_q",), rates={"shapeq_q": "shapeq_dq"}, stage_arrays={"shapeq_dq": VECTOR})


@pytest.mark.parametrize("given, ok", [(VECTOR, True), ("vector", True), ("scalar", False), (TENSOR, False),
                                       ("matrix", False)])
def test_the_rate_check_asks_the_shape(given, ok):
    """An integrated field's rate must be a stage array of the field's shape, given as the object or its name."""
    toy = replace(TOY, stage_arrays={"shapeq_dq": given})
    with effects.registered(toy):
        sc = scene.resolve(RAW)
        if ok:
            assert pipeline.build(sc).rates == {"shapeq_q": "shapeq_dq"}
        else:
            with pytest.raises(ValueError, match="rate of 'shapeq_q': stage array 'shapeq_dq' must be a vector"):
                pipeline.build(sc)
