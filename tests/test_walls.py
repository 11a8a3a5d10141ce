"""Wall mirrors (mpisph.walls): the compiled refresh of float fields follows the same reflection rules as the
numpy path that builds the mirrors, bit for bit, for walls that also mirror each other's images."""
import numpy as np

from mpisph.particles import Particles
from mpisph.walls import Walls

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
