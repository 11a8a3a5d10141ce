"""HDF5 snapshots of the owned particles: crash-safe writing and checked reading (the public API).

A snapshot `snap_NNNNNN.h5` holds one dataset per particle field (first axis the particle; vectors (N, d),
tensors (N, d, d)) with the SI `unit` and `description` of `mpisph.solver.particles.FIELDS`, and the run's metadata
(time in s, step, dt in s, n_ranks, decomposition, the resolved scene TOML, code version, ...) as file
attributes. Three layouts, all read the same way:

- ``single``: one plain file (serial runs, comm None or of size 1);
- ``virtual`` (parallel runs with serial h5py, the PyPI default): rank r writes `snap_NNNNNN.d/rank_RRRR.h5`,
  then rank 0 writes the master `snap_NNNNNN.h5` whose datasets are HDF5 virtual datasets concatenating the
  rank files in rank order by relative path (the output folder can be moved);
- ``mpio`` (h5py built with MPI): one file written collectively, each rank at the offset given by an exscan
  of the owned counts.

Nothing is published half-written: every file is written under a temporary name, fsynced and renamed, and
the master is renamed (os.replace, atomic) LAST; its attribute `complete` = 1 is set only once all data is
in. Every file but the `mpio` layout's is built in memory and then written with plain writes, so a full disk
raises one `NoSpaceError` (what the snapshot needed and what was free, in MB; before a byte is written when the
free space already falls short) and HDF5 never fails mid-file (`mpisph.io.atomic`); the `mpio` layout checks
its size estimate against the free space first. A run killed by SIGKILL mid-write therefore leaves every
earlier snapshot intact; SIGTERM and SIGINT are held back until the write is published, then delivered
(`write_snapshot`). Rewriting an existing
index replaces it atomically (single, mpio) or first removes it (virtual). Readers check the format, the
required attributes, `complete`, row counts, and (virtual layout) that every rank file exists and belongs
to the same write (a random token), because HDF5 silently reads a missing source as fill values.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import h5py
import numpy as np

from mpisph.errors import one_line
from mpisph.solver.particles import FIELDS, Particles, field_shape

from .atomic import NoSpaceError  # noqa: F401 (raised by the writers: part of this API)
from .signals import signals_deferred
from .snapshot_format import (FORMAT, FORMAT_VERSION, HIDDEN, LAYOUT_GROUP, LAYOUTS, NAME_RE, REQUIRED_META,
                              RESERVED, SnapshotError, rank_file_name, snapshot_index, snapshot_name)
from .writer_mpio import write_mpio
from .writer_single import write_single
from .writer_virtual import write_virtual


# ---- writing ------------------------------------------------------------------------------------------
def write_snapshot(out_dir: str | os.PathLike, index: int, particles: Particles, meta: dict, comm=None,
                   *, layout: str | None = None) -> Path:
    """Write the owned rows of every field of `particles` as snapshot `index` in `out_dir`; collective.

    `meta` must hold time (s), step, dt (s), decomposition (str) and scene_toml (str); n_ranks and code_version
    default to the communicator size and the installed mpisph version. Every value is stored as a file
    attribute (str, numbers, bools and numeric lists directly; anything else JSON-encoded). `layout` forces
    one of 'single' (size 1 only), 'virtual', 'mpio'; by default 'mpio' when h5py has MPI and the
    communicator has several ranks, else 'virtual' in parallel and 'single' in serial.
    Returns the path of the master file on every rank. Input errors raise ValueError on every rank; an
    I/O error on one rank is gathered and raised as SnapshotError on all, except inside the collective
    HDF5 calls of the 'mpio' layout, where the MPI library decides (the caller's abort handler applies). A
    snapshot that does not fit in the free space raises `NoSpaceError` (an OSError: the MB it needed and the MB
    free) on every rank, before a byte is written ('single': also when the disk fills meanwhile; in parallel a
    rank file that meets a full disk is gathered as SnapshotError with the same text).

    A SIGTERM or SIGINT arriving during the write is held back until the snapshot is published (or the write
    failed) and then re-raised, so a batch system's SIGTERM ends the run with a finished snapshot; a second
    such signal acts at once. (A Python handler that raises, run inside h5py's clean-up callbacks, would
    otherwise have its exception swallowed and the run go on.) SIGKILL cannot be held: the atomic publish
    covers it.
    """
    with signals_deferred():
        return _write_snapshot(out_dir, index, particles, meta, comm, layout)


def _write_snapshot(out_dir, index, particles, meta, comm, layout) -> Path:
    out_dir = Path(out_dir)
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < 0:
        raise ValueError(f"snapshot index = {index!r}: allowed a non-negative integer")
    index = int(index)
    size = 1 if comm is None else comm.Get_size()
    if layout is None:
        layout = "single" if size == 1 else ("mpio" if h5py.get_config().mpi else "virtual")
    if layout not in LAYOUTS:
        raise ValueError(f"snapshot layout = {layout!r}: allowed {', '.join(LAYOUTS)}")
    if layout == "single" and size > 1:
        raise ValueError(f"snapshot layout = 'single' needs one rank, got {size}: allowed 'virtual' or 'mpio'")
    if layout == "mpio" and not h5py.get_config().mpi:
        raise ValueError("snapshot layout = 'mpio' needs h5py built with MPI (h5py.get_config().mpi is False)")

    local_err = _check_particles(particles)
    full_meta = dict(meta)
    full_meta.setdefault("n_ranks", size)
    full_meta.setdefault("code_version", _code_version())
    try:
        attrs, json_keys = _encode_meta(full_meta)
    except ValueError as e:
        attrs, json_keys, local_err = {}, [], local_err or str(e)
    shape_sig = (particles.dim, tuple(particles.names),
                 tuple(str(particles.arrays[k].dtype) for k in particles.names))
    if layout == "single":
        if local_err:
            raise ValueError(local_err)
        return write_single(out_dir, index, particles, attrs, json_keys)
    if comm is None:
        raise ValueError(f"snapshot layout = {layout!r} needs a communicator: allowed 'single' with comm None")

    # Agree on everything before touching the disk, so a bad input raises on every rank instead of hanging.
    info = comm.allgather((local_err, shape_sig, int(particles.n_local)))
    errs = [f"rank {r}: {e}" for r, (e, _, _) in enumerate(info) if e]
    if not errs and any(s != info[0][1] for _, s, _ in info):
        errs = [f"ranks disagree on dim/fields/dtypes: rank 0 has {info[0][1]}, "
                f"rank {next(r for r, (_, s, _) in enumerate(info) if s != info[0][1])} differs"]
    if errs:
        raise ValueError(f"write_snapshot {out_dir / snapshot_name(index)}: {errs[0]}")
    counts = [n for _, _, n in info]
    # the master and all its attributes come from rank 0
    attrs, json_keys = comm.bcast((attrs, json_keys), root=0)
    if layout == "mpio":
        return write_mpio(out_dir, index, particles, attrs, json_keys, counts, comm)
    return write_virtual(out_dir, index, particles, attrs, json_keys, counts, comm)


def _check_particles(p: Particles) -> str | None:
    """None when `p` can be written, else a one-line reason."""
    if p.dim not in (2, 3):
        return f"particles.dim = {p.dim!r}: allowed 2 or 3"
    if "gid" not in p.names:
        return "particles have no 'gid' field: every snapshot needs global ids"
    n = p.n_local
    for k in p.names:
        if k not in FIELDS:
            return f"field {k!r} is not in mpisph.solver.particles.FIELDS (allowed: {', '.join(FIELDS)})"
        a = p.arrays[k]
        want = field_shape(k, len(a), p.dim)
        if a.shape != want:
            return f"field {k!r} has shape {a.shape}, expected {want}"
        if a.dtype != np.dtype(FIELDS[k].dtype):
            return f"field {k!r} has dtype {a.dtype}, expected {FIELDS[k].dtype}"
    if not 0 <= n <= len(p):
        return f"particles.n_local = {n}: allowed 0 .. {len(p)}"
    return None


def _code_version() -> str:
    try:
        from importlib.metadata import version

        return version("mpisph")
    except Exception:  # not installed (source tree on sys.path)
        return "unknown"


def _encode_meta(meta: dict) -> tuple[dict, list[str]]:
    """Attribute values for `meta` and the keys stored as JSON text."""
    missing = [k for k in REQUIRED_META if k not in meta]
    if missing:
        raise ValueError(f"snapshot meta lacks {', '.join(map(repr, missing))} (required: {', '.join(REQUIRED_META)})")
    attrs, json_keys = {}, []
    for k, v in meta.items():
        if not isinstance(k, str) or not k:
            raise ValueError(f"snapshot meta key {k!r}: allowed non-empty strings")
        if k in RESERVED:
            raise ValueError(f"snapshot meta key {k!r} is reserved (reserved: {', '.join(RESERVED)})")
        if isinstance(v, (str, bool, int, float, np.integer, np.floating, np.bool_)):
            attrs[k] = v
            continue
        if isinstance(v, (list, tuple, np.ndarray)):
            try:
                a = np.asarray(v)
            except ValueError:  # ragged
                a = None
            if a is not None and a.ndim >= 1 and a.size and a.dtype.kind in "biuf":
                attrs[k] = a
                continue
            if isinstance(v, np.ndarray):
                v = v.tolist()
        try:
            attrs[k] = json.dumps(v, allow_nan=True)
        except TypeError:
            raise ValueError(f"snapshot meta {k!r} = {v!r}: allowed str, numbers, bools, lists or "
                             "JSON-able values") from None
        json_keys.append(k)
    return attrs, json_keys

# ---- reading ------------------------------------------------------------------------------------------
def _decode(v):
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.ndarray):
        return [_decode(x) for x in v.tolist()] if v.dtype.kind in "OSU" else v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return v


def _fail(path: Path, what: str) -> SnapshotError:
    return SnapshotError(f"{path}: {' '.join(what.split())}")


def _validate(f: h5py.File, path: Path) -> dict:
    """Check an open master file; return its metadata or raise SnapshotError."""
    a = f.attrs
    fmt = _decode(a.get("format"))
    if fmt != FORMAT:
        raise _fail(path, f"not an mpisph snapshot (attribute 'format' is {fmt!r}, expected {FORMAT!r})")
    version = _decode(a.get("format_version"))
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise _fail(path, f"format_version {version!r} is not readable by this code (reads <= {FORMAT_VERSION})")
    needed = REQUIRED_META + ("complete", "layout", "dim", "n_total", "fields", "token")
    missing = [k for k in needed if k not in a]
    if missing:
        raise _fail(path, f"missing attributes {', '.join(missing)}")
    if _decode(a["complete"]) != 1:
        raise _fail(path, "incomplete snapshot (attribute complete is not 1): its write did not finish")
    layout, dim, n_total = _decode(a["layout"]), _decode(a["dim"]), _decode(a["n_total"])
    if layout not in LAYOUTS:
        raise _fail(path, f"layout {layout!r} unknown (allowed {', '.join(LAYOUTS)})")
    names = [k for k in _decode(a["fields"]).split(",") if k]
    for k in names:
        if k not in f or not isinstance(f[k], h5py.Dataset):
            raise _fail(path, f"dataset {k!r} listed in 'fields' is missing")
        want = field_shape(k, n_total, dim) if k in FIELDS else None
        if want is not None and f[k].shape != want:
            raise _fail(path, f"dataset {k!r} has shape {f[k].shape}, expected {want}")
    try:
        counts = [int(c) for c in f[LAYOUT_GROUP]["rank_counts"][()]]
    except (KeyError, OSError) as e:
        raise _fail(path, f"cannot read {LAYOUT_GROUP}/rank_counts ({one_line(e)})") from None
    if sum(counts) != n_total:
        raise _fail(path, f"rank row counts add up to {sum(counts)}, but n_total is {n_total}")
    if layout == "virtual" and n_total > 0:
        rank_dir = _decode(a.get("rank_dir", ""))
        if not isinstance(rank_dir, str) or not rank_dir or "/" in rank_dir or rank_dir in (".", ".."):
            raise _fail(path, f"attribute rank_dir = {rank_dir!r} does not name a folder beside the master")
        _validate_rank_files(path, rank_dir, _decode(a["token"]), names, counts)
    json_keys = [k for k in _decode(a.get("json_attrs", "")).split(",") if k]
    meta = {}
    for k, v in a.items():
        if k in HIDDEN:
            continue
        v = _decode(v)
        meta[k] = json.loads(v) if k in json_keys else v
    meta["fields"] = names
    meta["rank_counts"] = counts
    return meta


def _validate_rank_files(path: Path, rank_dir: str, token: str, names: list[str], counts: list[int]) -> None:
    for r, c in enumerate(counts):
        rel = f"{rank_dir}/{rank_file_name(r)}"
        rf = path.parent / rel
        if not rf.is_file():
            raise _fail(path, f"rank file {rel} is missing ({len(counts)} ranks wrote this snapshot)")
        try:
            with h5py.File(rf, "r") as g:
                if _decode(g.attrs.get("token")) != token:
                    raise _fail(path, f"rank file {rel} belongs to another write (token mismatch)")
                for k in names:
                    if k not in g:
                        raise _fail(path, f"rank file {rel} lacks dataset {k!r}")
                    if g[k].shape[0] != c:
                        raise _fail(path, f"rank file {rel} has {g[k].shape[0]} rows of {k!r}, the master expects {c}")
        except OSError as e:
            raise _fail(path, f"rank file {rel} is unreadable ({one_line(e)})") from None


def _open(path: Path) -> h5py.File:
    if not path.is_file():
        raise _fail(path, "no such snapshot file")
    try:
        return h5py.File(path, "r")
    except OSError as e:
        raise _fail(path, f"not a readable HDF5 file, truncated or corrupt ({one_line(e)})") from None


def inspect_snapshot(path: str | os.PathLike) -> dict:
    """Validate a snapshot without reading its particle data; return its metadata (SnapshotError if unusable)."""
    path = Path(path)
    with _open(path) as f:
        try:
            return _validate(f, path)
        except (OSError, KeyError, TypeError, ValueError) as e:
            if isinstance(e, SnapshotError):
                raise
            raise _fail(path, f"damaged snapshot ({one_line(e)})") from None


def _read_rows(path: Path, meta: dict, start: int, stop: int) -> dict[str, np.ndarray]:
    arrays = {}
    with _open(path) as f:
        try:
            for k in meta["fields"]:
                arrays[k] = f[k][start:stop]
        except (OSError, KeyError) as e:
            raise _fail(path, f"cannot read particle data ({one_line(e)})") from None
    return arrays


def read_snapshot(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], dict]:
    """All rows of every field and the metadata of a complete snapshot; SnapshotError if it is unusable.

    The meta dict holds the writer's meta (values as str/int/float/bool/list) plus layout, index, dim,
    n_total, fields (list) and rank_counts (list).
    """
    path = Path(path)
    meta = inspect_snapshot(path)
    return _read_rows(path, meta, 0, meta["n_total"]), meta


def read_snapshot_rows(path: str | os.PathLike, comm=None) -> tuple[dict[str, np.ndarray], dict]:
    """A contiguous share of the rows for this rank (collective): rows [r N / P, (r + 1) N / P).

    For resuming on a different rank count; the domain layer redistributes afterwards. Rank 0 validates the
    snapshot and broadcasts the verdict, so every rank raises the same SnapshotError. meta gains row_start and
    row_stop.
    """
    path = Path(path)
    if comm is None or comm.Get_size() == 1:
        arrays, meta = read_snapshot(path)
        meta.update(row_start=0, row_stop=meta["n_total"])
        return arrays, meta
    rank, size = comm.Get_rank(), comm.Get_size()
    verdict = None
    if rank == 0:
        try:
            verdict = inspect_snapshot(path)
        except SnapshotError as e:
            verdict = str(e)
    verdict = comm.bcast(verdict, root=0)
    if isinstance(verdict, str):
        raise SnapshotError(verdict)
    meta = verdict
    n = meta["n_total"]
    start, stop = (n * rank) // size, (n * (rank + 1)) // size
    arrays = _read_rows(path, meta, start, stop)
    meta.update(row_start=start, row_stop=stop)
    return arrays, meta


def _candidates(out_dir: Path) -> list[Path]:
    if not out_dir.is_dir():
        return []
    found = [e for e in out_dir.iterdir() if NAME_RE.match(e.name) and e.is_file()]
    return sorted(found, key=snapshot_index)


def scan_snapshots(out_dir: str | os.PathLike) -> tuple[list[Path], list[tuple[Path, str]]]:
    """(complete readable snapshots sorted by index, [(skipped file, the one-line reason), ...]) of `out_dir`."""
    good, skipped = [], []
    for c in _candidates(Path(out_dir)):
        try:
            inspect_snapshot(c)
        except SnapshotError as e:
            skipped.append((c, str(e)))
            continue
        good.append(c)
    return good, skipped


def list_snapshots(out_dir: str | os.PathLike) -> list[Path]:
    """Complete, readable snapshots in `out_dir`, sorted by index (incomplete or damaged ones are skipped:
    `scan_snapshots` says which and why)."""
    return scan_snapshots(out_dir)[0]


def latest_snapshot(out_dir: str | os.PathLike, skipped: list | None = None) -> Path | None:
    """The complete snapshot with the highest index in `out_dir`, or None; the newer candidates that could not
    be used are appended to `skipped` as (path, reason) when a list is given."""
    for c in reversed(_candidates(Path(out_dir))):
        try:
            inspect_snapshot(c)
        except SnapshotError as e:
            if skipped is not None:
                skipped.append((c, str(e)))
            continue
        return c
    return None


# ---- the run's state beside a snapshot --------------------------------------------------------------------
def run_state_path(snapshot: str | os.PathLike) -> Path:
    """snap_000042.h5 -> snap_000042.state.json: the driver's state at that snapshot (counters, diagnostics)."""
    snapshot = Path(snapshot)
    return snapshot.with_name(snapshot.name[:-len(".h5")] + ".state.json")


def write_run_state(snapshot: str | os.PathLike, state: dict) -> Path:
    """Publish `state` (JSON values; its 'step' and 'time' name the snapshot it belongs to) atomically beside
    snapshot path `snapshot`, before the snapshot itself is written (one process: rank 0). A full disk raises
    `NoSpaceError` (the MB needed and free) and leaves no temporary."""
    from .atomic import publish, tmp_name
    path = run_state_path(snapshot)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(tmp_name(path.name, os.urandom(4).hex()))
    publish(json.dumps(state, allow_nan=True).encode(), tmp, path, "the run state")
    return path


def read_run_state(snapshot: str | os.PathLike, meta: dict) -> tuple[dict | None, str]:
    """(the state written beside `snapshot` for the same step and time as its `meta`, '') or (None, why not)."""
    path = run_state_path(snapshot)
    if not path.is_file():
        return None, f"{path.name} is missing"
    try:
        state = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        return None, f"{path.name} is unreadable ({one_line(e)})"
    if not isinstance(state, dict) or state.get("step") != meta["step"] or state.get("time") != meta["time"]:
        return None, f"{path.name} belongs to another step than {Path(snapshot).name}"
    return state, ""
