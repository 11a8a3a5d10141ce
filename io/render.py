"""Off-screen PNG frames (and a movie) of the snapshots, coloured by filling factor like the seed's figs 16/19/21.

2D runs show every particle. 3D runs show a slab of half width 1.5 mean(h) around a plane through the bodies: by
default the plane that holds the impact axis (the normal of the first wall, else the axis of the largest body
velocity, of the scene recorded in the snapshot), so that the compaction at the contact shows as in the seed's
Fig. 19; `plane` ("xy", "xz", "yz") and `at` (m along the plane's normal; default the middle of the first
snapshot) choose another cut. Every frame cuts the same plane and uses one camera (parallel projection, the first
named axis to the right, the second up), lengths in m, time in ms on the frame. Colours: a perceptual map
(viridis), one range for all frames (by default the finite range of the drawn values over every snapshot), tick
labels with as many decimals as the range needs; NaN (a glass bead, whose filling factor is undefined) is grey.
A vector or tensor field is coloured by its magnitude, and the colour bar's range and title (with the unit) are
the magnitude's. The walls of the scene that cross the view are drawn as black lines; a length scale stands at
the lower left.
Fields are those of `mpisph.io.vtu.point_data`.

Under MPI (`comm`) each rank renders a contiguous range of the frames; the colour range and camera are agreed
over all ranks, and rank 0 writes the movie. pyvista (the optional extra `mpisph[render]`) is imported only when
rendering; a movie is written when imageio and imageio-ffmpeg are importable.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import tomllib
from pathlib import Path

import numpy as np

from mpisph.errors import one_line

from .snapshot import SnapshotError, list_snapshots, read_snapshot, scan_snapshots
from .vtu import point_data, unit_of

SLAB_HALF_WIDTH = 1.5  # in units of the mean smoothing length
H_OVER_DX = 1.25  # typical h / particle spacing, to size the drawn points
INSTALL_HINT = "pip install 'mpisph[render]' (or pip install pyvista)"
PLANES = ("auto", "xy", "xz", "yz")
N_LABELS = 6  # colour-bar tick labels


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


def slab_mask(x: np.ndarray, h: np.ndarray, center: float | None = None, axis: int = 2) -> np.ndarray:
    """Particles to draw: all in 2D; |x_axis - center| < 1.5 mean(h) in 3D (center default: middle of x_axis)."""
    if x.shape[1] == 2 or len(x) == 0:
        return np.ones(len(x), dtype=bool)
    c = x[:, axis]
    mid = 0.5 * (c.min() + c.max()) if center is None else center
    return np.abs(c - mid) < SLAB_HALF_WIDTH * float(np.mean(h))


def impact_axis(scene_toml: str, dim: int) -> int:
    """Axis of the impact: the first wall's normal, else the largest body velocity component, else the last axis."""
    try:
        sc = tomllib.loads(scene_toml) if scene_toml else {}
    except tomllib.TOMLDecodeError:
        sc = {}
    walls = sc.get("walls") or []
    if walls and walls[0].get("axis") in "xyz"[:dim]:
        return "xyz".index(walls[0]["axis"])
    v = np.array([np.abs(np.asarray(b.get("velocity") or [0.0] * dim, dtype=float)) for b in sc.get("bodies", [])])
    return int(np.argmax(v.max(axis=0))) if v.size and v.max() > 0 else dim - 1


def view_plane(plane: str, scene_toml: str, dim: int) -> tuple[int, int, int]:
    """(right axis, up axis, normal axis) of the cut; 'auto' holds the impact axis (up when it is z)."""
    if dim == 2:
        return 0, 1, 2
    if plane not in PLANES:
        raise ValueError(f"render plane = {plane!r}: allowed {', '.join(PLANES)}")
    if plane == "auto":
        imp = impact_axis(scene_toml, dim)
        plane = "xz" if imp == 2 else "xy"  # the cut's normal: z, or y when the impact is along z
    a, b = ("xyz".index(c) for c in plane)
    return a, b, 3 - a - b


def label_format(lo: float, hi: float, n_labels: int = N_LABELS) -> str:
    """printf format whose labels at n_labels even steps over [lo, hi] are all distinct."""
    step = (hi - lo) / max(n_labels - 1, 1)
    big = max(abs(lo), abs(hi))
    if step <= 0 or not np.isfinite(step):
        return "%.3g"
    if big >= 1e5 or big < 1e-3:
        digits = max(1, int(np.ceil(np.log10(big / step))) + 1) if big > 0 else 2
        return f"%.{min(digits, 10)}g"
    return f"%.{max(0, int(np.ceil(-np.log10(step))))}f"


