"""Body shapes and lattices (mpisph.scene.shapes): lattice points, counts with and without the lattice, volume, extent,
gaps, the nearest-neighbour distance the kernel check relies on, and the registry the scene reads."""
import math

import numpy as np
import pytest

from mpisph.scene import reader as scene, shapes
from mpisph.errors import ConfigError
from mpisph.physics.kernels import SUPPORT

DX = 1.0e-4


def body(shape, dim, lattice="cubic", center=None, **keys):
    return {**scene.BODY_SCHEMA, "name": "b", "shape": shape, "spacing": DX, "lattice": lattice,
            "center": list(center if center is not None else [0.0] * dim), **keys}


ROUND = [("sphere", 3, "cubic"), ("circle", 2, "cubic"), ("circle", 2, "triangular")]
BOXES = [("box", 3, "cubic"), ("rectangle", 2, "cubic"), ("rectangle", 2, "triangular")]


# ---- the registry ----------------------------------------------------------------------------------------------
def test_scene_allows_the_registered_shapes_and_reads_their_keys():
    assert scene.SHAPES == {2: ("circle", "rectangle", "ring"), 3: ("sphere", "box")}
    assert scene.LATTICES == {2: ("cubic", "triangular", "shells"), 3: ("cubic", "shells")}
    assert set(shapes.KEYS) <= set(scene.BODY_SCHEMA)
    assert {s.kind for s in shapes.SHAPES.values()} == {"ball", "ring", "box"}


@pytest.mark.parametrize("spec, where", [
    (body("sphere", 3, radius=DX), "bodies.b.radius = 0.0001: must be > spacing"),
    (body("ring", 2, radius=5 * DX, inner_radius=5 * DX), "bodies.b.inner_radius = 0.0005: allowed 0 < inner"),
    (body("box", 3, size=[5 * DX, DX, 5 * DX]), "bodies.b.size = [0.0005, 0.0001, 0.0005]: every edge must exceed"),
])
def test_shape_checks_are_one_line_errors(spec, where):
    with pytest.raises(ConfigError) as e:
        shapes.of(spec).check(spec, "bodies.b")
    assert str(e.value).startswith(where) and "\n" not in str(e.value)


# ---- lattices --------------------------------------------------------------------------------------------------
def test_small_lattices_by_hand():
    # |p|^2 < 2.25 spacings^2: the centre, 6 faces and 12 edges of the cube
    assert shapes.count(body("sphere", 3, radius=1.5 * DX), 3) == 19
    # strictly inside a radius of 2 spacings: (+-2, 0) and (0, +-2) are left out
    assert shapes.count(body("circle", 2, radius=2 * DX), 2) == 9
    # a ring of radii 2 and 1 spacings keeps both rims: 4 at 1, 4 at sqrt(2), 4 at 2
    assert shapes.count(body("ring", 2, radius=2 * DX, inner_radius=DX), 2) == 12
    pts, cell = shapes.lattice_points(body("rectangle", 2, size=[2 * DX, 2 * DX]), 2)
    assert cell == DX * DX and pts.tolist() == [[x * DX, y * DX] for x in (-1, 0, 1) for y in (-1, 0, 1)]


@pytest.mark.parametrize("shape, dim, lattice", ROUND + BOXES + [("ring", 2, "cubic"), ("ring", 2, "triangular")])
def test_lattice_is_sorted_symmetric_and_counted(shape, dim, lattice):
    keys = ({"size": [7.3 * DX, 5.2 * DX, 6.1 * DX][:dim]} if shape in ("box", "rectangle") else
            {"radius": 6.4 * DX, "inner_radius": 3.1 * DX})
    b = body(shape, dim, lattice, **keys)
    pts, cell = shapes.lattice_points(b, dim)
    assert len(pts) == shapes.count(b, dim)
    assert np.all(np.diff(np.lexsort(pts.T[::-1])) == 1)  # already in lexicographic order
    # symmetric about the centre (a shifted triangular row is symmetric about its row's middle, rows are too)
    mirrored = -pts
    np.testing.assert_allclose(mirrored[np.lexsort(mirrored.T[::-1])], pts, rtol=0, atol=1e-12 * DX)
    assert cell == pytest.approx(DX ** dim * (math.sqrt(3) / 2 if lattice == "triangular" else 1.0), rel=1e-15)
    # the lattice's cells fill the shape's volume up to its surface layer
    assert len(pts) * cell == pytest.approx(shapes.volume(b), rel=0.25)


