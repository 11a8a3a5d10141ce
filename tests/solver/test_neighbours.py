"""Cell-list neighbour search against brute force, and an order that does not depend on storage order."""
import numpy as np
import pytest

from mpisph.solver import neighbours


def brute(x, h, n_query):
    out = []
    for i in range(n_query):
        r = np.sqrt(((x - x[i]) ** 2).sum(1))
        hij = 0.5 * (h + h[i])
        js = np.nonzero((r < 2 * hij) & (np.arange(len(x)) != i))[0]
        out.append(set(js.tolist()))
    return out


def lattice(dim, n_side, dx):
    g = np.meshgrid(*[np.arange(n_side) * dx] * dim, indexing="ij")
    return np.column_stack([a.ravel() for a in g])


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("case", ["random", "lattice"])
def test_matches_brute_force(dim, case):
    rng = np.random.default_rng(dim)
    if case == "random":
        n = 1500 if dim == 3 else 1200
        x = rng.uniform(-1e-3, 1e-3, (n, dim))
        h = rng.uniform(0.5, 1.5, n) * (1.3 * 2e-3 / n ** (1 / dim))  # variable h
    else:
        x = lattice(dim, 12 if dim == 3 else 30, 1e-5)
        h = np.full(len(x), 1.3e-5)
    gid = rng.permutation(len(x)).astype(np.int64)
    n_query = len(x) - 100  # the last rows act as ghosts: searched, not queried
    off, idx = neighbours.build(x, h, gid, n_query)
    ref = brute(x, h, n_query)
    for i in range(n_query):
        got = idx[off[i]:off[i + 1]]
        assert len(got) == len(set(got.tolist()))
        assert set(got.tolist()) == ref[i]
    assert sum(len(r) for r in ref) > 10 * n_query  # the test really has neighbours (~20 in 2D, ~70 in 3D)


def test_order_independent_of_storage():
    rng = np.random.default_rng(7)
    n = 800
    x = rng.uniform(0, 1e-3, (n, 3))
    h = np.full(n, 1.3e-3 / n ** (1 / 3) * 1.2)
    gid = np.arange(n, dtype=np.int64) * 3 + 5
    off, idx = neighbours.build(x, h, gid, n, cell_size=4 * h.max())
    perm = rng.permutation(n)
    off2, idx2 = neighbours.build(x[perm], h[perm], gid[perm], n, cell_size=4 * h.max())
    inv = np.argsort(perm)
    for i in range(n):
        a = gid[idx[off[i]:off[i + 1]]]
        k = inv[i]
        b = gid[perm][idx2[off2[k]:off2[k + 1]]]
        assert np.array_equal(a, b)  # same neighbour gids in the same order


def test_too_many_neighbours_names_particle():
    x = np.zeros((50, 2))
    x[:, 0] = np.linspace(0, 1e-6, 50)
    h = np.full(50, 1e-5)
    gid = np.arange(50, dtype=np.int64) + 100
    with pytest.raises(neighbours.NeighbourError, match=r"gid 100 .*max_neighbours = 10"):
        neighbours.build(x, h, gid, 50, max_neighbours=10)


@pytest.mark.parametrize("dim", [2, 3])
def test_half_lists_meet_every_pair_with_an_owned_particle_once_at_its_lower_id(dim):
    """`half_lists`: the turns go in ascending id; each pair with an owned particle is met once, by its lower id's
    row; no ghost-ghost pair; a row's partners all have higher ids; a wall image (id >= 2^40) is a partner only."""
    rng = np.random.default_rng(10 + dim)
    n = 900 if dim == 3 else 700
    x = rng.uniform(-1e-3, 1e-3, (n, dim))
    h = np.full(n, 1.3 * 2e-3 / n ** (1 / dim))
    n_own, n_mirror = n - 150, 40  # rows: owned (ascending id), ghosts (ascending id), wall images last
    gid = np.sort(rng.choice(10 * n, n, replace=False)).astype(np.int64)
    gid[n_own:] = np.sort(rng.choice(np.setdiff1d(np.arange(10 * n), gid[:n_own]), n - n_own, replace=False))
    gid[n - n_mirror:] = (1 << 40) + gid[n - n_mirror:]
    n_real = n - n_mirror
    off, idx = neighbours.build(x, h, gid, n_own)
    seq, up_off, up_idx = neighbours.half_lists(off, idx, gid, n_own, n_real)
    assert sorted(seq.tolist()) == list(range(n_real)) and np.all(np.diff(gid[seq]) > 0)
    met = []
    for t, i in enumerate(seq):
        part = up_idx[up_off[t]:up_off[t + 1]]
        assert np.all(gid[part] > gid[i])
        if i >= n_own:  # a ghost meets owned rows only
            assert np.all(part < n_own)
        met += [(int(i), int(j)) for j in part]
    want = {(min(i, j, key=lambda r: gid[r]), max(i, j, key=lambda r: gid[r]))
            for i in range(n_own) for j in idx[off[i]:off[i + 1]]}
    assert len(met) == len(set(met)) and set(met) == want
    assert all(i < n_own or j < n_own for i, j in met)


def test_pair_work_counts_half_a_pair_per_neighbour_particle_and_one_per_wall_image():
    """The load-balance weight: a pair of two particles is computed once for both, a wall image's pair for one."""
    x = lattice(2, 12, 1e-5)
    h = np.full(len(x), 1.3e-5)
    gid = np.arange(len(x), dtype=np.int64)
    n_own, n_real = 100, len(x) - 20  # the last 20 rows stand for wall images
    off, idx = neighbours.build(x, h, gid, n_own)
    work = neighbours.pair_work(off, idx, n_real)
    for i in range(n_own):
        part = idx[off[i]:off[i + 1]]
        assert work[i] == 0.5 * np.count_nonzero(part < n_real) + np.count_nonzero(part >= n_real)
    assert work.max() > work.min() > 0.0
