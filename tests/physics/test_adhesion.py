"""The surface attraction's pair potential (docs/PHYSICS.md: the surface attraction): its shape, its normalisation
to W per unit area of a flat interface (continuum and lattice), and the work of separation of a pair of materials."""
import math

import numpy as np
import pytest

from mpisph.materials import resolve_material
from mpisph.physics import adhesion


def quad(f, a, b, n=20001):
    x = np.linspace(a, b, n)
    return float(np.trapezoid(f(x), x))


def test_the_normalisations_are_derjaguin_integrals_of_the_shape():
    shape = lambda q: (1 - q / 2) ** 4 * (1 + 2 * q)  # noqa: E731
    assert adhesion.NORMALISATION[3] == pytest.approx(1 / (math.pi * quad(lambda q: shape(q) * q ** 3, 0, 2)),
                                                      rel=1e-8)
    assert adhesion.NORMALISATION[2] == pytest.approx(1 / (2 * quad(lambda q: shape(q) * q ** 2, 0, 2)), rel=1e-8)


@pytest.mark.parametrize("q", [0.0, 0.3, 0.9, 1.4, 1.99])
def test_the_force_shape_is_the_derivative_of_the_potential_shape(q):
    d = 1e-6
    assert adhesion.dpsi(q) == pytest.approx((adhesion.psi(q + d) - adhesion.psi(max(q - d, 0.0))) /
                                             (q + d - max(q - d, 0.0)), abs=1e-5)
    assert adhesion.psi(2.0) == 0.0 and adhesion.dpsi(2.0) == 0.0 and adhesion.dpsi(0.0) == 0.0


def half_lattices(points, cell, normal, cut, along, period, h_over_dx):
    """-U per unit area (units of W) across the plane normal . x = cut of a lattice of spacing 1, summed by
    `interface_energy` over the owned points of one period along the plane (2D) or one cell (3D)."""
    x = np.asarray(points, float)
    side = (x @ normal > cut).astype(np.int64)
    t = x @ along if along.ndim == 1 else x @ along.T
    inside = np.all((t >= -1e-9) & (t < period - 1e-9), axis=-1) if t.ndim > 1 else (t >= -1e-9) & (t < period - 1e-9)
    own = np.where(inside & (np.abs(x @ normal - cut) < 2.5 * h_over_dx))[0]
    order = np.concatenate([own, np.setdiff1d(np.arange(len(x)), own)])
    x, side = x[order], side[order]
    n, dim = x.shape
    offsets, index = [0], []
    for a in range(len(own)):
        d = np.linalg.norm(x - x[a], axis=1)
        index += list(np.where((d < 2 * h_over_dx) & (d > 0))[0])
        offsets.append(len(index))
    c = adhesion.NORMALISATION[dim] / adhesion.flat_lattice_sum(dim, h_over_dx)
    e = adhesion.interface_energy(x, np.full(n, cell), np.ones(n), np.full(n, float(h_over_dx)), side,
                                  np.zeros(n, np.int64), np.array([[1.0]]), np.array(offsets, np.int64),
                                  np.array(index, np.int64), dim, c)
    return -e / period ** (dim - 1)


G = np.arange(-8, 9, dtype=float)
SQUARE = np.array([(i, j) for i in G for j in G])
CUBIC = np.array([(i, j, k) for i in G for j in G for k in G])
TRIANGULAR = np.array([(i + 0.5 * (j % 2), j * math.sqrt(3) / 2) for i in G for j in G])


@pytest.mark.parametrize("h_over_dx", [1.2, 1.3, 1.5])
def test_a_flat_cubic_interface_holds_w_per_area(h_over_dx):
    """The pair sum of `interface_energy` over a (001) plane, with the lattice normalisation, is W: the two
    codes (the pair loop's diagnostic and the closed lattice sum) agree to round-off."""
    e2 = half_lattices(SQUARE, 1.0, np.array([0.0, 1.0]), -0.5, np.array([1.0, 0.0]), 4.0, h_over_dx)
    e3 = half_lattices(CUBIC, 1.0, np.array([0.0, 0.0, 1.0]), -0.5, np.array([[1.0, 0, 0], [0, 1.0, 0]]), 2.0,
                       h_over_dx)
    assert e2 == pytest.approx(1.0, rel=1e-12)
    assert e3 == pytest.approx(1.0, rel=1e-12)


def test_the_lattice_sum_tends_to_the_continuum_as_the_kernel_widens():
    """The lattice's share of the continuum's W grows to 1 as h/dx grows (the sum becomes the integral): 0.77-0.80
    at the scenes' h/dx 1.2-1.3, within 2 % of 1 at h/dx = 4."""
    s = [adhesion.flat_lattice_sum(3, x) for x in (1.2, 1.3, 2.0, 4.0, 6.0)]
    assert s == sorted(s)
    assert 0.75 < s[0] < s[1] < 0.82
    assert s[3] == pytest.approx(1.0, abs=0.02)
    assert adhesion.flat_lattice_sum(2, 4.0) == pytest.approx(1.0, abs=0.02)


@pytest.mark.parametrize("h_over_dx", [1.2, 1.3, 1.5])
def test_other_interfaces_hold_w_within_the_stated_anisotropy(h_over_dx):
    """The residual of the normalisation on the (001) plane, as docs/PHYSICS.md states it: the square lattice's
    diagonal (11) interface holds up to 15 % more, the triangular lattice's row interface up to 8 % more."""
    s2 = 1 / math.sqrt(2)
    diag = half_lattices(SQUARE, 1.0, np.array([s2, s2]), 0.5 * s2, np.array([s2, -s2]), 4 * math.sqrt(2), h_over_dx)
    rows = half_lattices(TRIANGULAR, math.sqrt(3) / 2, np.array([0.0, 1.0]), -math.sqrt(3) / 4,
                         np.array([1.0, 0.0]), 4.0, h_over_dx)
    assert 1.0 < diag < 1.15
    assert 1.0 < rows < 1.08


def test_pair_work_berthelot_and_the_porous_side():
    dust = resolve_material("dust", {"eos": "sirono", "work_of_separation": 4e-5})
    dust2 = resolve_material("dust2", {"eos": "sirono", "work_of_separation": 1e-4})
    bare = resolve_material("bare", {"eos": "sirono"})
    glass = resolve_material("glass", {"eos": "murnaghan", "rho0": 2500.0, "K0": 4e10, "n": 4.0})
    w = adhesion.pair_work([dust, dust2, bare, glass])
    assert w[0, 1] == w[1, 0] == pytest.approx(math.sqrt(4e-5 * 1e-4), rel=1e-15)
    assert w[0, 0] == 4e-5 and w[0, 3] == w[3, 0] == 4e-5 and w[1, 3] == 1e-4
    assert w[2, 0] == w[2, 2] == w[2, 3] == 0.0 and w[3, 3] == 0.0
    assert np.array_equal(w, w.T)
