"""Plots of the bead-drop benchmark (seed 4.2-4.4): one run's PNGs beside its CSVs, and the Fig. 13 / Fig. 17
style figures from a `python -m mpisph study` CSV with Table 2 and the eq. 12/13 fits overlaid.

    python -m mpisph.diagnostics.penetration_plots STUDY.csv [--out DIR] [--table TABLE2.csv]

Fig. 13 (stopping time vs depth): one series per shear model, points labelled with pm (kPa); lab: Table 2's
~1 mm beads. Fig. 17 (depth vs m v0 / A): simulated 2D points on the eq. 16 3D-equivalent abscissa, Table 2
(m v0 / (pi R^2)) and eq. 12 for the 1 mm and 3 mm lab beads. matplotlib (Agg) is imported lazily.
"""
from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np

from .. import REFERENCE_DATA
from ..plotting import pyplot
from .lab_fits import eq12_depth_m, eq13_time_s

TABLE2 = REFERENCE_DATA / "deceleration_experiments.csv"


def read_csv(path) -> list[dict]:
    with open(path) as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))


def table2(path=None) -> list[dict]:
    """Table 2 rows with SI floats: diameter_m, mass_kg, v0_m_s, depth_m, time_s, sigma_sine_m, P_kg_m_s (m v0/A)."""
    out = []
    for r in read_csv(path or TABLE2):
        d = float(r["diameter_mm"]) * 1e-3
        m = float(r["mass_mg"]) * 1e-6
        v = float(r["impact_velocity_m_s"])
        out.append({"diameter_m": d, "mass_kg": m, "v0_m_s": v, "depth_m": float(r["penetration_depth_mm"]) * 1e-3,
                    "time_s": float(r["stopping_time_ms"]) * 1e-3, "sigma_sine_m": float(r["sigma_sine_um"]) * 1e-6,
                    "P_kg_m_s": m * v / (math.pi * (d / 2) ** 2)})
    return out


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    pyplot().close(fig)


def plot_run(out_dir, summary: dict) -> None:
    """deceleration.png, axis_profile.png, cumulated_volume.png from the run's CSVs in `out_dir`."""
    out_dir = Path(out_dir)
    plt = pyplot()
    D, T = summary.get("penetration_depth_m"), summary.get("stopping_time_s")
    if (out_dir / "penetration.csv").exists() and D and T:
        rows = read_csv(out_dir / "penetration.csv")
        t = np.array([float(r["t_since_contact_s"]) for r in rows])
        h = -np.array([float(r["depth_gravity_corrected_m"]) for r in rows])
        fig, ax = plt.subplots(figsize=(5, 4))
        tt = np.linspace(0, 1, 101)
        ax.plot(tt, -np.sin(0.5 * math.pi * tt), "k--", label="sine law (eq. 11)")
        ax.plot(tt, -(2 * tt - tt ** 2), "k:", label="constant deceleration")
        sel = t <= 1.3 * T
        ax.plot(t[sel] / T, h[sel] / D, "r-", label=f"SPH, rms {summary.get('deceleration_rms_vs_sine_law', 0):.3f}")
        ax.set_xlabel("t' = t / T")
        ax.set_ylabel("h' = h / D")
        ax.set_title(f"D = {D * 1e3:.3f} mm, T = {T * 1e3:.3f} ms")
        ax.legend()
        _save(fig, out_dir / "deceleration.png")
    if (out_dir / "axis_profile.csv").exists():
        rows = read_csv(out_dir / "axis_profile.csv")
        fig, ax = plt.subplots(figsize=(5, 4))
        ax.plot([-float(r["depth_below_surface_m"]) * 1e3 for r in rows], [float(r["filling_factor"]) for r in rows],
                "b.-")
        ax.set_xlabel("height relative to the initial surface (mm)")
        ax.set_ylabel("filling factor on the axis")
        _save(fig, out_dir / "axis_profile.png")
    if (out_dir / "cumulated_volume.csv").exists():
        rows = read_csv(out_dir / "cumulated_volume.csv")
        fig, ax = plt.subplots(figsize=(5, 4))
        ax.plot([float(r["filling_factor"]) for r in rows], [float(r["volume_above_phi_bead_volumes"]) for r in rows],
                "b-", label="SPH (2D: area / pi R^2)")
        ax.axhspan(0.8, 1.2, color="0.85", label="lab: 0.8-1.2 bead volumes compacted")
        ax.axvline(0.23, color="k", ls=":", label="lab: most frequent phi 0.23")
        ax.set_xlim(0.15, 0.45)
        ax.set_ylim(0, 3)
        ax.set_xlabel("filling factor phi")
        ax.set_ylabel("volume with filling factor > phi (bead volumes)")
        ax.legend(fontsize=8)
        _save(fig, out_dir / "cumulated_volume.png")