def _finite_range(values: list[np.ndarray]) -> tuple[float, float]:
    v = np.concatenate([np.ravel(a) for a in values]) if values else np.zeros(0)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.inf, -math.inf
    return float(v.min()), float(v.max())


def _widen(lo: float, hi: float) -> tuple[float, float]:
    if not lo <= hi:
        return 0.0, 1.0
    return (lo, hi) if hi > lo else (lo - 0.5 * abs(lo) - 0.5, hi + 0.5 * abs(hi) + 0.5)


def drawn_values(a: np.ndarray) -> np.ndarray:
    """The values a frame colours: a scalar field as it is, a vector or (flattened) tensor by its magnitude
    (Euclidean, Frobenius), so that the colour range is the range of what is drawn."""
    a = np.asarray(a, dtype=np.float64)
    return a if a.ndim == 1 else np.sqrt(np.sum(a * a, axis=1))


def colour_title(field: str, ndim: int) -> str:
    """The colour bar's title: the field (|field| for a magnitude) and its unit."""
    name = field.replace("_", " ")
    unit = unit_of(field)
    unit = "" if unit in (None, "1") else unit
    if ndim > 1:  # two lines: the scalar bar's title is as wide as the bar
        return f"{name}\n(magnitude{', ' + unit if unit else ''})"
    return f"{name} ({unit})" if unit else name


def scale_length(extent_m: float) -> float:
    """A round length (1, 2 or 5 x 10^k m) of about a fifth of `extent_m`, for the length scale."""
    target = 0.2 * extent_m * (1.0 + 1e-9)  # a round fifth itself is taken
    k = math.floor(math.log10(target))
    return max(f * 10.0 ** k for f in (1.0, 2.0, 5.0) if f * 10.0 ** k <= target)


def wall_lines(scene_toml: str, axes: tuple[int, int, int]) -> list[tuple[int, float]]:
    """(view axis 0 or 1, position m) of each wall of the recorded scene whose plane crosses the view."""
    try:
        walls = tomllib.loads(scene_toml).get("walls", []) if scene_toml else []
    except tomllib.TOMLDecodeError:
        return []
    out = []
    for w in walls:
        a = "xyz".find(str(w.get("axis", "")))
        if a in axes[:2]:
            out.append((axes.index(a), float(w.get("position", 0.0))))
    return out


def _frame(path: Path, field: str, axes: tuple[int, int, int], at: float | None):
    """(points in the view's coordinates (n, 3), drawn values, mean h, meta, ndim of the field) of the particles
    drawn from one snapshot."""
    arrays, meta = read_snapshot(path)
    points, data = point_data(arrays, meta)
    if field not in data:
        raise ValueError(f"render field = {field!r}: allowed {', '.join(sorted(data))}")
    keep = slab_mask(arrays["x"], arrays["h"], at, axes[2])
    view = np.zeros((int(keep.sum()), 3))
    view[:, 0], view[:, 1] = points[keep, axes[0]], points[keep, axes[1]]
    a = np.asarray(data[field])
    return view, drawn_values(a[keep]), float(np.mean(arrays["h"])), meta, a.ndim


