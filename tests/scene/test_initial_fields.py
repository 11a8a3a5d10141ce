"""Initial filling-factor fields (mpisph.scene.initial_fields): a function of position only; the Gaussian field has the
stated mean, spread and correlation; the grid field interpolates a measured map exactly where it is linear."""
import math

import numpy as np
import pytest

from mpisph.scene.initial_fields import GaussianField, GridField, clip


def grid(n, step, dim=2):
    axes = np.meshgrid(*[np.arange(n) * step] * dim, indexing="ij")
    return np.column_stack([a.ravel() for a in axes])


def test_gaussian_field_is_a_function_of_position():
    f = GaussianField(0.15, 0.02, 1e-4, seed=7)
    coarse, fine = grid(11, 2e-5), grid(21, 1e-5)  # every coarse point is a fine one
    on_fine = dict(zip(map(tuple, np.round(fine / 1e-5).astype(int)), f.value(fine)))
    for p, v in zip(np.round(coarse / 1e-5).astype(int), f.value(coarse)):
        assert on_fine[tuple(p)] == v  # bitwise: the same aggregate at any resolution
    perm = np.random.default_rng(0).permutation(len(fine))
    assert np.array_equal(f.value(fine[perm]), f.value(fine)[perm])  # any order, any subset (rank)
    assert not np.array_equal(GaussianField(0.15, 0.02, 1e-4, seed=8).value(fine), f.value(fine))


def test_gaussian_field_statistics():
    """20 draws on a 2D domain of 48 x 48 correlation lengths l (2 points per l). A Gaussian covariance has the
    integral area 2 pi l^2, so each draw holds ~48^2 / (2 pi) = 367 independent samples, 7,300 in all: the
    sampling error of the mean (in units of std) and of a correlation is about 1/sqrt(7,300) = 0.012 (x sqrt(2)
    for a second moment); the tolerances are five of those."""
    ell, std, n, draws = 1.0, 0.03, 96, 20
    x = grid(n, 0.5 * ell)
    vals = np.array([GaussianField(0.2, std, ell, seed=s).value(x) for s in range(draws)])
    g = (vals - 0.2) / std
    se = 1.0 / math.sqrt(draws * (0.5 * n) ** 2 / (2 * math.pi))
    assert abs(g.mean()) < 5 * se
    assert abs(g.std() - 1.0) < 5 * se
    # correlation at separation l (2 grid steps along x): exp(-1/2) = 0.607; at 2 l: exp(-2) = 0.135
    field = g.reshape(draws, n, n)
    for steps, want in ((2, math.exp(-0.5)), (4, math.exp(-2.0))):
        c = np.mean(field[:, :-steps, :] * field[:, steps:, :])
        assert abs(c - want) < 5 * math.sqrt(2) * se, (steps, c, want)
    kurt = np.mean(g ** 4)  # a normal variable's fourth moment is 3; its estimate's error ~ sqrt(96) se
    assert abs(kurt - 3.0) < 5 * math.sqrt(96) * se, kurt


def test_zero_spread_is_the_mean():
    x = grid(5, 1e-4, dim=3)
    assert np.array_equal(GaussianField(0.35, 0.0, 1e-4).value(x), np.full(len(x), 0.35))


def test_gaussian_field_refuses_bad_keys():
    for kw in ({"std": -0.1}, {"correlation_length": 0.0}, {"seed": -1}, {"seed": 1.5}):
        args = {"mean": 0.15, "std": 0.01, "correlation_length": 1e-4, **kw}
        with pytest.raises(ValueError, match=f"phi_field.{next(iter(kw))}"):
            GaussianField(**args)


def test_grid_field_interpolates_linear_maps_exactly(tmp_path):
    ii, jj, kk = np.meshgrid(np.arange(4), np.arange(3), np.arange(5), indexing="ij")
    origin, dx = (1e-3, -2e-3, 0.0), 1e-4
    values = 0.15 + 0.01 * ii - 0.02 * jj + 0.005 * kk  # linear in position
    f = GridField(values, origin, dx)
    rng = np.random.default_rng(1)
    x = np.asarray(origin) + rng.uniform(0, 1, (200, 3)) * (np.array(values.shape) - 1) * dx
    u = (x - np.asarray(origin)) / dx
    want = 0.15 + 0.01 * u[:, 0] - 0.02 * u[:, 1] + 0.005 * u[:, 2]
    assert np.allclose(f.value(x), want, rtol=0, atol=1e-14)
    beyond = np.array([[-1.0, -1.0, -1.0]])  # below every edge: the corner value
    assert f.value(beyond)[0] == values[0, 0, 0]
    g = GridField.load(f.save(tmp_path / "phi.npz"))
    assert np.array_equal(g.value(x), f.value(x))
    with pytest.raises(ValueError, match="phi_field.file"):
        GridField.load(tmp_path / "missing.npz")
    with pytest.raises(ValueError, match="a 3D grid for a 2D scene"):
        f.value(np.zeros((1, 2)))


def test_clip_counts():
    out, n = clip(np.array([0.1, 0.2, 0.7]), 0.125, 0.58)
    assert n == 2 and out.tolist() == [0.125, 0.2, 0.58]
