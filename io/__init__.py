"""Snapshot I/O: crash-safe HDF5 snapshots (`snapshot`), VTU/PVD conversion (`vtu`), off-screen rendering (`render`).

Only `snapshot` is imported here; `vtu` needs meshio and `render` the optional pyvista.
"""
from .snapshot import (
    OutputSchedule,
    SnapshotError,
    inspect_snapshot,
    latest_snapshot,
    list_snapshots,
    read_snapshot,
    read_snapshot_rows,
    write_snapshot,
)

__all__ = [
    "OutputSchedule",
    "SnapshotError",
    "inspect_snapshot",
    "latest_snapshot",
    "list_snapshots",
    "read_snapshot",
    "read_snapshot_rows",
    "write_snapshot",
]
