"""Publishing files atomically: write under a temporary name, fsync, rename; and the clean-up of what a killed
writer left behind. Shared by the three snapshot writers."""
from __future__ import annotations

import os
import shutil
from pathlib import Path

from .snapshot_format import DIR_RE, TMP_RE, snapshot_name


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
