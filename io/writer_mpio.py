"""The `mpio` snapshot layout (h5py built with MPI): one file written collectively, each rank at the offset given
by an exscan of the owned counts. HDF5 writes it to disk itself (a collective file cannot be built in memory), so
rank 0 first checks the folder's free space against the file's size estimate (`size_estimate`): a snapshot that
does not fit raises NoSpaceError on every rank before a byte is written."""
from __future__ import annotations

import os
import uuid
from pathlib import Path

import h5py
import numpy as np

from mpisph.errors import one_line
from mpisph.solver.particles import Particles

from .atomic import NoSpaceError, check_space, fsync, prepare_out_dir, remove, tmp_name
from .snapshot_format import (LAYOUT_GROUP, SnapshotError, collective, describe, put_header, size_estimate,
                              snapshot_name)


def write_mpio(out_dir: Path, index: int, p: Particles, attrs: dict, json_keys: list[str],
               counts: list[int], comm) -> Path:
    """One file, written collectively; ranks with no rows still take part in every collective call."""
    rank = comm.Get_rank()
    final = out_dir / snapshot_name(index)
    err, token, short = None, None, None
    if rank == 0:
        token = uuid.uuid4().hex
        try:
            prepare_out_dir(out_dir, index, drop_old=False)
            check_space(out_dir, size_estimate(p, int(sum(counts)), attrs), final, f"snapshot {index} (estimated)")
        except NoSpaceError as e:
            short = (e.need, e.free)
        except Exception as e:
            err = one_line(e)
    token, err, short = comm.bcast((token, err, short), root=0)
    if err:
        raise collective(SnapshotError(f"{final}: rank 0 could not prepare {out_dir}: {err}"))
    if short:
        raise collective(NoSpaceError(final, *short, what=f"snapshot {index} (estimated)"))
    n = int(p.n_local)
    offset = comm.exscan(n)
    offset = 0 if rank == 0 or offset is None else int(offset)
    n_total = int(sum(counts))
    tmp = out_dir / tmp_name(final.name, token)
    try:
        with h5py.File(tmp, "w", driver="mpio", comm=comm) as f:
            put_header(f, index, p.dim, p.names, n_total, "mpio", token, attrs, json_keys)
            for k in p.names:
                a = p.arrays[k]
                dset = f.create_dataset(k, shape=(n_total,) + a.shape[1:], dtype=a.dtype)
                describe(dset, k)
                if n:  # independent I/O: a rank with no rows has nothing to select
                    dset[offset:offset + n] = np.ascontiguousarray(a[:n])
            rc = f.create_group(LAYOUT_GROUP).create_dataset("rank_counts", shape=(len(counts),), dtype=np.int64)
            if rank == 0:
                rc[:] = np.asarray(counts, dtype=np.int64)
            comm.Barrier()
            f.attrs["complete"] = 1
    except BaseException:
        if rank == 0:
            remove(tmp)
        raise
    err = None
    if rank == 0:
        try:
            fsync(tmp)
            os.replace(tmp, final)
            fsync(out_dir)
            remove(out_dir / final.name.replace(".h5", ".d"))  # left by an older per-rank write of this index
        except Exception as e:
            remove(tmp)
            err = one_line(e)
    err = comm.bcast(err, root=0)
    if err:
        raise collective(SnapshotError(f"{final}: rank 0 could not publish the file: {err}"))
    return final
