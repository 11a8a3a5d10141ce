"""Publishing files atomically: write under a temporary name, fsync, rename; and the clean-up of what a killed
writer left behind. Shared by the three snapshot writers.

An HDF5 file is built in memory first (`h5_image`: HDF5's core driver, no backing store) and then written out with
plain file writes (`publish`), so HDF5 never meets a full disk: HDF5 2.0 reports a failed write only in the
clean-up of the dataset's handle (h5py prints "Exception ignored" tracebacks) and then crashes closing the file.
A write that does not fit raises one `NoSpaceError`: how many MB the file needed and how many were free
(checked before the first byte, and again if the disk fills meanwhile); the temporary is removed. The price is
the file's size once more in memory while it is written (per rank, its own file).
"""
from __future__ import annotations

import errno
import os
import shutil
from collections.abc import Callable
from pathlib import Path

import h5py

from .snapshot_format import DIR_RE, TMP_RE, snapshot_name

#: errors that mean the file system has no room for the file
NO_SPACE = (errno.ENOSPC, errno.EDQUOT)
#: bytes per write call of `publish`
CHUNK = 1 << 24


class NoSpaceError(OSError):
    """A file that did not fit: `need` bytes, `free` bytes left to an unprivileged user in its folder."""

    def __init__(self, path: Path, need: int, free: int, code: int = errno.ENOSPC, what: str = "the file"):
        super().__init__(code, os.strerror(code), str(path))
        self.path, self.need, self.free, self.what = Path(path), int(need), int(free), what

    def __str__(self) -> str:
        return (f"{self.path}: {self.strerror}: {self.what} needs {mb(self.need)} MB, {mb(self.free)} MB free in "
                f"{self.path.parent}")


def mb(n: int) -> str:
    """`n` bytes in MB (10^6 bytes), two decimals."""
    return f"{n / 1e6:.2f}"


def free_bytes(folder: Path) -> int:
    """Bytes an unprivileged user may still write in `folder`'s file system (statvfs f_bavail x f_frsize)."""
    st = os.statvfs(folder)
    return st.f_bavail * st.f_frsize


def check_space(folder: Path, need: int, path: Path, what: str = "the file") -> None:
    """Raise `NoSpaceError` for `path` when `need` bytes, in whole blocks of `folder`'s file system, exceed its
    free space."""
    st = os.statvfs(folder)
    block = st.f_frsize or 4096
    free = st.f_bavail * st.f_frsize
    if -(-need // block) * block > free:
        raise NoSpaceError(path, need, free, what=what)


def h5_image(build: Callable[[h5py.File], None], name: str, size_hint: int = 0) -> bytes:
    """The bytes of the HDF5 file that `build(f)` writes, built in memory (nothing touches the disk); `name`
    labels the file in HDF5's messages, `size_hint` (bytes) sizes the memory it grows by."""
    block = max(1 << 16, min(int(size_hint) + (1 << 16), 1 << 30))
    with h5py.File(name, "w", driver="core", backing_store=False, block_size=block) as f:
        build(f)
        f.flush()
        return f.id.get_file_image()


def publish(data: bytes, tmp: Path, final: Path | None, what: str = "the file") -> None:
    """Write `data` to `tmp` and fsync it, then (unless `final` is None) rename it to `final` and fsync the
    folder. The free space is checked first; on any failure `tmp` is removed, and a full disk (or quota) raises
    `NoSpaceError` naming the need and the free space."""
    path = final or tmp
    check_space(tmp.parent, len(data), path, what)
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view[:CHUNK]):]
            os.fsync(fd)
        finally:
            os.close(fd)
        if final is not None:
            os.replace(tmp, final)
            fsync(final.parent)
    except BaseException as e:
        remove(tmp)
        if isinstance(e, OSError) and e.errno in NO_SPACE:
            raise NoSpaceError(path, len(data), free_bytes(tmp.parent), e.errno, what) from e
        raise


def fsync(path: Path) -> None:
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


def tmp_name(final_name: str, token: str) -> str:
    """The temporary name a file is written under before its rename to `final_name` (prepare_out_dir knows it)."""
    return f".{final_name}.tmp-{token}"


def remove(path: Path) -> None:
    """Remove a file or a folder if it exists."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        try:
            path.unlink()
        except FileNotFoundError:
            pass


def prepare_out_dir(out_dir: Path, index: int, drop_old: bool) -> None:
    """Remove temporaries of killed writers and rank folders without a master; with `drop_old`, also the
    existing snapshot `index` (whose rank folder is about to be rewritten in place).

    Concurrent writers into one folder are not supported, so anything temporary here is a leftover.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    for e in out_dir.iterdir():
        m = DIR_RE.match(e.name)
        if TMP_RE.match(e.name) or (m and not (out_dir / snapshot_name(int(m.group(1)))).exists()):
            remove(e)
    if drop_old:
        master = out_dir / snapshot_name(index)
        if master.exists():
            master.unlink()
            fsync(out_dir)
        remove(out_dir / snapshot_name(index).replace(".h5", ".d"))
