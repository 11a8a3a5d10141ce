"""HDF5 snapshots of the owned particles: crash-safe writing, checked reading, output cadence.

A snapshot `snap_NNNNNN.h5` holds one dataset per particle field (first axis the particle; vectors (N, d),
tensors (N, d, d)) with the SI `unit` and `description` of `mpisph.particles.FIELDS`, and the run's metadata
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
in. A run killed by SIGKILL mid-write therefore leaves every earlier snapshot intact; SIGTERM and SIGINT
are held back until the write is published, then delivered (`write_snapshot`). Rewriting an existing
index replaces it atomically (single, mpio) or first removes it (virtual). Readers check the format, the
required attributes, `complete`, row counts, and (virtual layout) that every rank file exists and belongs
to the same write (a random token), because HDF5 silently reads a missing source as fill values.
"""
from __future__ import annotations

import json
import math
import os
import re
import shutil
import signal
import threading
import uuid
from contextlib import contextmanager
from pathlib import Path

import h5py
import numpy as np

from mpisph.errors import one_line
from mpisph.particles import FIELDS, Particles, field_shape

FORMAT = "mpisph-snapshot"
FORMAT_VERSION = 1
#: metadata every snapshot carries (n_ranks and code_version are filled in when the caller omits them)
REQUIRED_META = ("time", "step", "dt", "n_ranks", "decomposition", "scene_toml", "code_version")
#: attributes the writer owns; a meta dict may not use these names
_RESERVED = ("format", "format_version", "complete", "layout", "dim", "n_total", "fields", "token",
             "json_attrs", "rank_dir", "index", "rank_counts", "row_start", "row_stop")
_HIDDEN = ("format", "format_version", "complete", "token", "json_attrs")
_LAYOUT_GROUP = "_layout"
_NAME_RE = re.compile(r"^snap_(\d{6,})\.h5$")
_DIR_RE = re.compile(r"^snap_(\d{6,})\.d$")
_TMP_RE = re.compile(r"^\.snap_\d{6,}\.(h5|d)\.tmp-[0-9a-f]+$")
LAYOUTS = ("single", "virtual", "mpio")


class SnapshotError(ValueError):
    """A snapshot that cannot be used: the one-line message names the file and what is wrong."""


def snapshot_name(index: int) -> str:
    """File name of snapshot `index`: snap_000042.h5."""
    return f"snap_{index:06d}.h5"


def snapshot_index(path: str | os.PathLike) -> int:
    """The index encoded in a snapshot file name (snap_000042.h5 -> 42)."""
    m = _NAME_RE.match(Path(path).name)
    if m is None:
        raise ValueError(f"snapshot path {str(path)!r}: name must look like snap_000042.h5")
    return int(m.group(1))


