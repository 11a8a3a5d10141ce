"""matplotlib for the figures the code writes beside its data (diagnostics, calibration, studies): imported only
when a figure is drawn, always with the Agg backend (files, no display; safe on a cluster node or under MPI)."""
from __future__ import annotations


def pyplot():
    """`matplotlib.pyplot` on the Agg backend."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt
