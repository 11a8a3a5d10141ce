"""Each rank reads its contiguous share of a snapshot's rows and saves it.

usage: read_rows.py SNAPSHOT OUT_DIR   -> OUT_DIR/rows_rank_RRRR.npz (arrays plus row_start, row_stop)
"""
import sys
from pathlib import Path

import numpy as np
from mpi4py import MPI

from mpisph.io import read_snapshot_rows

comm = MPI.COMM_WORLD
arrays, meta = read_snapshot_rows(sys.argv[1], comm)
np.savez(Path(sys.argv[2]) / f"rows_rank_{comm.Get_rank():04d}.npz", row_start=meta["row_start"],
         row_stop=meta["row_stop"], **arrays)