def rank_file_name(rank: int) -> str:
    """Name of rank `rank`'s file inside the snapshot's folder (virtual layout)."""
    return f"rank_{rank:04d}.h5"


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
    HDF5 calls of the 'mpio' layout, where the MPI library decides (the caller's abort handler applies).

    A SIGTERM or SIGINT arriving during the write is held back until the snapshot is published (or the write
    failed) and then re-raised, so a batch system's SIGTERM ends the run with a finished snapshot; a second
    such signal acts at once. (A Python handler that raises, run inside h5py's clean-up callbacks, would
    otherwise have its exception swallowed and the run go on.) SIGKILL cannot be held: the atomic publish
    covers it.
    """
    with _signals_deferred():
        return _write_snapshot(out_dir, index, particles, meta, comm, layout)


@contextmanager
def _signals_deferred(signums=(signal.SIGTERM, signal.SIGINT)):
    """Hold back `signums` while the block runs; deliver them, once each, when it ends."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.getsignal(s) for s in signums}
    old = {s: h for s, h in old.items() if h is not None}  # None: installed outside Python, leave it
    pending: list[int] = []

    def restore() -> None:
        for s, h in old.items():
            signal.signal(s, h)

    def hold(signum, frame) -> None:
        if signum in pending:  # asked twice: stop waiting
            restore()
            signal.raise_signal(signum)
        pending.append(signum)

    for s in old:
        signal.signal(s, hold)
    try:
        yield
    finally:
        restore()
        for s in pending:
            signal.raise_signal(s)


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
        return _write_single(out_dir, index, particles, attrs, json_keys)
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
        return _write_mpio(out_dir, index, particles, attrs, json_keys, counts, comm)
    return _write_virtual(out_dir, index, particles, attrs, json_keys, counts, comm)


def _check_particles(p: Particles) -> str | None:
    """None when `p` can be written, else a one-line reason."""
    if p.dim not in (2, 3):
        return f"particles.dim = {p.dim!r}: allowed 2 or 3"
    if "gid" not in p.names:
        return "particles have no 'gid' field: every snapshot needs global ids"
    n = p.n_local
    for k in p.names:
        if k not in FIELDS:
            return f"field {k!r} is not in mpisph.particles.FIELDS (allowed: {', '.join(FIELDS)})"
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
        if k in _RESERVED:
            raise ValueError(f"snapshot meta key {k!r} is reserved (reserved: {', '.join(_RESERVED)})")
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


def _put_header(f: h5py.File, index: int, dim: int, names, n_total: int, layout: str, token: str,
                attrs: dict, json_keys: list[str]) -> None:
    f.attrs["format"] = FORMAT
    f.attrs["format_version"] = FORMAT_VERSION
    f.attrs["complete"] = 0
    f.attrs["layout"] = layout
    f.attrs["index"] = index
    f.attrs["dim"] = dim
    f.attrs["n_total"] = n_total
    f.attrs["fields"] = ",".join(names)
    f.attrs["token"] = token
    f.attrs["json_attrs"] = ",".join(json_keys)
    for k, v in attrs.items():
        f.attrs[k] = v


def _describe(dset: h5py.Dataset, name: str) -> None:
    dset.attrs["unit"] = FIELDS[name].unit
    dset.attrs["description"] = FIELDS[name].description


def _fsync(path: Path) -> None:
    """Flush a file's (or directory's) contents to disk; directories cannot be opened on some platforms."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        if path.is_dir():
            return
        raise
    try:
        os.fsync(fd)
    except OSError:
        if not path.is_dir():
            raise
    finally:
        os.close(fd)


def _tmp_name(final_name: str, token: str) -> str:
    return f".{final_name}.tmp-{token}"


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        try:
            path.unlink()
        except FileNotFoundError:
            pass


def _prepare_out_dir(out_dir: Path, index: int, drop_old: bool) -> None:
    """Remove temporaries of killed writers and rank folders without a master; with `drop_old`, also the
    existing snapshot `index` (whose rank folder is about to be rewritten in place).

    Concurrent writers into one folder are not supported, so anything temporary here is a leftover.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    for e in out_dir.iterdir():
        m = _DIR_RE.match(e.name)
        if _TMP_RE.match(e.name) or (m and not (out_dir / snapshot_name(int(m.group(1)))).exists()):
            _remove(e)
    if drop_old:
        master = out_dir / snapshot_name(index)
        if master.exists():
            master.unlink()
            _fsync(out_dir)
        _remove(out_dir / snapshot_name(index).replace(".h5", ".d"))


def _write_single(out_dir: Path, index: int, p: Particles, attrs: dict, json_keys: list[str]) -> Path:
    token = uuid.uuid4().hex
    _prepare_out_dir(out_dir, index, drop_old=False)
    final = out_dir / snapshot_name(index)
    tmp = out_dir / _tmp_name(final.name, token)
    n = p.n_local
    try:
        with h5py.File(tmp, "w") as f:
            _put_header(f, index, p.dim, p.names, n, "single", token, attrs, json_keys)
            for k in p.names:
                _describe(f.create_dataset(k, data=np.ascontiguousarray(p.arrays[k][:n])), k)
            f.create_group(_LAYOUT_GROUP).create_dataset("rank_counts", data=np.array([n], dtype=np.int64))
            f.attrs["complete"] = 1
        _fsync(tmp)
        os.replace(tmp, final)
        _fsync(out_dir)
    except BaseException:
        _remove(tmp)
        raise
    _remove(out_dir / final.name.replace(".h5", ".d"))  # a folder left by an older parallel write of this index
    return final


def _gather_errors(comm, err: str | None, what: str) -> None:
    errs = comm.allgather(err)
    bad = [(r, e) for r, e in enumerate(errs) if e]
    if bad:
        r, e = bad[0]
        raise SnapshotError(f"{what}: rank {r}: {e}")


def _write_virtual(out_dir: Path, index: int, p: Particles, attrs: dict, json_keys: list[str],
                   counts: list[int], comm) -> Path:
    rank = comm.Get_rank()
    final = out_dir / snapshot_name(index)
    rank_dir_name = final.name.replace(".h5", ".d")
    rank_dir = out_dir / rank_dir_name
    err, token = None, None
    if rank == 0:
        token = uuid.uuid4().hex
        try:
            _prepare_out_dir(out_dir, index, drop_old=True)
            rank_dir.mkdir()
            _fsync(out_dir)
        except Exception as e:
            err = one_line(e)
    token, err = comm.bcast((token, err), root=0)
    if err:
        raise SnapshotError(f"{final}: rank 0 could not prepare {out_dir}: {err}")

    # each rank its own file, concurrently
    mine = rank_dir / rank_file_name(rank)
    tmp = rank_dir / _tmp_name(mine.name, token)
    n = p.n_local
    err = None
    try:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT
            f.attrs["format_version"] = FORMAT_VERSION
            f.attrs["token"] = token
            f.attrs["rank"] = rank
            f.attrs["index"] = index
            f.attrs["n_rows"] = n
            for k in p.names:
                _describe(f.create_dataset(k, data=np.ascontiguousarray(p.arrays[k][:n])), k)
        _fsync(tmp)
        os.replace(tmp, mine)
    except Exception as e:
        _remove(tmp)
        err = one_line(e)
    except BaseException:
        _remove(tmp)
        raise
    _gather_errors(comm, err, f"{final}: writing {rank_dir_name}/{mine.name}")

    # rank 0: the master of virtual datasets, renamed into place last
    err = None
    if rank == 0:
        mtmp = out_dir / _tmp_name(final.name, token)
        try:
            _fsync(rank_dir)
            n_total = int(sum(counts))
            offsets = np.concatenate([[0], np.cumsum(counts)]).astype(int)
            with h5py.File(mtmp, "w") as f:
                _put_header(f, index, p.dim, p.names, n_total, "virtual", token, attrs, json_keys)
                f.attrs["rank_dir"] = rank_dir_name
                for k in p.names:
                    a = p.arrays[k]
                    tail = a.shape[1:]
                    if n_total == 0:
                        dset = f.create_dataset(k, shape=(0,) + tail, dtype=a.dtype)
                    else:
                        lay = h5py.VirtualLayout(shape=(n_total,) + tail, dtype=a.dtype)
                        for r, c in enumerate(counts):
                            if c:
                                src = h5py.VirtualSource(f"{rank_dir_name}/{rank_file_name(r)}", k,
                                                         shape=(c,) + tail, dtype=a.dtype)
                                lay[offsets[r]:offsets[r + 1]] = src
                        fill = np.nan if a.dtype.kind == "f" else -1
                        dset = f.create_virtual_dataset(k, lay, fillvalue=fill)
                    _describe(dset, k)
                f.create_group(_LAYOUT_GROUP).create_dataset("rank_counts", data=np.asarray(counts, dtype=np.int64))
                f.attrs["complete"] = 1
            _fsync(mtmp)
            os.replace(mtmp, final)
            _fsync(out_dir)
        except Exception as e:
            _remove(mtmp)
            err = one_line(e)
        except BaseException:
            _remove(mtmp)
            raise
    err = comm.bcast(err, root=0)
    if err:
        raise SnapshotError(f"{final}: rank 0 could not write the master file: {err}")
    return final


def _write_mpio(out_dir: Path, index: int, p: Particles, attrs: dict, json_keys: list[str],
                counts: list[int], comm) -> Path:
    """One file, written collectively; ranks with no rows still take part in every collective call."""
    rank = comm.Get_rank()
    final = out_dir / snapshot_name(index)
    err, token = None, None
    if rank == 0:
        token = uuid.uuid4().hex
        try:
            _prepare_out_dir(out_dir, index, drop_old=False)
        except Exception as e:
            err = one_line(e)
    token, err = comm.bcast((token, err), root=0)
    if err:
        raise SnapshotError(f"{final}: rank 0 could not prepare {out_dir}: {err}")
    n = int(p.n_local)
    offset = comm.exscan(n)
    offset = 0 if rank == 0 or offset is None else int(offset)
    n_total = int(sum(counts))
    tmp = out_dir / _tmp_name(final.name, token)
    try:
        with h5py.File(tmp, "w", driver="mpio", comm=comm) as f:
            _put_header(f, index, p.dim, p.names, n_total, "mpio", token, attrs, json_keys)
            for k in p.names:
                a = p.arrays[k]
                dset = f.create_dataset(k, shape=(n_total,) + a.shape[1:], dtype=a.dtype)
                _describe(dset, k)
                if n:  # independent I/O: a rank with no rows has nothing to select
                    dset[offset:offset + n] = np.ascontiguousarray(a[:n])
            rc = f.create_group(_LAYOUT_GROUP).create_dataset("rank_counts", shape=(len(counts),), dtype=np.int64)
            if rank == 0:
                rc[:] = np.asarray(counts, dtype=np.int64)
            comm.Barrier()
            f.attrs["complete"] = 1
    except BaseException:
        if rank == 0:
            _remove(tmp)
        raise
    err = None
    if rank == 0:
        try:
            _fsync(tmp)
            os.replace(tmp, final)
            _fsync(out_dir)
            _remove(out_dir / final.name.replace(".h5", ".d"))  # left by an older per-rank write of this index
        except Exception as e:
            _remove(tmp)
            err = one_line(e)
    err = comm.bcast(err, root=0)
    if err:
        raise SnapshotError(f"{final}: rank 0 could not publish the file: {err}")
    return final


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
        counts = [int(c) for c in f[_LAYOUT_GROUP]["rank_counts"][()]]
    except (KeyError, OSError) as e:
        raise _fail(path, f"cannot read {_LAYOUT_GROUP}/rank_counts ({one_line(e)})") from None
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
        if k in _HIDDEN:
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
    found = [e for e in out_dir.iterdir() if _NAME_RE.match(e.name) and e.is_file()]
    return sorted(found, key=snapshot_index)


def list_snapshots(out_dir: str | os.PathLike) -> list[Path]:
    """Complete, readable snapshots in `out_dir`, sorted by index (incomplete or damaged ones are skipped)."""
    good = []
    for c in _candidates(Path(out_dir)):
        try:
            inspect_snapshot(c)
        except SnapshotError:
            continue
        good.append(c)
    return good


def latest_snapshot(out_dir: str | os.PathLike) -> Path | None:
    """The complete snapshot with the highest index in `out_dir`, or None."""
    for c in reversed(_candidates(Path(out_dir))):
        try:
            inspect_snapshot(c)
        except SnapshotError:
            continue
        return c
    return None


# ---- cadence ------------------------------------------------------------------------------------------
class OutputSchedule:
    """When to write a snapshot: every `every_time` seconds of simulated time and/or every `every_steps` steps.

    Ask `due(time, step)` once after each step (and once for the initial state). It is True when
    - `every_time` is set and `time` has entered a new interval [k every_time, (k+1) every_time) since the last
      True answer (a time a hair, 1e-9 of an interval, below k every_time counts as reached, so rounding in
      t += dt does not skip an output; a step that jumps several intervals gives one output), or
    - `every_steps` is set and `step` is a multiple of it (never twice for the same step).
    The first call answers True (the initial state). Both None: never due. After a restart call
    `resume(time, step)` so that the state already on disk is not written again.
    """

    _SLOP = 1e-9

    def __init__(self, every_time: float | None = None, every_steps: int | None = None):
        if every_time is not None:
            if isinstance(every_time, bool) or not isinstance(every_time, (int, float)) or not (
                    math.isfinite(every_time) and every_time > 0):
                raise ValueError(f"output every_time = {every_time!r}: allowed a positive number of seconds or None")
            every_time = float(every_time)
        if every_steps is not None:
            if isinstance(every_steps, bool) or not isinstance(every_steps, (int, np.integer)) or every_steps < 1:
                raise ValueError(f"output every_steps = {every_steps!r}: allowed a positive integer or None")
            every_steps = int(every_steps)
        self.every_time = every_time
        self.every_steps = every_steps
        self._last_slot: int | None = None
        self._last_step: int | None = None

    def _slot(self, time: float) -> int:
        return math.floor(time / self.every_time + self._SLOP)

    def due(self, time: float, step: int) -> bool:
        """True when a snapshot is due at this (time, step); records the answer."""
        hit = False
        if self.every_time is not None:
            slot = self._slot(time)
            if self._last_slot is None or slot > self._last_slot:
                hit = True
        if self.every_steps is not None and step % self.every_steps == 0 and step != self._last_step:
            hit = True
        if hit:
            self.resume(time, step)
        return hit

    def resume(self, time: float, step: int) -> None:
        """Mark (time, step) as already written (after a restart from a snapshot)."""
        if self.every_time is not None:
            self._last_slot = self._slot(time)
        self._last_step = step