def _num(r, k):
    try:
        return float(r[k])
    except (KeyError, TypeError, ValueError):
        return math.nan


def fig13(rows: list[dict], lab: list[dict], path) -> None:
    """Stopping time vs intrusion depth, one series per shear model, labelled by pm (kPa)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    key_pm = next((k for k in rows[0] if k.endswith(".pm")), None) if rows else None
    key_sh = next((k for k in rows[0] if k.endswith(".shear_model")), None) if rows else None
    groups: dict[str, list] = {}
    for r in rows:
        groups.setdefault(r.get(key_sh, "sqrt") if key_sh else "sqrt", []).append(r)
    for name, rs in groups.items():
        D = [_num(r, "penetration_depth_m") * 1e3 for r in rs]
        T = [_num(r, "stopping_time_s") * 1e3 for r in rs]
        ax.plot(D, T, "o-", label=f"SPH 2D, Y model {name}")
        for d, t, r in zip(D, T, rs):
            if key_pm and math.isfinite(d) and math.isfinite(t):
                ax.annotate(f"{float(r[key_pm]) / 1e3:g}", (d, t), fontsize=8)
    small = [e for e in lab if e["diameter_m"] < 1.5e-3]
    ax.plot([e["depth_m"] * 1e3 for e in small], [e["time_s"] * 1e3 for e in small], "ks", label="lab, ~1 mm (Table 2)")
    m = 4 / 3 * math.pi * 0.55e-3 ** 3 * 2540.0
    ax.plot([eq12_depth_m(m, 0.65) * 1e3], [eq13_time_s(m, 0.65) * 1e3], "k*", ms=12,
            label="eq. 12/13, 1.1 mm glass, 0.65 m/s")
    ax.set_xlabel("intrusion depth D (mm)")
    ax.set_ylabel("stopping time T (ms)")
    ax.legend(fontsize=8)
    _save(fig, path)


def fig17(rows: list[dict], lab: list[dict], path) -> None:
    """Depth vs momentum per cross section m v0 / A (2D converted by eq. 16), with Table 2 and eq. 12."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    radii = [_num(r, "projectile_radius_m") for r in rows]
    rad = sorted({round(R, 9) for R in radii if math.isfinite(R)})
    for R in rad:
        rs = sorted((r for r in rows if abs(_num(r, "projectile_radius_m") - R) < 1e-9),
                    key=lambda r: _num(r, "momentum_per_area_3d_eq16_kg_m_s"))
        ax.plot([_num(r, "momentum_per_area_3d_eq16_kg_m_s") for r in rs],
                [_num(r, "penetration_depth_m") * 1e3 for r in rs], "o-",
                label=f"SPH 2D, {2 * R * 1e3:.2g} mm (eq. 16)")
    for sel, mk, lbl in ((lambda e: e["diameter_m"] < 1.5e-3, "ks", "lab ~1 mm"),
                         (lambda e: e["diameter_m"] >= 1.5e-3, "k^", "lab ~3 mm")):
        es = [e for e in lab if sel(e)]
        ax.plot([e["P_kg_m_s"] for e in es], [e["depth_m"] * 1e3 for e in es], mk, label=f"{lbl} (Table 2)")
    v = np.linspace(0.05, 1.05, 50)
    for d, rho, ls in ((1.0e-3, 2854.0, "k--"), (2.9e-3, 2404.0, "k:")):
        m = 4 / 3 * math.pi * (d / 2) ** 3 * rho
        ax.plot(m * v / (math.pi * (d / 2) ** 2), eq12_depth_m(m, v) * 1e3, ls, label=f"eq. 12, {d * 1e3:.2g} mm")
    ax.set_xlabel("m v0 / A (kg m^-1 s^-1), 3D")
    ax.set_ylabel("intrusion depth D (mm)")
    ax.legend(fontsize=8)
    _save(fig, path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mpisph.diagnostics.penetration_plots")
    ap.add_argument("study_csv", nargs="+", help="study.csv file(s) of `python -m mpisph study` (rows are merged)")
    ap.add_argument("--out", default=None, help="folder of the PNGs (default: beside the first CSV)")
    ap.add_argument("--table", default=None, help=f"Table 2 CSV (default {TABLE2})")
    ap.add_argument("--figure", choices=("13", "17", "both"), default="both")
    args = ap.parse_args(argv)
    rows = [r for p in args.study_csv for r in read_csv(p)]
    out = Path(args.out or Path(args.study_csv[0]).parent)
    out.mkdir(parents=True, exist_ok=True)
    lab = table2(args.table)
    if args.figure in ("13", "both"):
        fig13(rows, lab, out / "fig13_time_vs_depth.png")
    if args.figure in ("17", "both"):
        fig17(rows, lab, out / "fig17_depth_vs_momentum.png")
    print(f"penetration_plots: {len(rows)} cases -> {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
