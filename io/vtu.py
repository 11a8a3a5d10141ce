"""Convert snapshots to VTU point clouds plus a PVD time series that ParaView opens directly (offline).

One `snap_NNNNNN.vtu` per complete snapshot (meshio, one vertex cell per particle) and `snapshots.pvd`
listing them with their simulated times (s). Points are the positions in m (2D padded with z = 0). Point data:

- velocity (N, 3) m/s, density kg/m^3, pressure Pa (when stored), material, rank, gid;
- filling_factor phi = rho / rho_s (docs/PHYSICS.md: Solid SPH), from the first source present:
  a stored dataset `filling_factor` (or `phi`); a per-snapshot attribute `solid_density` (kg/m^3, one
  value for all particles); the attribute `solid_density_by_material` (a list indexed by `mat`: an entry
  > 0 is that material's rho_s, an entry <= 0 marks a dense non-porous material, phi = 1.0; NaN or a
  material beyond the list is unknown, phi = NaN). With none of them phi is NaN everywhere;
- stress sigma = -p I + S in Pa (tension positive, docs/PHYSICS.md conventions), flattened row-major to (N, 9);
  in 2D S is padded to 3 x 3 with zeros and -p sits on all three diagonal entries (plane strain with
  S_zz = 0). Written when p or S is stored; S alone also goes out as deviatoric_stress (N, 9);
- every other stored field under its own name (vectors padded to 3, tensors flattened to 9).

The field data holds `unit:<name>` for the points and every array whose unit is known (`unit_of`): the unit as
UTF-8 bytes (UInt8; meshio cannot read VTK's String arrays).
"""
from __future__ import annotations

import argparse
import os
import sys
import uuid
from pathlib import Path
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np

from mpisph.errors import one_line
from mpisph.fieldspec import TENSOR, VECTOR, of_rank
from mpisph.solver.particles import FIELDS

from .snapshot import SnapshotError, list_snapshots, read_snapshot, scan_snapshots

#: VTU names of the stored fields that are renamed; positions become the points
RENAMED = {"v": "velocity", "rho": "density", "p": "pressure", "mat": "material", "m": "mass",
           "h": "smoothing_length", "S": "deviatoric_stress"}


def filling_factor(arrays: dict[str, np.ndarray], meta: dict) -> np.ndarray:
    """phi = rho / rho_s per particle from the sources listed in the module docstring (NaN where unknown)."""
    for name in ("filling_factor", "phi"):
        if name in arrays:
            return np.asarray(arrays[name], dtype=np.float64)
    rho = np.asarray(arrays["rho"], dtype=np.float64)
    rho_s = meta.get("solid_density")
    if isinstance(rho_s, (int, float)) and not isinstance(rho_s, bool) and rho_s > 0:
        return rho / float(rho_s)
    table = meta.get("solid_density_by_material")
    phi = np.full(rho.shape, np.nan)
    if table is None or "mat" not in arrays:
        return phi
    table = np.asarray(table, dtype=np.float64).ravel()
    mat = np.asarray(arrays["mat"])
    known = (mat >= 0) & (mat < len(table))
    rs = np.full(rho.shape, np.nan)
    rs[known] = table[mat[known]]
    porous = rs > 0
    phi[porous] = rho[porous] / rs[porous]
    phi[rs <= 0] = 1.0
    return phi


