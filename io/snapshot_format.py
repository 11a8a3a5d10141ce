"""The snapshot format: names, attributes and constants every writer and the reader share.

A snapshot `snap_NNNNNN.h5` holds one dataset per particle field (first axis the particle; vectors (N, d),
tensors (N, d, d)) with the SI `unit` and `description` of `mpisph.solver.particles.FIELDS` (`describe`), and as file
attributes the run's metadata plus the writer's own (`put_header`): format, format_version, complete (0 until
every row is in, then 1), layout, index, dim, n_total, fields, token (random, the same in every file of one
write), json_attrs (the metadata keys stored as JSON text). The group `_layout` holds the rows per rank.
"""
from __future__ import annotations

import math
import os
import re
from pathlib import Path

import h5py

from mpisph.solver.particles import FIELDS

FORMAT = "mpisph-snapshot"
FORMAT_VERSION = 1
#: metadata every snapshot carries (n_ranks and code_version are filled in when the caller omits them)
REQUIRED_META = ("time", "step", "dt", "n_ranks", "decomposition", "scene_toml", "code_version")
#: attributes the writer owns; a meta dict may not use these names
RESERVED = ("format", "format_version", "complete", "layout", "dim", "n_total", "fields", "token",
            "json_attrs", "rank_dir", "index", "rank_counts", "row_start", "row_stop")
#: the writer's bookkeeping, left out of the metadata read_snapshot returns
HIDDEN = ("format", "format_version", "complete", "token", "json_attrs")
#: group holding rank_counts, the rows each rank wrote
LAYOUT_GROUP = "_layout"
NAME_RE = re.compile(r"^snap_(\d{6,})\.h5$")
DIR_RE = re.compile(r"^snap_(\d{6,})\.d$")
TMP_RE = re.compile(r"^\.snap_\d{6,}\.(h5|d|state\.json)\.tmp-[0-9a-f]+$")
LAYOUTS = ("single", "virtual", "mpio")


class SnapshotError(ValueError):
    """A snapshot that cannot be used: the one-line message names the file and what is wrong."""


def collective(e: BaseException) -> BaseException:
    """`e`, marked as raised by every rank alike (the command line then prints it once, from rank 0)."""
    e.collective = True
    return e


def snapshot_name(index: int) -> str:
    """File name of snapshot `index`: snap_000042.h5."""
    return f"snap_{index:06d}.h5"


def snapshot_index(path: str | os.PathLike) -> int:
    """The index encoded in a snapshot file name (snap_000042.h5 -> 42)."""
    m = NAME_RE.match(Path(path).name)
    if m is None:
        raise ValueError(f"snapshot path {str(path)!r}: name must look like snap_000042.h5")
    return int(m.group(1))


def rank_file_name(rank: int) -> str:
    """Name of rank `rank`'s file inside the snapshot's folder (virtual layout)."""
    return f"rank_{rank:04d}.h5"


def put_header(f: h5py.File, index: int, dim: int, names, n_total: int, layout: str, token: str,
               attrs: dict, json_keys: list[str]) -> None:
    """The file attributes of a master or single file, `complete` = 0 (the writer sets 1 once all data is in)."""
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


def size_estimate(p, n_total: int, attrs: dict) -> int:
    """Bytes of a snapshot file of `n_total` rows of the fields of `p` (particles): the data, plus 4 KiB per
    dataset for HDF5's metadata and the attributes' text (an upper bound for the files mpisph writes)."""
    data = sum(n_total * p.arrays[k].itemsize * math.prod(p.arrays[k].shape[1:]) for k in p.names)
    return int(data + 4096 * (len(p.names) + 2) + sum(len(str(v)) for v in attrs.values()) + 65536)


def describe(dset: h5py.Dataset, name: str) -> None:
    """The field's SI unit and description as attributes of its dataset."""
    dset.attrs["unit"] = FIELDS[name].unit
    dset.attrs["description"] = FIELDS[name].description
