"""Wall mirrors (mpisph.solver.walls): the compiled refresh of float fields follows the same reflection rules as the
numpy path that builds the mirrors, bit for bit, for walls that also mirror each other's images."""
import numpy as np
import pytest

from mpisph.solver.particles import Particles
from mpisph.solver.walls import Walls

FIELDS = ("gid", "mat", "x", "v", "m", "h", "rho", "S")


def corner_particles(seed=0, n=300):
    """Particles in the corner of a free-slip floor (z = 0) and a no-slip side wall (x = 2 mm), some ghosts."""
    rng = np.random.default_rng(seed)
    p = Particles.empty(3, n, FIELDS)
    p.gid[:] = np.arange(n)
    p.x[:] = rng.uniform([0.0, -1e-3, 0.0], [2e-3, 1e-3, 1e-3], (n, 3))
    p.v[:] = rng.standard_normal((n, 3))
    p.rho[:] = rng.uniform(900.0, 1100.0, n)
    p.S[:] = rng.standard_normal((n, 3, 3)) * 1e3
    p.n_local = n - 40  # the last rows stand for halo ghosts: they are mirrored too
    return p


def test_compiled_refresh_equals_the_numpy_rules():
    walls = Walls([{"axis": "z", "position": 0.0, "side": "below", "slip": True},
                   {"axis": "x", "position": 2e-3, "side": "above", "slip": False}], 3)
    q = walls.add(corner_particles(), reach=4e-4)
    assert all(len(src) for _, src in walls.stages)  # both walls mirror rows, the second also the first's images
    n_src = walls.stages[0][0]
    rng = np.random.default_rng(1)
    for name in ("x", "v", "rho", "S"):  # new source values, then the mirrors follow
        a = q.arrays[name]
        a[:n_src] = a[:n_src] + rng.standard_normal(a[:n_src].shape) * (1e-5 if name == "x" else 1.0)
    ref = Particles(3, {k: a.copy() for k, a in q.arrays.items()}, q.n_local)
    ref.float_row_views = lambda names: None  # the numpy path (`Walls._transform`)
    names = ("x", "v", "rho", "S")
    walls.refresh(q, names)
    walls.refresh(ref, names)
    for name in names:
        assert np.array_equal(q.arrays[name], ref.arrays[name]), name
    # and the rules themselves on the floor's first mirror: x_z -> -x_z, v_z -> -v_z, S_xz -> -S_xz, S_zz kept
    start, src = walls.stages[0]
    i, o = src[0], start
    assert q.x[o, 2] == -q.x[i, 2] and q.x[o, 0] == q.x[i, 0]
    assert q.v[o, 2] == -q.v[i, 2] and q.v[o, 1] == q.v[i, 1]
    assert q.S[o, 0, 2] == -q.S[i, 0, 2] and q.S[o, 2, 2] == q.S[i, 2, 2] and q.S[o, 0, 1] == q.S[i, 0, 1]
    # the no-slip wall reverses the whole velocity of its mirrors
    start, src = walls.stages[1]
    assert np.array_equal(q.v[start], -q.v[src[0]])


def test_stage_arrays_mirror_as_their_kind_and_as_the_fields():
    """The solver's stage arrays (`refresh(p, names, arrays)`): a scalar is copied, a vector reflected on the wall
    axis, a tensor as S; a tensor array holding S gets the bits of the mirrored field S, in the same pass."""
    walls = Walls([{"axis": "z", "position": 0.0, "side": "below", "slip": True},
                   {"axis": "x", "position": 2e-3, "side": "above", "slip": False}], 3)
    q = walls.add(corner_particles(seed=2), reach=4e-4)
    n_src = walls.stages[0][0]
    rng = np.random.default_rng(3)
    q.S[:n_src] = rng.standard_normal((n_src, 3, 3))
    scal, vec, ten = np.full(len(q), np.nan), np.full((len(q), 3), np.nan), np.full((len(q), 3, 3), np.nan)
    scal[:n_src], vec[:n_src], ten[:n_src] = rng.standard_normal(n_src), rng.standard_normal((n_src, 3)), q.S[:n_src]
    walls.refresh(q, ("x", "S"), (("p", scal, "scalar"), ("g", vec, "vector"), ("Slim", ten, "tensor")))
    assert np.isfinite(scal).all() and np.isfinite(vec).all()  # every mirror row written, images of images too
    assert np.array_equal(ten, q.S)  # a tensor follows the rule of S to the bit
    for k, (start, src) in enumerate(walls.stages):
        axis = (2, 0)[k]
        o = np.arange(start, start + len(src))
        assert np.array_equal(scal[o], scal[src])
        flip = np.ones(3)
        flip[axis] = -1.0
        assert np.array_equal(vec[o], vec[src] * flip)  # a vector reflects also at the no-slip wall
    with pytest.raises(ValueError, match="'p'"):
        walls.refresh(q, (), (("p", scal[:-1], "scalar"),))  # not one row per particle row


def test_stage_arrays_given_as_shape_objects_mirror_as_given_by_name():
    """`refresh` asks each array's `mpisph.fieldspec.Shape`: the objects and their names give the same bits; a kind
    that is no shape is refused with its name."""
    from mpisph.fieldspec import SCALAR, TENSOR, VECTOR
    walls = Walls([{"axis": "z", "position": 0.0, "side": "below", "slip": True},
                   {"axis": "x", "position": 2e-3, "side": "above", "slip": False}], 3)
    q = walls.add(corner_particles(seed=4), reach=4e-4)
    n_src = walls.stages[0][0]
    out = []
    for kinds in (("scalar", "vector", "tensor"), (SCALAR, VECTOR, TENSOR)):
        arrays = [np.full((len(q),) + tail, np.nan) for tail in ((), (3,), (3, 3))]
        for a in arrays:
            a[:n_src] = np.random.default_rng(6).standard_normal(a[:n_src].shape)
        walls.refresh(q, (), tuple(zip(("p", "g", "Slim"), arrays, kinds)))
        out.append(arrays)
    for a, b in zip(*out):
        assert np.isfinite(a).all() and np.array_equal(a, b)
    start, src = walls.stages[0]  # the floor (z): the vector's z reversed, the tensor's xz too, the scalar copied
    g, t = out[1][1], out[1][2]
    assert np.array_equal(g[start:start + len(src), 2], -g[src, 2]) and np.array_equal(g[start, :2], g[src[0], :2])
    assert t[start, 0, 2] == -t[src[0], 0, 2] and t[start, 2, 2] == t[src[0], 2, 2]
    with pytest.raises(ValueError, match=r"walls: array 'g': kind = 'matrix': allowed scalar, vector, tensor"):
        walls.refresh(q, (), (("g", out[0][1], "matrix"),))