def _agree(comm, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Elementwise min of `lo` and max of `hi` over all ranks (unchanged without comm)."""
    if comm is None:
        return lo, hi
    both = comm.allgather((lo, hi))
    return np.min([b[0] for b in both], axis=0), np.max([b[1] for b in both], axis=0)


def render(snapshot_dir: str | os.PathLike, out_dir: str | os.PathLike | None = None,
           field: str = "filling_factor", *, clim: tuple[float, float] | None = None, plane: str = "auto",
           at: float | None = None, window_size: tuple[int, int] = (1024, 768), movie: bool = True,
           comm=None, snaps: list[Path] | None = None) -> list[Path]:
    """One PNG per complete snapshot in `snapshot_dir` (or of `snaps`, the complete ones a caller has already
    scanned for), written to `out_dir` (default `snapshot_dir`/png).

    Returns the PNG paths of all frames in snapshot order (on every rank). With `movie`, rank 0 also writes
    `out_dir`/FIELD.mp4 when imageio-ffmpeg is importable (see `make_movie`). Raises RenderUnavailable when
    pyvista is missing, ValueError for an unknown field or plane.
    """
    pv = _pyvista()
    snaps = list_snapshots(snapshot_dir) if snaps is None else snaps
    if not snaps:
        return []
    out = Path(out_dir) if out_dir is not None else Path(snapshot_dir) / "png"
    rank, size = (comm.rank, comm.size) if comm is not None else (0, 1)
    if rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    arrays0, meta0 = read_snapshot(snaps[0])
    dim = arrays0["x"].shape[1]
    axes = view_plane(plane, meta0.get("scene_toml", ""), dim)
    if at is None and dim == 3 and len(arrays0["x"]):
        c = arrays0["x"][:, axes[2]]
        at = 0.5 * float(c.min() + c.max())
    first = _frame(snaps[0], field, axes, at)  # every rank checks the field before any collective
    mine = snaps[rank * len(snaps) // size:(rank + 1) * len(snaps) // size]
    frames = {s: _frame(s, field, axes, at) for s in mine}
    # one camera and one colour range for all frames: the extent and field range over every rank's frames
    pts = np.concatenate([f[0] for f in frames.values()] or [np.zeros((0, 3))])
    vlo, vhi = _finite_range([f[1] for f in frames.values()])
    lo = np.array([*(pts.min(axis=0) if len(pts) else [np.inf] * 3), vlo])
    mean_h = max([f[2] for f in frames.values()] or [0.0])
    hi = np.array([*(pts.max(axis=0) if len(pts) else [-np.inf] * 3), vhi, mean_h])
    lo, hi = _agree(comm, lo, hi)
    if comm is not None:
        comm.barrier()  # rank 0 made the folder
    if clim is None:
        clim = _widen(float(lo[3]), float(hi[3]))
    walls = wall_lines(meta0.get("scene_toml", ""), axes)
    for axis, pos in walls:  # the frame holds the walls too
        lo[axis], hi[axis] = min(lo[axis], pos), max(hi[axis], pos)
    pad = hi[4] / H_OVER_DX  # m: about a particle spacing, so that the outermost drawn squares stay in the frame
    lo, hi = (lo[:3] - pad, hi[:3] + pad) if np.isfinite(lo[:3]).all() else (np.zeros(3), np.ones(3))
    extent = np.maximum(hi - lo, 1e-12)
    # the bodies fill the left 80 % of the frame; the colour bar stands on the right
    pixels_per_m = 0.9 * min(0.8 * window_size[0] / extent[0], window_size[1] / extent[1])
    shift = 0.08 * window_size[0] / pixels_per_m
    names = "xyz"
    cut = "" if dim == 2 else f", cut {names[axes[2]]} = {1e3 * at:.3f} mm"
    caption = f"{names[axes[0]]} right, {names[axes[1]]} up{cut}"
    title = colour_title(field, first[4])
    bar = scale_length(float(extent[0]))
    for s, (points, values, mean_h, meta, _) in frames.items():
        cloud = pv.PolyData(points)
        cloud[field] = values
        pl = pv.Plotter(off_screen=True, window_size=list(window_size))
        pl.set_background("white")
        size_px = max(1.0, pixels_per_m * mean_h / H_OVER_DX)
        pl.add_mesh(cloud, scalars=field, cmap="viridis", clim=clim, nan_color="lightgray", point_size=size_px,
                    render_points_as_spheres=False,
                    scalar_bar_args={"title": title, "color": "black", "vertical": True,
                                     "n_labels": N_LABELS, "fmt": label_format(*clim),
                                     "position_x": 0.86, "position_y": 0.1, "width": 0.08, "height": 0.8})
        pl.add_text(f"t = {1e3 * meta['time']:.3f} ms\n{caption}", position="upper_left", font_size=12,
                    color="black")
        for axis, pos in walls:  # the target's plane, across the frame
            a, b = [lo[0], pos, 0.0], [hi[0], pos, 0.0]
            if axis == 0:
                a, b = [pos, lo[1], 0.0], [pos, hi[1], 0.0]
            pl.add_mesh(pv.Line(a, b), color="black", line_width=3)
        y0 = lo[1] + 0.02 * extent[1]  # the length scale, lower left
        pl.add_mesh(pv.Line([lo[0], y0, 0.0], [lo[0] + bar, y0, 0.0]), color="black", line_width=4)
        pl.add_point_labels([[lo[0] + 0.5 * bar, y0 + 0.03 * extent[1], 0.0]], [f"{1e3 * bar:g} mm"], show_points=False,
                            shape=None, text_color="black", font_size=12, always_visible=True)
        pl.view_xy()
        pl.enable_parallel_projection()
        center = 0.5 * (lo + hi)
        pl.camera.focal_point = (center[0] + shift, center[1], 0.0)
        pl.camera.position = (center[0] + shift, center[1], 10.0 * float(extent.max()))
        pl.camera.parallel_scale = 0.5 * window_size[1] / pixels_per_m
        pl.screenshot(str(_png(out, s, field)))
        pl.close()
    if comm is not None:
        comm.barrier()  # every frame written before rank 0 joins them
    pngs = [_png(out, s, field) for s in snaps]
    if movie and rank == 0:
        make_movie(pngs, out / f"{field}.mp4")
    return pngs


def _png(out: Path, snap: Path, field: str) -> Path:
    return out / f"{snap.stem}_{field}.png"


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


def main_render(argv: list[str], comm=None) -> int:
    """`python -m mpisph render DIR [--out OUT] [--field F] [--plane P] [--at POS] [--clim LOW HIGH] [--no-movie]`;
    argv holds the arguments after `render`. Under MPI (`comm`) the ranks share the frames; an error is raised
    (the command line prints it once and aborts every rank) instead of returned."""
    ap = argparse.ArgumentParser(prog="mpisph render", description="Render the snapshots of a run folder to PNG "
                                 "frames (off-screen) coloured by a field, and a movie when imageio-ffmpeg is present. "
                                 "Under mpirun each rank renders its own range of frames.")
    ap.add_argument("snapshot_dir", help="folder holding snap_NNNNNN.h5 files")
    ap.add_argument("--out", default=None, help="output folder (default SNAPSHOT_DIR/png)")
    ap.add_argument("--field", default="filling_factor", help="point-data field to colour by (default filling_factor)")
    ap.add_argument("--plane", default="auto", choices=PLANES,
                    help="3D: the plane shown, first axis to the right (default auto: the plane through the impact axis)")
    ap.add_argument("--at", type=float, default=None, metavar="POS",
                    help="3D: position of the cut along the plane's normal, m (default the middle of the first snapshot)")
    ap.add_argument("--clim", nargs=2, type=float, default=None, metavar=("LOW", "HIGH"),
                    help="colour range (default the range of the drawn values over all snapshots)")
    ap.add_argument("--no-movie", action="store_true", help="only PNG frames")
    args = ap.parse_args(argv)
    if args.clim and not args.clim[0] < args.clim[1]:
        ap.error(f"--clim {args.clim[0]} {args.clim[1]}: LOW must be below HIGH")
    kw = dict(clim=tuple(args.clim) if args.clim else None, plane=args.plane, at=args.at, comm=comm)
    root = comm is None or comm.rank == 0
    snaps, skipped = scan_snapshots(args.snapshot_dir)
    if root:
        for path, why in skipped:  # named, never passed over in silence
            print(f"mpisph render: warning: skipped {path.name}: {' '.join(why.split())}", file=sys.stderr)
    try:
        pngs = render(args.snapshot_dir, args.out, args.field, movie=False, snaps=snaps, **kw)
        movie = None if args.no_movie or not pngs or not root else make_movie(pngs, pngs[0].parent / f"{args.field}.mp4")
    except (RenderUnavailable, SnapshotError, ValueError, OSError) as e:
        if comm is not None:
            raise
        print(f"mpisph render: error: {one_line(e)}", file=sys.stderr)
        return 2
    if not pngs:
        if root:
            print(f"mpisph render: error: no complete snapshot (snap_NNNNNN.h5) in {args.snapshot_dir}",
                  file=sys.stderr)
        return 1
    if root:
        note = f" and the movie {movie}" if movie else "" if args.no_movie else " (no movie: pip install imageio-ffmpeg)"
        ranks = f" on {comm.size} ranks" if comm is not None else ""
        print(f"wrote {len(pngs)} frames{ranks} to {pngs[0].parent}{note}")
    return 0


if __name__ == "__main__":
    sys.exit(main_render(sys.argv[1:]))
