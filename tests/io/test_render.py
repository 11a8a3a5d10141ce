"""Off-screen rendering: the 3D slab selection, a frame that shows the filling-factor colours, and the
install hint when pyvista is missing."""
import sys

import numpy as np
import pytest

from mpisph.io import write_snapshot
from mpisph.io.render import RenderUnavailable, main_render, make_movie, render, slab_mask
from mpisph.particles import CORE_FIELDS, Particles


def lattice_snapshot(out, dim: int, index: int = 0, dx: float = 1e-4) -> Particles:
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
    meta = dict(time=1e-4 * index, step=index, dt=1e-7, n_ranks=1, decomposition="serial", scene_toml="",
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
    assert sorted(set(x[slab_mask(x, h, z_center=0.0), 2])) == [0.0, 1.0]
    assert slab_mask(x[:, :2], h).all()  # 2D: every particle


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
        assert ((b > 0.5) & (r < 0.3)).any() and ((r > 0.5) & (b < 0.3)).any()  # both ends of the jet map
    with pytest.raises(ValueError, match="'nonsense'"):
        render(tmp_path / "two", field="nonsense", window_size=(64, 48), movie=False)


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
    assert len(list(imageio.get_reader(movie))) == 3
