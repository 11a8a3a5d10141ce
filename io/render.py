"""Off-screen PNG frames (and a movie) of the snapshots, coloured by filling factor like the seed's figs 16/19/21.

2D runs show every particle; 3D runs show the slab |z - z_c| < 1.5 mean(h) (a cut through the body, as in
the seed's figs 19 and 21), with z_c the middle of the first snapshot's z range unless given, so that
every frame cuts the same plane. The view looks along -z onto the x-y plane with a parallel projection;
lengths in m, time in ms on the frame. Colours use one range for all frames (by default the finite
range of the field over the first and last snapshot); NaN (for instance a glass bead, whose filling
factor is undefined) is drawn grey. Fields are those of `mpisph.io.vtu.point_data`.

pyvista (the optional extra `mpisph[render]`) is imported only when rendering; a movie is written when
imageio and imageio-ffmpeg are importable.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

from .snapshot import SnapshotError, list_snapshots, read_snapshot
from .vtu import point_data

SLAB_HALF_WIDTH = 1.5  # in units of the mean smoothing length
H_OVER_DX = 1.25  # typical h / particle spacing, to size the drawn points
INSTALL_HINT = "pip install 'mpisph[render]' (or pip install pyvista)"


class RenderUnavailable(ImportError):
    """pyvista is missing; the message says how to install it."""


def _pyvista():
    if sys.platform.startswith("linux"):  # headless EGL; without it VTK tries X first and warns
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    try:
        import pyvista
    except ImportError:
        raise RenderUnavailable(f"rendering needs pyvista, which is not installed: {INSTALL_HINT}") from None
    return pyvista


def slab_mask(x: np.ndarray, h: np.ndarray, z_center: float | None = None) -> np.ndarray:
    """Particles to draw: all in 2D; |z - z_center| < 1.5 mean(h) in 3D (z_center default: middle of z)."""
    if x.shape[1] == 2 or len(x) == 0:
        return np.ones(len(x), dtype=bool)
    z = x[:, 2]
    zc = 0.5 * (z.min() + z.max()) if z_center is None else z_center
    return np.abs(z - zc) < SLAB_HALF_WIDTH * float(np.mean(h))


def _finite_range(values: list[np.ndarray]) -> tuple[float, float]:
    v = np.concatenate([np.ravel(a) for a in values]) if values else np.zeros(0)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return 0.0, 1.0
    lo, hi = float(v.min()), float(v.max())
    return (lo, hi) if hi > lo else (lo - 0.5 * abs(lo) - 0.5, hi + 0.5 * abs(hi) + 0.5)


def _frame(path: Path, field: str, z_center: float | None):
    arrays, meta = read_snapshot(path)
    points, data = point_data(arrays, meta)
    if field not in data:
        raise ValueError(f"render field = {field!r}: allowed {', '.join(sorted(data))}")
    keep = slab_mask(arrays["x"], arrays["h"], z_center)
    return points[keep], np.asarray(data[field], dtype=np.float64)[keep], float(np.mean(arrays["h"])), meta


def render(snapshot_dir: str | os.PathLike, out_dir: str | os.PathLike | None = None,
           field: str = "filling_factor", *, clim: tuple[float, float] | None = None,
           z_center: float | None = None, window_size: tuple[int, int] = (1024, 768),
           movie: bool = True) -> list[Path]:
    """One PNG per complete snapshot in `snapshot_dir`, written to `out_dir` (default `snapshot_dir`/png).

    Returns the PNG paths in snapshot order. With `movie`, also `out_dir`/FIELD.mp4 when imageio-ffmpeg is
    importable (see `make_movie`). Raises RenderUnavailable when pyvista is missing.
    """
    pv = _pyvista()
    snaps = list_snapshots(snapshot_dir)
    if not snaps:
        return []
    out = Path(out_dir) if out_dir is not None else Path(snapshot_dir) / "png"
    out.mkdir(parents=True, exist_ok=True)
    x0 = read_snapshot(snaps[0])[0]["x"]
    if z_center is None and x0.shape[1] == 3 and len(x0):
        z_center = 0.5 * float(x0[:, 2].min() + x0[:, 2].max())
    ends = {s: _frame(s, field, z_center) for s in (snaps[0], snaps[-1])}
    if clim is None:
        clim = _finite_range([v for _, v, _, _ in ends.values()])
    # one camera for all frames: the first and last frames' extent
    pts = np.concatenate([p for p, _, _, _ in ends.values()])
    lo, hi = (pts.min(axis=0), pts.max(axis=0)) if len(pts) else (np.zeros(3), np.ones(3))
    extent = np.maximum(hi - lo, 1e-12)
    # the bodies fill the left 80 % of the frame; the colour bar stands on the right
    pixels_per_m = 0.9 * min(0.8 * window_size[0] / extent[0], window_size[1] / extent[1])
    shift = 0.08 * window_size[0] / pixels_per_m
    pngs = []
    for s in snaps:
        points, values, mean_h, meta = ends.pop(s, None) or _frame(s, field, z_center)
        cloud = pv.PolyData(points)
        cloud[field] = values
        pl = pv.Plotter(off_screen=True, window_size=list(window_size))
        pl.set_background("white")
        size = max(1.0, pixels_per_m * mean_h / H_OVER_DX)
        pl.add_mesh(cloud, scalars=field, cmap="jet", clim=clim, nan_color="lightgray", point_size=size,
                    render_points_as_spheres=False,
                    scalar_bar_args={"title": field.replace("_", " "), "color": "black", "vertical": True,
                                     "position_x": 0.86, "position_y": 0.1, "width": 0.08, "height": 0.8})
        pl.add_text(f"t = {1e3 * meta['time']:.3f} ms", position="upper_left", font_size=12, color="black")
        pl.view_xy()
        pl.enable_parallel_projection()
        center = 0.5 * (lo + hi)
        pl.camera.focal_point = (center[0] + shift, center[1], center[2])
        pl.camera.position = (center[0] + shift, center[1], center[2] + 10.0 * float(extent.max()))
        pl.camera.parallel_scale = 0.5 * window_size[1] / pixels_per_m
        png = out / f"{s.stem}_{field}.png"
        pl.screenshot(str(png))
        pl.close()
        pngs.append(png)
    if movie:
        make_movie(pngs, out / f"{field}.mp4")
    return pngs


def make_movie(pngs: list[Path], path: Path, fps: int = 10) -> Path | None:
    """Join PNG frames into an H.264 movie; None (nothing written) when imageio-ffmpeg is missing."""
    try:
        import imageio.v2 as imageio
        import imageio_ffmpeg  # noqa: F401  (the ffmpeg binary imageio writes movies with)
    except ImportError:
        return None
    with imageio.get_writer(path, fps=fps, macro_block_size=16) as w:
        for p in pngs:
            w.append_data(imageio.imread(p))
    return path


def main_render(argv: list[str]) -> int:
    """`python -m mpisph render DIR [--out OUT] [--field F] [--no-movie]`; argv holds the arguments after `render`."""
    ap = argparse.ArgumentParser(prog="mpisph render", description="Render the snapshots of a run folder to PNG "
                                 "frames (off-screen) coloured by a field, and a movie when imageio-ffmpeg is present.")
    ap.add_argument("snapshot_dir", help="folder holding snap_NNNNNN.h5 files")
    ap.add_argument("--out", default=None, help="output folder (default SNAPSHOT_DIR/png)")
    ap.add_argument("--field", default="filling_factor", help="point-data field to colour by (default filling_factor)")
    ap.add_argument("--clim", nargs=2, type=float, default=None, metavar=("LOW", "HIGH"), help="colour range")
    ap.add_argument("--no-movie", action="store_true", help="only PNG frames")
    args = ap.parse_args(argv)
    try:
        pngs = render(args.snapshot_dir, args.out, args.field, clim=tuple(args.clim) if args.clim else None,
                      movie=False)
        movie = None if args.no_movie or not pngs else make_movie(pngs, pngs[0].parent / f"{args.field}.mp4")
    except RenderUnavailable as e:
        print(f"mpisph render: error: {e}", file=sys.stderr)
        return 2
    except (SnapshotError, ValueError, OSError) as e:
        print(f"mpisph render: error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    if not pngs:
        print(f"mpisph render: error: no complete snapshot (snap_NNNNNN.h5) in {args.snapshot_dir}", file=sys.stderr)
        return 1
    note = f" and the movie {movie}" if movie else "" if args.no_movie else " (no movie: pip install imageio-ffmpeg)"
    print(f"wrote {len(pngs)} frames to {pngs[0].parent}{note}")
    return 0


if __name__ == "__main__":
    sys.exit(main_render(sys.argv[1:]))