def point_data(arrays: dict[str, np.ndarray], meta: dict) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Points (N, 3) in m and the VTU point-data arrays of one snapshot (see the module docstring)."""
    points = VECTOR.padded(np.asarray(arrays["x"], dtype=np.float64))
    n = len(points)
    data: dict[str, np.ndarray] = {}
    for k, a in arrays.items():
        if k == "x":
            continue
        shape = FIELDS[k].shape if k in FIELDS else of_rank(a.ndim)  # its VTU mapping (`Shape.vtk`)
        data[RENAMED.get(k, k)] = shape.vtk(a)
    if "rho" in arrays:
        data["filling_factor"] = filling_factor(arrays, meta)
    if "rank" not in arrays:
        counts = meta.get("rank_counts") or [n]
        data["rank"] = np.repeat(np.arange(len(counts), dtype=np.int32), counts)
    if "p" in arrays or "S" in arrays:
        sigma = TENSOR.padded(arrays["S"]) if "S" in arrays else np.zeros((n, 3, 3))
        if "p" in arrays:
            sigma -= np.asarray(arrays["p"], dtype=np.float64)[:, None, None] * np.eye(3)
        data["stress"] = sigma.reshape(n, 9)
    return points, data


#: units of the VTU arrays that are not stored fields under their own name
DERIVED_UNITS = {"filling_factor": "1", "stress": "Pa", "Points": "m"}


def unit_of(name: str) -> str | None:
    """Unit of the VTU array `name` (m, Pa, ...; '1' for a pure number), None when unknown."""
    if name in DERIVED_UNITS:
        return DERIVED_UNITS[name]
    field = next((k for k, v in RENAMED.items() if v == name), name)
    return FIELDS[field].unit if field in FIELDS else None


def _units_block(names) -> str:
    """A VTK XML <FieldData> holding `unit:<name>` (the unit's UTF-8 bytes, UInt8) for each known array.

    UInt8 rather than VTK's String arrays, which meshio cannot read back; pyvista: bytes(field_data[key])."""
    rows = []
    for name in ["Points", *names]:
        unit = unit_of(name)
        if unit is None:
            continue
        code = unit.encode()
        rows.append(f'<DataArray type="UInt8" Name={quoteattr("unit:" + name)} NumberOfTuples="{len(code)}" '
                    f'format="ascii">{" ".join(map(str, code))}</DataArray>')
    return "<FieldData>\n" + "\n".join(rows) + "\n</FieldData>\n" if rows else ""


def _add_units(path: Path, names) -> None:
    """Insert the units block into the meshio-written file `path`, before its <Piece>."""
    text = path.read_bytes()
    at = text.find(b"<Piece ")
    if at < 0:
        raise ValueError(f"{path}: no <Piece> in the VTU meshio wrote")
    path.write_bytes(text[:at] + _units_block(names).encode() + text[at:])


def write_vtu(path: Path, points: np.ndarray, data: dict[str, np.ndarray]) -> Path:
    """Write one vertex-cell point cloud atomically (meshio leaves a partial file when it fails), with the unit
    of each array in its field data (`unit:<name>`)."""
    cells = [("vertex", np.arange(len(points), dtype=np.int64).reshape(-1, 1))]
    tmp = path.with_name(f".{path.name}.tmp-{uuid.uuid4().hex}")
    try:
        meshio.write(tmp, meshio.Mesh(points, cells, point_data=data), file_format="vtu")
        _add_units(tmp, data)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_pvd(path: Path, entries: list[tuple[float, str]]) -> Path:
    """A ParaView collection: (time in s, file name relative to the .pvd) per data set."""
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
             "  <Collection>"]
    for t, name in entries:
        lines.append(f'    <DataSet timestep="{float(t)!r}" group="" part="0" file={quoteattr(name)}/>')
    lines += ["  </Collection>", "</VTKFile>", ""]
    tmp = path.with_name(f".{path.name}.tmp-{uuid.uuid4().hex}")
    tmp.write_text("\n".join(lines))
    os.replace(tmp, path)
    return path


def convert(snapshot_dir: str | os.PathLike, out_dir: str | os.PathLike | None = None,
            snaps: list[Path] | None = None) -> list[Path]:
    """Write snap_NNNNNN.vtu for every complete snapshot in `snapshot_dir` and snapshots.pvd listing them.

    Output goes to `out_dir` (default `snapshot_dir`/vtu). Returns the written paths, the .pvd last;
    an empty list when there is no complete snapshot.
    """
    snaps = list_snapshots(snapshot_dir) if snaps is None else snaps  # `snaps`: the caller's scan
    if not snaps:
        return []
    out = Path(out_dir) if out_dir is not None else Path(snapshot_dir) / "vtu"
    out.mkdir(parents=True, exist_ok=True)
    written, entries = [], []
    for s in snaps:
        arrays, meta = read_snapshot(s)
        points, data = point_data(arrays, meta)
        written.append(write_vtu(out / (s.stem + ".vtu"), points, data))
        entries.append((meta["time"], written[-1].name))
    written.append(write_pvd(out / "snapshots.pvd", entries))
    return written


def main_convert(argv: list[str]) -> int:
    """`python -m mpisph convert DIR [--out OUT]`; argv holds the arguments after `convert`."""
    ap = argparse.ArgumentParser(prog="mpisph convert",
                                 description="Convert the snapshots of a run folder to VTU files and a ParaView .pvd.")
    ap.add_argument("snapshot_dir", help="folder holding snap_NNNNNN.h5 files")
    ap.add_argument("--out", default=None, help="output folder (default SNAPSHOT_DIR/vtu)")
    args = ap.parse_args(argv)
    snaps, skipped = scan_snapshots(args.snapshot_dir)
    for path, why in skipped:  # named, never passed over in silence
        print(f"mpisph convert: warning: skipped {path.name}: {' '.join(why.split())}", file=sys.stderr)
    try:
        written = convert(args.snapshot_dir, args.out, snaps=snaps)
    except (SnapshotError, ValueError, OSError) as e:
        print(f"mpisph convert: error: {one_line(e)}", file=sys.stderr)
        return 2
    if not written:
        print(f"mpisph convert: error: no complete snapshot (snap_NNNNNN.h5) in {args.snapshot_dir}", file=sys.stderr)
        return 1
    print(f"wrote {len(written) - 1} VTU files; open {written[-1]} in ParaView")
    return 0


if __name__ == "__main__":
    sys.exit(main_convert(sys.argv[1:]))