@pytest.mark.parametrize("shape, dim, lattice", BOXES)
@pytest.mark.parametrize("edges", [(1.01, 1.5, 2.0), (2.0, 3.3, 4.0), (5.7, 6.6, 9.7), (4.0, 4.0, 4.0)])
def test_box_count_without_the_lattice_is_exact(shape, dim, lattice, edges):
    b = body(shape, dim, lattice, size=[e * DX for e in edges][:dim])
    assert shapes.estimated_count(b, dim) == shapes.count(b, dim)


@pytest.mark.parametrize("shape, dim, lattice", ROUND + [("ring", 2, "triangular")])
def test_round_count_without_the_lattice_is_the_volume_over_the_cell(shape, dim, lattice):
    b = body(shape, dim, lattice, radius=12.3 * DX, inner_radius=6.2 * DX)
    assert shapes.estimated_count(b, dim) == shapes.volume(b) / shapes.cell_volume(b, dim)
    assert shapes.estimated_count(b, dim) == pytest.approx(shapes.count(b, dim), rel=0.03)


@pytest.mark.parametrize("name, dim, shell", [("cubic", 2, 4), ("cubic", 3, 6), ("triangular", 2, 6)])
def test_nearest_neighbours_and_the_kernel_bound(name, dim, shell):
    lat = shapes.LATTICES[name]
    shape = "sphere" if dim == 3 else "circle"
    pts, _ = shapes.lattice_points(body(shape, dim, name, radius=4 * DX), dim)
    d = np.sqrt(((pts[:, None, :] - pts[None, :, :]) ** 2).sum(axis=2))
    nearest = d[d > 0].min()
    assert nearest == pytest.approx(lat.nearest * DX, rel=1e-12)
    centre = np.argmin((pts ** 2).sum(axis=1))
    assert int((np.abs(d[centre] - nearest) < 1e-9 * DX).sum()) == shell
    # the scene's bound h_over_dx > nearest / SUPPORT: below it the support holds no neighbour, above it the shell
    bound = lat.nearest / SUPPORT
    assert lat.within(SUPPORT * bound * (1 - 1e-6), dim) == 0
    assert lat.within(SUPPORT * bound * (1 + 1e-6), dim) == shell


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("radius", [8.0, 6.4])
def test_shells_fill_the_ball_to_its_radius_with_one_spacing_between_points(dim, radius):
    """The 'shells' lattice: its points' volumes add up to the ball's, its shells lie at (k + 1/2) t, t = R / K,
    so the outermost is t / 2 inside the radius everywhere (no polar facet), and its points are about one
    spacing apart (the kernel's support 2.6 dx at h/dx 1.3 holds their neighbours)."""
    shape = "sphere" if dim == 3 else "circle"
    b = body(shape, dim, "shells", radius=radius * DX)
    pts, cells = shapes.lattice_points(b, dim)
    assert np.all(np.diff(np.lexsort(pts.T[::-1])) == 1)
    assert cells.sum() == pytest.approx(shapes.volume(b), rel=1e-12)
    k = round(radius)
    t = radius * DX / k
    r = np.sqrt((pts ** 2).sum(axis=1))
    np.testing.assert_allclose(np.sort(np.unique(np.round(r / t - 0.5, 9))), np.arange(k), atol=1e-9)
    assert r.max() == pytest.approx(radius * DX - 0.5 * t, rel=1e-12)
    assert len(pts) == pytest.approx(shapes.volume(b) / t ** dim, rel=0.02)
    assert shapes.cell_volume(b, dim) == pytest.approx(t ** dim, rel=1e-12)  # the mean cell the diagnostics read
    d = np.sqrt(((pts[:, None, :] - pts[None, :, :]) ** 2).sum(axis=2))
    np.fill_diagonal(d, np.inf)
    nearest = d.min(axis=1) / t
    assert nearest.min() > 0.8 and 0.9 < np.median(nearest) < 1.1


