"""What one rank sends: messages and bytes of every MPI call of the domain, by purpose (`MPIDomain.traffic`).

The figures are counts, not times (they hold on an oversubscribed machine too), for the scaling model of
`python -m mpisph bench model`:

- point-to-point rows (Alltoallv with counts per peer): `messages` are the peers other than this rank that get at
  least one row (MPICH posts no send for a zero count), `bytes` the rows' bytes to them;
- collectives (Allreduce, Alltoall of the counts, allgather, barrier, bcast): `calls` and the payload per rank in
  `bytes`; what a collective costs on P ranks (log2 P rounds of it, or P messages) is the model's to say.

Purposes: 'migrate' (decompose: the rows that change owner), 'halo' (build_halo: the ghosts' rows), 'refresh'
(the ghosts' fields at each evaluation), 'counts' (the Alltoall of row counts before each of migrate and halo),
'layout' (the allgather of the field layout in decompose), 'reduce' (min, max, sums, exact sums), 'sync' (barrier,
bcast).
"""
from __future__ import annotations

import numpy as np

PURPOSES = ("migrate", "halo", "refresh", "counts", "layout", "reduce", "sync")
#: purposes whose calls are point-to-point rows; the others are collectives over every rank
ROWS = ("migrate", "halo", "refresh")


class Traffic:
    """Per purpose: calls, messages to other ranks (rows only) and bytes sent by this rank."""

    def __init__(self, rank: int):
        self.rank = rank
        self.calls = dict.fromkeys(PURPOSES, 0)
        self.messages = dict.fromkeys(PURPOSES, 0)
        self.bytes = dict.fromkeys(PURPOSES, 0)

    def rows(self, purpose: str, send_counts: np.ndarray, row_bytes: int) -> None:
        """One Alltoallv of `send_counts[r]` rows of `row_bytes` bytes to each rank r."""
        sc = np.asarray(send_counts, dtype=np.int64).copy()
        sc[self.rank] = 0
        self.sent(purpose, int(np.count_nonzero(sc)), int(sc.sum()) * int(row_bytes))

    def sent(self, purpose: str, messages: int, nbytes: int) -> None:
        """One row exchange of `messages` messages to other ranks carrying `nbytes` bytes in all (for a plan whose
        peers are counted once: `MPIDomain.refresh`)."""
        self.calls[purpose] += 1
        self.messages[purpose] += messages
        self.bytes[purpose] += nbytes

    def collective(self, purpose: str, payload_bytes: int) -> None:
        """One collective call carrying `payload_bytes` from this rank."""
        self.calls[purpose] += 1
        self.bytes[purpose] += int(payload_bytes)

    def as_dict(self) -> dict:
        return {k: {"calls": self.calls[k], "messages": self.messages[k], "bytes": self.bytes[k]} for k in PURPOSES}
