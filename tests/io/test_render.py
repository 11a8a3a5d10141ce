"""Off-screen rendering: the 3D slab selection, the cut through the impact axis, readable colour-bar labels, a
frame that shows the filling-factor colours, parallel frames under mpirun, and the install hint when pyvista is
missing."""
import sys

import numpy as np
import pytest

from mpisph.io import write_snapshot
from mpisph.io.render import (RenderUnavailable, impact_axis, label_format, main_render, make_movie, render,
                              slab_mask, view_plane)
from mpisph.solver.particles import CORE_FIELDS, Particles


def lattice_snapshot(out, dim: int, index: int = 0, dx: float = 1e-4, scene_toml: str = "") -> Particles:
    """A block on a lattice of spacing dx, h = 1.25 dx, filling factor rising from 0.15 to 0.6 along y;
    the right quarter is material 1 (no rho_s: drawn grey)."""
    shape = (24, 16) if dim == 2 else (24, 16, 9)
    x = np.stack(np.meshgrid(*[np.arange(s) for s in shape], indexing="ij"), axis=-1).reshape(-1, dim) * dx
    p = Particles.empty(dim, len(x), CORE_FIELDS)
    p.x[:] = x
    p.h[:] = 1.25 * dx
    p.gid[:] = np.arange(len(x))
    p.mat[:] = x[:, 0] > 17.5 * dx
    p.rho[:] = 2000.0 * (0.15 + 0.45 * x[:, 1] / x[:, 1].max())
    p.rho[:] *= 1.0 + 0.1 * index  # later snapshots denser: the colour range spans the whole run
    meta = dict(time=1e-4 * index, step=index, dt=1e-7, n_ranks=1, decomposition="serial", scene_toml=scene_toml,
                code_version="test", solid_density_by_material=[2000.0, float("nan")])
    write_snapshot(out, index, p, meta)
    return p


def test_slab_is_three_lattice_planes_around_the_middle():
    dx = 1.0
    x = np.stack(np.meshgrid(np.arange(4), np.arange(3), np.arange(9), indexing="ij"), -1).reshape(-1, 3) * dx
    h = np.full(len(x), 1.25 * dx)
    keep = slab_mask(x, h)
    # middle z = 4; |z - 4| < 1.875 keeps planes 3, 4, 5
    assert sorted(set(x[keep, 2])) == [3.0, 4.0, 5.0] and keep.sum() == 3 * 12
    assert sorted(set(x[slab_mask(x, h, center=0.0), 2])) == [0.0, 1.0]
    assert sorted(set(x[slab_mask(x, h, center=0.0, axis=0), 0])) == [0.0, 1.0]  # a cut normal to x
    assert slab_mask(x[:, :2], h).all()  # 2D: every particle


def test_the_default_cut_holds_the_impact_axis():
    wall = '[[walls]]\naxis = "z"\nposition = 0.0\n'
    moving = '[[bodies]]\nname = "a"\nvelocity = [0.5, 0.0, 0.0]\n[[bodies]]\nname = "b"\nvelocity = [-0.5, 0.1, 0.0]\n'
    assert impact_axis(wall, 3) == 2 and impact_axis(moving, 3) == 0 and impact_axis("", 3) == 2
    assert view_plane("auto", wall, 3) == (0, 2, 1)  # x right, z (the impact) up, cut normal to y
    assert view_plane("auto", moving, 3) == (0, 1, 2)
    assert view_plane("yz", wall, 3) == (1, 2, 0) and view_plane("auto", "", 2) == (0, 1, 2)
    with pytest.raises(ValueError, match="render plane = 'zz': allowed auto, xy, xz, yz"):
        view_plane("zz", "", 3)


@pytest.mark.parametrize("lo, hi", [(0.15, 0.151), (0.15, 0.35), (0.0, 1.0), (1e3, 2e6), (-3e-6, 2e-6), (2.0, 2.0001)])
def test_colour_bar_labels_are_distinct(lo, hi):
    fmt = label_format(lo, hi, 6)
    labels = [fmt % v for v in np.linspace(lo, hi, 6)]
    assert len(set(labels)) == 6, labels
    assert all(len(t) <= 9 for t in labels), labels


