"""Moving particle rows between ranks: packing fields into byte rows and the MPI collectives that carry them.

A row is the concatenation of the raw bytes of one particle's fields (any dtype, any trailing shape: (N,),
(N, d), (N, d, d)); rows travel as one MPI contiguous datatype, so counts are in particles. Unpacking restores
each field's dtype and shape exactly.
"""
from __future__ import annotations

import math

import numpy as np
from mpi4py import MPI
from numba import njit

Layout = list[tuple[str, np.dtype, tuple[int, ...], int]]  # (name, dtype, trailing shape, bytes per row)


def layout(arrays: dict[str, np.ndarray], names) -> Layout:
    """Row layout of the fields `names` of `arrays`."""
    out = []
    for k in names:
        a = arrays[k]
        tail = tuple(a.shape[1:])
        out.append((k, a.dtype, tail, a.dtype.itemsize * math.prod(tail)))
    return out


def row_bytes(lay: Layout) -> int:
    return sum(nb for *_, nb in lay)


def pack_rows(arrays: dict[str, np.ndarray], lay: Layout, idx: np.ndarray) -> np.ndarray:
    """Rows `idx` of the fields in `lay` as a (len(idx), row_bytes) uint8 array."""
    m = len(idx)
    buf = np.empty((m, row_bytes(lay)), dtype=np.uint8)
    off = 0
    for k, _, _, nb in lay:
        buf[:, off:off + nb] = np.ascontiguousarray(arrays[k][idx]).view(np.uint8).reshape(m, nb)
        off += nb
    return buf


def unpack_rows(buf: np.ndarray, lay: Layout) -> dict[str, np.ndarray]:
    """Inverse of `pack_rows`: one new array per field."""
    m = len(buf)
    out, off = {}, 0
    for k, dtype, tail, nb in lay:
        out[k] = np.ascontiguousarray(buf[:, off:off + nb]).view(dtype).reshape((m,) + tail)
        off += nb
    return out


def _displs(counts: np.ndarray) -> np.ndarray:
    d = np.zeros(len(counts), dtype=np.int64)
    np.cumsum(counts[:-1], out=d[1:])
    return d


def exchange_counts(comm, send_counts: np.ndarray) -> np.ndarray:
    """recv[s] = what rank s sends to this rank (one Alltoall)."""
    send = np.ascontiguousarray(send_counts, dtype=np.int64)
    recv = np.empty(comm.Get_size(), dtype=np.int64)
    comm.Alltoall(send, recv)
    return recv


def _row_type(nbytes: int):
    t = MPI.BYTE.Create_contiguous(nbytes)
    t.Commit()
    return t


def alltoallv_rows(comm, send: np.ndarray, send_counts: np.ndarray, recv_counts: np.ndarray) -> np.ndarray:
    """Rows `send` ordered by destination (send_counts[r] rows for rank r) -> received rows ordered by source."""
    nb = send.shape[1]
    recv = np.empty((int(np.sum(recv_counts)), nb), dtype=np.uint8)
    if nb == 0:
        return recv
    sc, rc = np.asarray(send_counts, dtype=np.int64), np.asarray(recv_counts, dtype=np.int64)
    t = _row_type(nb)
    try:
        comm.Alltoallv([send, (sc, _displs(sc)), t], [recv, (rc, _displs(rc)), t])
    finally:
        t.Free()
    return recv


def gatherv_rows(comm, send: np.ndarray, root: int = 0) -> np.ndarray | None:
    """All ranks' rows on `root` in rank order; None elsewhere."""
    nb = send.shape[1]
    counts = np.array(comm.allgather(len(send)), dtype=np.int64)
    is_root = comm.Get_rank() == root
    recv = np.empty((int(counts.sum()), nb), dtype=np.uint8) if is_root else None
    if nb > 0:
        t = _row_type(nb)
        try:
            comm.Gatherv([send, len(send), t], [recv, (counts, _displs(counts)), t] if is_root else None, root=root)
        finally:
            t.Free()
    return recv


@njit(cache=True)
def pack_f64(views, idx, buf):
    """buf[r] = the rows idx[r] of the (n, w_f) float64 `views`, side by side."""
    for r in range(idx.shape[0]):
        i = idx[r]
        off = 0
        for v in views:
            for c in range(v.shape[1]):
                buf[r, off + c] = v[i, c]
            off += v.shape[1]


@njit(cache=True)
def unpack_f64(buf, views, start):
    """Rows start + r of the float64 `views` = buf[r], the inverse of `pack_f64`."""
    for r in range(buf.shape[0]):
        off = 0
        for v in views:
            for c in range(v.shape[1]):
                v[start + r, c] = buf[r, off + c]
            off += v.shape[1]


class RefreshProgram:
    """One refresh of float64 fields through a fixed plan, prepared once: the buffers, the MPI row type and the
    displacements are kept, and rows are packed and unpacked by numba (`pack_f64`, `unpack_f64`)."""

    def __init__(self, comm, width: int, send_counts: np.ndarray, recv_counts: np.ndarray):
        self.comm = comm
        sc = np.asarray(send_counts, dtype=np.int64)
        rc = np.asarray(recv_counts, dtype=np.int64)
        self.send = np.empty((int(sc.sum()), width))
        self.recv = np.empty((int(rc.sum()), width))
        self.type = MPI.DOUBLE.Create_contiguous(width)
        self.type.Commit()
        self.spec = ([self.send, (sc, _displs(sc)), self.type], [self.recv, (rc, _displs(rc)), self.type])

    def run(self, views: tuple, send_idx: np.ndarray, start: int) -> None:
        pack_f64(views, send_idx, self.send)
        self.comm.Alltoallv(*self.spec)
        unpack_f64(self.recv, views, start)

    def free(self) -> None:
        self.type.Free()
