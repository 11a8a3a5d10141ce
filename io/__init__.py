"""Snapshot I/O: crash-safe HDF5 snapshots (`snapshot`), VTU/PVD conversion (`vtu`), off-screen rendering (`render`).

`snapshot` is the API (write_snapshot, read_snapshot, ...); the format it shares with its writers is in
`snapshot_format`, the three layouts' writers in `writer_single`, `writer_virtual` and `writer_mpio`, atomic
publishing in `atomic`, the deferral of SIGTERM/SIGINT during a write in `signals`. When to write is the driver's
business (`mpisph.app.run.OutputSchedule`). Only `snapshot` is imported here; `vtu` needs meshio and `render` the
optional pyvista.
"""
from .snapshot import (
    SnapshotError,
    inspect_snapshot,
    latest_snapshot,
    list_snapshots,
    read_snapshot,
    read_snapshot_rows,
    write_snapshot,
)

__all__ = [
    "SnapshotError",
    "inspect_snapshot",
    "latest_snapshot",
    "list_snapshots",
    "read_snapshot",
    "read_snapshot_rows",
    "write_snapshot",
]
