"""The domain's traffic counts (decomposition/traffic.py): what a point-to-point row exchange and a collective add.

The counts of a real halo and refresh against the ghosts they moved are checked on 2 and 3 ranks in
mpi_scripts/mpi_ghosts.py (tests/decomposition/test_mpi_domain.py)."""
import numpy as np

from mpisph.decomposition.traffic import PURPOSES, Traffic


def test_rows_count_the_other_ranks_that_get_rows_and_their_bytes():
    t = Traffic(rank=1)
    t.rows("halo", np.array([3, 5, 0, 2]), row_bytes=100)  # 5 rows to itself are no message
    t.rows("halo", np.array([0, 0, 0, 0]), row_bytes=100)
    d = t.as_dict()["halo"]
    assert d == {"calls": 2, "messages": 2, "bytes": 500}


def test_collectives_count_calls_and_payload_and_no_messages():
    t = Traffic(rank=0)
    t.collective("reduce", 24)
    t.collective("reduce", 8)
    t.collective("sync", 0)
    d = t.as_dict()
    assert d["reduce"] == {"calls": 2, "messages": 0, "bytes": 32}
    assert d["sync"] == {"calls": 1, "messages": 0, "bytes": 0}
    assert set(d) == set(PURPOSES)
    assert all(d[k]["calls"] == 0 for k in PURPOSES if k not in ("reduce", "sync"))
