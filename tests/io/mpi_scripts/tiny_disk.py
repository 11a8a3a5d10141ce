"""A tiny disk without root or a mount: a size quota on one folder, enforced on `os.write` and reported by
`os.statvfs` (what `mpisph.io.atomic` writes with and asks), as a full file system would.

In a test: `install(root, capacity)` (undo with the returned function). As a script, under mpiexec too:
    tiny_disk.py ROOT CAPACITY_BYTES -m mpisph run ...     (or a script path and its arguments)
runs the module (or script) with the quota in place. `report` (bytes, default `capacity`) is the capacity that
`statvfs` shows: larger than `capacity`, the disk seems to have room until a write meets the quota (a disk
that fills meanwhile).
"""
import errno
import os
import runpy
import sys
from pathlib import Path


def used(root: Path) -> int:
    """Bytes of the files under `root`."""
    total = 0
    for folder, _, files in os.walk(root):
        for name in files:
            try:
                total += os.stat(os.path.join(folder, name)).st_size
            except FileNotFoundError:
                pass
    return total


def install(root, capacity: int, report: int | None = None):
    """Put the quota on `root` (created if missing); returns the function that takes it off."""
    root = Path(root).resolve()
    root.mkdir(parents=True, exist_ok=True)
    report = capacity if report is None else report
    real_write, real_statvfs = os.write, os.statvfs

    def inside(path) -> bool:
        try:
            return Path(path).resolve().is_relative_to(root)
        except (OSError, ValueError):
            return False

    def write(fd, data):
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            target = None
        if target is None or not inside(target):
            return real_write(fd, data)
        room = capacity - used(root)
        if room <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_write(fd, memoryview(data)[:room])

    def statvfs(path):
        st = real_statvfs(path)
        if not inside(path):
            return st
        fields = list(st)
        fields[3] = fields[4] = max(report - used(root), 0) // st.f_frsize  # f_bfree, f_bavail
        return os.statvfs_result(fields)

    os.write, os.statvfs = write, statvfs

    def undo():
        os.write, os.statvfs = real_write, real_statvfs
    return undo


if __name__ == "__main__":
    root, capacity, *rest = sys.argv[1:]
    install(root, int(capacity))
    if rest[0] == "-m":
        sys.argv = [rest[1], *rest[2:]]
        runpy.run_module(rest[1], run_name="__main__", alter_sys=True)
    else:
        sys.argv = rest
        runpy.run_path(rest[0], run_name="__main__")
