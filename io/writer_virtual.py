"""The `virtual` snapshot layout (parallel runs with serial h5py, the PyPI default): rank r writes
`snap_NNNNNN.d/rank_RRRR.h5`, then rank 0 writes the master `snap_NNNNNN.h5` whose datasets are HDF5 virtual
datasets concatenating the rank files in rank order by relative path (the output folder can be moved)."""
from __future__ import annotations

import uuid
from pathlib import Path

import h5py
import numpy as np

from mpisph.errors import one_line
from mpisph.solver.particles import Particles

from .atomic import (NoSpaceError, check_space, fsync, h5_image, prepare_out_dir, publish, remove,
                     tmp_name)
from .snapshot_format import (FORMAT, FORMAT_VERSION, LAYOUT_GROUP, SnapshotError, collective, describe,
                              put_header, rank_file_name, snapshot_name)


def gather_errors(comm, err: str | None, what: str) -> None:
    """Raise SnapshotError on every rank when any rank's `err` is set (naming the first such rank)."""
    errs = comm.allgather(err)
    bad = [(r, e) for r, e in enumerate(errs) if e]
    if bad:
        r, e = bad[0]
        raise collective(SnapshotError(f"{what}: rank {r}: {e}"))


def write_virtual(out_dir: Path, index: int, p: Particles, attrs: dict, json_keys: list[str],
                  counts: list[int], comm) -> Path:
    """Each rank its rank file, concurrently; then rank 0 the master, renamed into place last. Collective. Every
    file is built in memory first; when the rank files and the master together do not fit in the folder's free
    space, every rank raises NoSpaceError (the MB needed and free) before a byte is written
    (`mpisph.io.atomic`)."""
    rank = comm.Get_rank()
    final = out_dir / snapshot_name(index)
    rank_dir_name = final.name.replace(".h5", ".d")
    rank_dir = out_dir / rank_dir_name
    err, token = None, None
    if rank == 0:
        token = uuid.uuid4().hex
        try:
            prepare_out_dir(out_dir, index, drop_old=True)
            rank_dir.mkdir()
            fsync(out_dir)
        except Exception as e:
            err = one_line(e)
    token, err = comm.bcast((token, err), root=0)
    if err:
        raise collective(SnapshotError(f"{final}: rank 0 could not prepare {out_dir}: {err}"))

    # each rank its own file and rank 0 the master, built in memory; then the space they need is checked at once
    mine = rank_dir / rank_file_name(rank)
    tmp = rank_dir / tmp_name(mine.name, token)
    n = p.n_local
    image, master, err = None, None, None

    def build_rank(f):
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["token"] = token
        f.attrs["rank"] = rank
        f.attrs["index"] = index
        f.attrs["n_rows"] = n
        for k in p.names:
            describe(f.create_dataset(k, data=np.ascontiguousarray(p.arrays[k][:n])), k)

    try:
        image = h5_image(build_rank, str(tmp), sum(p.arrays[k][:n].nbytes for k in p.names))
    except Exception as e:
        err = one_line(e)
    gather_errors(comm, err, f"{final}: writing {rank_dir_name}/{mine.name}")
    sizes = comm.gather(len(image), root=0)
    mtmp = out_dir / tmp_name(final.name, token)
    need, err = None, None
    if rank == 0:
        try:
            master = h5_image(lambda f: _build_master(f, index, p, attrs, json_keys, counts, token, rank_dir_name),
                              str(mtmp))
            need = sum(sizes) + len(master)
            check_space(rank_dir, need, final, f"snapshot {index}")
            need = None
        except NoSpaceError as e:
            need = (e.need, e.free)
        except Exception as e:
            err = one_line(e)
    need, err = comm.bcast((need, err), root=0)
    if err:
        raise collective(SnapshotError(f"{final}: rank 0 could not write the master file: {err}"))
    if need is not None:
        if rank == 0:
            remove(rank_dir)  # still empty
        raise collective(NoSpaceError(final, *need, what=f"snapshot {index} (its {len(counts)} rank files and master)"))

    # each rank its own file, concurrently
    err = None
    try:
        publish(image, tmp, mine, f"snapshot {index}'s {mine.name}")
    except Exception as e:
        err = one_line(e)
    del image
    gather_errors(comm, err, f"{final}: writing {rank_dir_name}/{mine.name}")

    # rank 0: the master of virtual datasets, renamed into place last
    err = None
    if rank == 0:
        try:
            fsync(rank_dir)
            publish(master, mtmp, final, f"snapshot {index}'s master")
        except Exception as e:
            err = one_line(e)
    err = comm.bcast(err, root=0)
    if err:
        raise collective(SnapshotError(f"{final}: rank 0 could not write the master file: {err}"))
    return final


def _build_master(f, index: int, p: Particles, attrs: dict, json_keys: list[str], counts: list[int], token: str,
                  rank_dir_name: str) -> None:
    """The master file's header and its virtual datasets, concatenating the rank files in rank order."""
    n_total = int(sum(counts))
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(int)
    put_header(f, index, p.dim, p.names, n_total, "virtual", token, attrs, json_keys)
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
        describe(dset, k)
    f.create_group(LAYOUT_GROUP).create_dataset("rank_counts", data=np.asarray(counts, dtype=np.int64))
    f.attrs["complete"] = 1
