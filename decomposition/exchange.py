"""Moving particle rows between ranks: packing fields into byte rows and the MPI collectives that carry them.

A row is the concatenation of the raw bytes of one particle's fields (any dtype, any trailing shape: (N,),
(N, d), (N, d, d)); rows travel as one MPI contiguous datatype, so counts are in particles. Unpacking restores
each field's dtype and shape exactly.
"""
from __future__ import annotations

import numpy as np
from mpi4py import MPI

Layout = list[tuple[str, np.dtype, tuple[int, ...], int]]  # (name, dtype, trailing shape, bytes per row)


def layout(arrays: dict[str, np.ndarray], names) -> Layout:
    """Row layout of the fields `names` of `arrays`."""
    out = []
    for k in names:
        a = arrays[k]
        tail = tuple(a.shape[1:])
        out.append((k, a.dtype, tail, a.dtype.itemsize * int(np.prod(tail, dtype=np.int64))))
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


def allgatherv(comm, a: np.ndarray) -> np.ndarray:
    """Concatenation in rank order of every rank's 1-D array `a` (same dtype everywhere), on all ranks."""
    a = np.ascontiguousarray(a)
    counts = np.empty(comm.size, dtype=np.int64)
    comm.Allgather(np.array([len(a)], dtype=np.int64), counts)  # buffer collective: no pickling
    out = np.empty(int(counts.sum()), dtype=a.dtype)
    comm.Allgatherv(a, [out, (counts, _displs(counts))])
    return out