def test_render_frames_show_the_filling_factor(tmp_path):
    pytest.importorskip("pyvista")
    from matplotlib.image import imread

    for dim, sub in ((2, "two"), (3, "three")):
        lattice_snapshot(tmp_path / sub, dim)
        pngs = render(tmp_path / sub, field="filling_factor", window_size=(320, 240), movie=False)
        assert [p.name for p in pngs] == ["snap_000000_filling_factor.png"]
        img = imread(pngs[0])[..., :3]
        assert img.shape == (240, 320, 3)
        colours = np.unique((img * 255).astype(np.uint8).reshape(-1, 3), axis=0)
        assert len(colours) > 20, (dim, len(colours))  # a colour ramp, not a blank or one-colour frame
        r, g, b = (img[..., i] for i in range(3))
        # both ends of viridis: dark violet (0.27, 0.00, 0.33) and yellow (0.99, 0.91, 0.14)
        assert ((r < 0.35) & (g < 0.1) & (b > 0.25)).any() and ((r > 0.85) & (g > 0.8) & (b < 0.3)).any()
    with pytest.raises(ValueError, match="'nonsense'"):
        render(tmp_path / "two", field="nonsense", window_size=(64, 48), movie=False)


def test_colour_range_spans_every_snapshot(tmp_path):
    pytest.importorskip("pyvista")
    from matplotlib.image import imread

    for k in range(3):
        lattice_snapshot(tmp_path, 2, index=k)
    pngs = render(tmp_path, window_size=(320, 240), movie=False)
    first, last = (imread(p)[..., :3] for p in (pngs[0], pngs[-1]))
    body = slice(0, 250)  # the columns left of the colour bar
    yellow = lambda img: ((img[:, body, 0] > 0.85) & (img[:, body, 1] > 0.8) & (img[:, body, 2] < 0.3)).sum()
    # one range over the run (phi 0.15 ... 0.72): the first frame (phi <= 0.6) holds no yellow, the last does
    assert yellow(first) == 0 < yellow(last)


@pytest.mark.slow
def test_frames_in_parallel_under_mpirun(mpi, tmp_path):
    pytest.importorskip("pyvista")
    for k in range(5):
        lattice_snapshot(tmp_path / "run", 3, index=k)
    r = mpi.checked(mpi.run_mpisph("render", tmp_path / "run", "--out", tmp_path / "png", "--no-movie",
                                   "--plane", "xy", "--clim", "0.1", "0.8", ranks=2, timeout=300))
    assert "wrote 5 frames on 2 ranks" in r.stdout
    assert sorted(p.name for p in (tmp_path / "png").glob("*.png")) == [f"snap_{k:06d}_filling_factor.png"
                                                                         for k in range(5)]


def test_missing_pyvista_gives_the_install_hint(tmp_path, monkeypatch, capsys):
    lattice_snapshot(tmp_path, 2)
    monkeypatch.setitem(sys.modules, "pyvista", None)  # import pyvista now raises ImportError
    with pytest.raises(RenderUnavailable, match=r"pip install 'mpisph\[render\]'") as e:
        render(tmp_path)
    assert "\n" not in str(e.value)
    assert main_render([str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "pip install" in err and err.count("\n") == 1


def test_movie_from_frames(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    imageio = pytest.importorskip("imageio.v2")
    frames = []
    for k in range(3):
        a = np.zeros((48, 64, 3), dtype=np.uint8)
        a[:, : 20 * (k + 1)] = 255
        frames.append(tmp_path / f"f{k}.png")
        imageio.imwrite(frames[-1], a)
    movie = make_movie(frames, tmp_path / "m.mp4", fps=5)
    assert movie == tmp_path / "m.mp4"
    assert imageio.get_reader(movie, format="FFMPEG").count_frames() == 3


def test_a_vector_is_drawn_by_its_magnitude_with_its_unit():
    from mpisph.io.render import colour_title, drawn_values
    v = np.array([[3.0, -4.0, 0.0], [0.0, 0.0, -0.5]])
    assert drawn_values(v).tolist() == [5.0, 0.5]  # the colour range is that of |v|, not of the components
    assert colour_title("velocity", 2) == "velocity\n(magnitude, m/s)"
    assert colour_title("filling_factor", 1) == "filling factor"


@pytest.mark.parametrize("extent,bar", [(1e-3, 2e-4), (2.3e-3, 2e-4), (0.05, 1e-2), (3e-2, 5e-3)])
def test_length_scale_is_a_round_fifth(extent, bar):
    from mpisph.io.render import scale_length
    assert scale_length(extent) == pytest.approx(bar)


def test_walls_crossing_the_view_are_found():
    from mpisph.io.render import wall_lines
    toml = '[[walls]]\naxis = "z"\nposition = 0.0\n[[walls]]\naxis = "y"\nposition = 1e-3\n'
    assert wall_lines(toml, (0, 2, 1)) == [(1, 0.0)]  # the xz cut shows the z wall, not the y wall
