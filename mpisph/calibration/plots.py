"""CSV (`mpisph.csv_table`) and PNG output of the calibration runs (matplotlib with the Agg backend; no display needed).

Compression plots show the simulated interior p(phi) (Pa, log scale) over the three Table 1 fits of the seed
(eq. 9, drawn from the parameters read at run time); the tension plot shows engineering stress (Pa) against
engineering strain with the predicted failure stress and |T(phi0)| of seed eq. 8.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..plotting import pyplot
from .compression import fermi_phi


def _table1_lines(ax, curves: Mapping[str, tuple], p_lo: float, p_hi: float) -> None:
    p = np.logspace(np.log10(p_lo), np.log10(p_hi), 400)
    for name, params in curves.items():
        ax.plot(fermi_phi(p, *params), p, "-", lw=1.2, label=f"Table 1 {name} (eq. 9)")


def plot_compression(path: str | Path, series: Sequence[tuple[str, np.ndarray, np.ndarray]],
                     curves: Mapping[str, tuple], p_range: tuple[float, float] = (1.0e2, 1.0e5),
                     title: str = "") -> Path:
    """p (log) against phi: simulated `series` (label, phi, p) over the Table 1 `curves`; band = `p_range`."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    all_p = np.concatenate([np.asarray(s[2], dtype=float) for s in series])
    pos = all_p[all_p > 0]
    lo = min(p_range[0], pos.min() if pos.size else p_range[0]) / 2
    hi = max(p_range[1], pos.max() if pos.size else p_range[1]) * 2
    _table1_lines(ax, curves, lo, hi)
    for label, phi, p in series:
        ax.plot(phi, p, "o", ms=2.5, mfc="none", label=label)
    ax.axhspan(*p_range, color="0.92", zorder=0)
    ax.set_yscale("log")
    ax.set_xlabel("filling factor phi")
    ax.set_ylabel("stress (Pa)")
    ax.set_xlim(0.1, 0.6)
    ax.set_ylim(lo, hi)
    ax.legend(fontsize=7, loc="upper left")
    return _finish(plt, fig, ax, path, title)


def plot_tension(path: str | Path, series: Sequence[tuple[str, np.ndarray, np.ndarray]], t_abs: float,
                 sigma_f: float, title: str = "") -> Path:
    """Engineering stress against strain for each (label, strain, stress) with |T| and the predicted sigma_f."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for label, strain, stress in series:
        ax.plot(np.asarray(strain) * 100, stress, "-", lw=1.2, label=label)
    ax.axhline(t_abs, color="k", ls="--", lw=0.8, label=f"|T(phi0)| = {t_abs:.0f} Pa (eq. 8)")
    if sigma_f != t_abs:
        ax.axhline(sigma_f, color="r", ls=":", lw=0.8, label=f"predicted failure min(Y, 3|T|) = {sigma_f:.0f} Pa")
    ax.set_xlabel("engineering strain (%)")
    ax.set_ylabel("engineering stress (Pa)")
    ax.legend(fontsize=7)
    return _finish(plt, fig, ax, path, title)


def _finish(plt, fig, ax, path: str | Path, title: str) -> Path:
    """Title, layout, save as PNG (150 dpi) and close."""
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return Path(path)