def test_shells_fill_round_bodies_only():
    with pytest.raises(ConfigError) as e:
        scene.resolve({"scene": {"name": "s", "dim": 3, "t_end": 1e-3},
                       "materials": {"m": {"eos": "linear", "rho0": 1000.0, "K0": 1e6}},
                       "bodies": [{"name": "b", "shape": "box", "material": "m", "size": [1e-3] * 3,
                                   "spacing": 1e-4, "lattice": "shells"}]})
    assert str(e.value).startswith("bodies.b.lattice = 'shells': fills only shape sphere or circle")
    assert "\n" not in str(e.value) and "allowed for it: cubic" in str(e.value)


# ---- extent, gaps ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("shape, dim, lattice", BOXES)
def test_box_extent_is_its_outermost_lattice_points_plus_half_a_spacing(shape, dim, lattice):
    c = [1e-3, -2e-3, 3e-3][:dim]
    b = body(shape, dim, lattice, center=c, size=[6.3 * DX, 4.9 * DX, 5.0 * DX][:dim])
    pts = shapes.lattice_points(b, dim)[0] + np.asarray(c)
    for axis in range(dim):
        half = 0.5 * (shapes.row_pitch(b) if axis == dim - 1 else DX)
        lo, hi = shapes.extent(b, axis)
        assert lo == pytest.approx(pts[:, axis].min() - half, rel=1e-12)
        assert hi == pytest.approx(pts[:, axis].max() + half, rel=1e-12)
    assert shapes.band(b) == 0.0


@pytest.mark.parametrize("shape, dim, lattice", ROUND)
def test_round_extent_is_the_radius_within_the_band(shape, dim, lattice):
    b = body(shape, dim, lattice, center=[2e-3] * dim, radius=5.5 * DX)
    pts = shapes.lattice_points(b, dim)[0]
    lo, hi = shapes.extent(b, 0)
    assert (lo, hi) == (2e-3 - 5.5 * DX, 2e-3 + 5.5 * DX)
    material = pts[:, 0].max() + 0.5 * DX  # the outermost cell's face
    assert abs(material - 5.5 * DX) <= shapes.band(b) * (1 + 1e-9)


def test_plane_gap_and_body_gap():
    ball = body("sphere", 3, center=[0.0, 0.0, 8 * DX], radius=5 * DX)
    assert shapes.plane_gap(ball, 2, 1 * DX, "below") == pytest.approx(2 * DX)
    assert shapes.plane_gap(ball, 2, 20 * DX, "above") == pytest.approx(7 * DX)
    assert shapes.plane_gap(ball, 2, 4 * DX, "below") == pytest.approx(-DX)  # reaches into the solid
    block = body("box", 3, center=[0.0, 0.0, -3.5 * DX], size=[4 * DX] * 3)  # material 2.5 dx each side
    assert shapes.plane_gap(block, 2, 0.0, "above") == pytest.approx(DX)
    assert shapes.body_gap(ball, block) == pytest.approx(8 * DX - 5 * DX - (-3.5 + 2.5) * DX)


def test_sizes_of_the_shapes():
    assert shapes.half_width(body("box", 3, size=[2e-3, 5e-3, 1e-3])) == 2.5e-3
    assert shapes.half_width(body("ring", 2, radius=3e-3, inner_radius=1e-3)) == 3e-3
    assert shapes.ball_radius(body("circle", 2, radius=3e-3)) == 3e-3
    assert shapes.ball_radius(body("ring", 2, radius=3e-3, inner_radius=1e-3)) is None
    assert shapes.ball_radius(body("box", 3, size=[2e-3] * 3)) is None
    assert shapes.volume(body("sphere", 3, radius=2.0)) == pytest.approx(32 / 3 * math.pi)
    assert shapes.volume(body("ring", 2, radius=2.0, inner_radius=1.0)) == pytest.approx(3 * math.pi)
    assert shapes.volume(body("rectangle", 2, size=[2.0, 3.0])) == 6.0
