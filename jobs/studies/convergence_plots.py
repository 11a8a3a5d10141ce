#!/usr/bin/env python
"""Error against cost for the convergence ladders of docs/ACCURACY.md: one PNG per observable and a Markdown table
of observed orders and Richardson estimates.

Reads the ladders' figures from docs/accuracy/*.csv (bounce, two_body, bead, fragmentation: the figures of the
tables in docs/ACCURACY.md), optionally replaced rung by rung by the study.csv of a `jobs/studies/convergence.sh`
run (`--study bead=OUT/bead`), and writes docs/img/convergence_<observable>.png. Each figure has two panels
against the CPU seconds of a run (all ranks together, log scale): left the observable itself, with the lab's
band where docs/ACCURACY.md or docs/VALIDATION.md gives one; right |observable - reference|, the reference being
the scene's finest fixed-h run (named in the legend), log-log. One line per scene and h mode.

Observed order and Richardson estimate: for every three rungs of one line (coarse to fine) whose resolutions
grow by one constant ratio r, p = ln(|f1 - f2| / |f2 - f3|) / ln(r) and f_inf = f3 + (f3 - f2) / (r^p - 1),
computed only where f1 - f2 and f2 - f3 have the same sign ("not monotone: no order" otherwise; "two rungs
equal" where one is zero) and shrink (p > 0; "differences grow: no order" otherwise). The line's three finest
rungs are also given where their ratios r_a, r_b differ: p then solves (f1 - f2) / (f2 - f3) =
r_b^p (r_a^p - 1) / (r_b^p - 1) (the error model f = f_inf + C dx^p; Celik et al. 2008, J. Fluids Eng. 130,
078001), and f_inf = f3 + (f3 - f2) / (r_b^p - 1).

The CPU seconds of a rung: the all-ranks figure where the docs give one, else CPU-s per rank (the largest rank's)
times the ranks.

Usage:
  python jobs/studies/convergence_plots.py                       # docs/accuracy/*.csv -> docs/img, table on stdout
  python jobs/studies/convergence_plots.py --study bead=runs/convergence/bead --img /tmp/img
  python jobs/studies/convergence_plots.py --table-only
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import tomllib
from pathlib import Path

from mpisph.app.converge import observed_order

ROOT = Path(__file__).resolve().parents[2]
SEED_BEAD_SPACING = 26.8e-6  # m: the seed's lattice spacing of the bead drop ("1x")
AGGREGATE_RADIUS = 0.5e-3    # m: the bounce, two-body and fragmentation aggregates

# ladder -> its CSV in docs/accuracy (speed.csv, e against impact speed, is not a resolution ladder: not read).
# A rung's resolution (larger = finer): particles per radius, or 1 / (spacing in seed spacings) for the bead.
LADDERS = {"bounce": "bounce.csv", "two_body": "two_body.csv", "bead": "bead.csv",
           "fragmentation": "fragmentation.csv"}

# one figure per observable: (png stem, ladders, column, axis label, lab band (lo, hi, label) or None)
OBSERVABLES = [
    ("bounce_e", ("bounce", "two_body"), "e", "coefficient of restitution e",
     (0.1, 0.3, "lab: e ~ 0.2 +- 0.1")),
    ("bounce_contact_time", ("bounce", "two_body"), "contact_time_ms", "contact time (ms)", None),
    ("bounce_max_phi", ("bounce", "two_body"), "max_phi", "largest filling factor", None),
    ("bounce_compacted_mass", ("bounce", "two_body"), "compacted_mass", "compacted mass fraction", None),
    ("bead_depth", ("bead",), "D_over_eq12", "bead drop: D / eq. 12",
     (0.85, 1.15, "0.85-1.15 of the lab fit (docs/VALIDATION.md)")),
    ("bead_time", ("bead",), "T_over_eq13", "bead drop: T / eq. 13",
     (0.85, 1.15, "0.85-1.15 of the lab fit (docs/VALIDATION.md)")),
    ("bead_rms", ("bead",), "rms_vs_sine_law", "bead drop: curve rms against the sine law (of D)",
     (0.0, 0.026, "lab scatter <= 0.026")),
    ("bead_volume", ("bead",), "compacted_volume_revolved_phi020",
     "bead drop: revolved volume, phi > 0.20 (bead volumes)",
     (0.8, 1.2, "lab (3D): 0.8-1.2 bead volumes")),
    ("fragmentation_stuck", ("fragmentation",), "stuck", "8.4 m/s fragmentation: stuck mass fraction",
     (0.05, 0.2, "lab ~0.1 (band 0.05-0.2)")),
]

H_LABEL = {"fixed": "fixed h", "follows_rho": "h follows rho"}


def num(text):
    """A CSV cell as a float, None where empty."""
    text = (text or "").strip()
    return float(text) if text else None


def read_ladder(csv_dir: Path, ladder: str) -> list[dict]:
    """The rows of one ladder's CSV, cells as floats where numeric, with `resolution` and `cpu_s` added."""
    path = csv_dir / LADDERS[ladder]
    if not path.is_file():
        return []
    rows = []
    with open(path, newline="") as f:
        for raw in csv.DictReader(f):
            r = {}
            for k, v in raw.items():
                try:
                    r[k] = num(v)
                except ValueError:
                    r[k] = v
            r["ladder"] = ladder
            r["source"] = str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)
            finish(r, ladder)
            rows.append(r)
    return rows


def finish(r: dict, ladder: str) -> None:
    """Add the resolution (larger = finer) and the CPU seconds of all ranks."""
    if ladder == "bead":
        r["resolution"] = 1.0 / r["spacing_over_seed"]
    else:
        r["resolution"] = r["particles_per_radius"]
    if r.get("cpu_s_all_ranks") is not None:
        r["cpu_s"] = r["cpu_s_all_ranks"]
    elif r.get("cpu_s_per_rank") is not None:
        r["cpu_s"] = r["cpu_s_per_rank"] * (r.get("ranks") or 1)
    else:
        r["cpu_s"] = None


def study_rows(ladder: str, folder: Path, ranks_per_case: int) -> list[dict]:
    """Rows in the ladder's columns from a `python -m mpisph study` folder's study.csv."""
    rows = []
    with open(folder / "study.csv", newline="") as f:
        for s in csv.DictReader(f):
            if s.get("failed"):
                continue
            def g(key, s=s):  # a number of the case: its study.csv cell, else its scene.toml
                return num(s[key]) if s.get(key) not in (None, "") else scene_value(folder, s["case"], key)
            vh = (s.get("effects.variable_h") or "false").strip().lower() == "true"
            r = {"ladder": ladder, "h_mode": "follows_rho" if vh else "fixed", "steps": g("steps"),
                 "particles": g("particles"), "cpu_s_per_rank": g("cpu_time_s"), "ranks": ranks_per_case,
                 "cpu_s_all_ranks": None, "source": str(folder / "study.csv")}
            if ladder in ("bounce", "two_body"):
                key = "bodies.aggregate.spacing" if ladder == "bounce" else "bodies.upper.spacing"
                dx = g(key)
                r.update(scene="wall" if ladder == "bounce" else "two_body",
                         particles_per_radius=round(AGGREGATE_RADIUS / dx, 6),
                         e=g("coefficient_of_restitution"),
                         contact_time_ms=None if g("contact_time_s") is None else g("contact_time_s") * 1e3,
                         max_phi=g("max_filling_factor"), compacted_mass=g("compacted_mass_fraction"))
            elif ladder == "bead":
                dx = g("bodies.dust.spacing")
                ratio = lambda a, b: None if g(a) is None or not g(b) else g(a) / g(b)  # noqa: E731
                r.update(scene="bead", spacing_over_seed=round(dx / SEED_BEAD_SPACING, 6), spacing_m=dx,
                         D_over_eq12=ratio("penetration_depth_m", "eq12_depth_m"),
                         T_over_eq13=ratio("stopping_time_s", "eq13_stopping_time_s"),
                         rms_vs_sine_law=g("deceleration_rms_vs_sine_law"),
                         compacted_volume_2d_phi018=g("compressed_volume_bead_volumes"),
                         compacted_volume_revolved_phi018=g("compressed_volume_revolved_bead_volumes"))
                r.update(cumulated_volumes(folder / f"case_{int(g('case')):03d}" / "summary.json"))
            elif ladder == "fragmentation":
                dx = g("bodies.aggregate.spacing")
                shifted = "shifted" in folder.name
                r.update(scene="shifted" if shifted else "calibrated",
                         particles_per_radius=round(AGGREGATE_RADIUS / dx, 6),
                         stuck=g("sticking_mass_fraction"), sliding=g("sliding_mass_fraction"),
                         fragments=g("n_fragments"))
            finish(r, ladder)
            rows.append(r)
    return rows


def scene_value(folder: Path, case: str, key: str):
    """A key the study did not vary (`bodies.NAME.KEY`), from the case's resolved scene.toml; None if absent."""
    parts = key.split(".")
    if len(parts) != 3 or parts[0] != "bodies":
        return None
    path = folder / f"case_{int(case):03d}" / "scene.toml"
    if not path.is_file():
        return None
    bodies = tomllib.loads(path.read_text()).get("bodies", [])
    return next((b.get(parts[2]) for b in bodies if b.get("name") == parts[1]), None)


def cumulated_volumes(summary: Path) -> dict:
    """The compacted volumes above phi 0.18 and 0.20, 2D and revolved, from a bead case's summary.json (study.csv
    keeps only numbers, not the cumulated-volume lists)."""
    if not summary.is_file():
        return {}
    cum = json.loads(summary.read_text()).get("diagnostics", {}).get("cumulated_volume_bead_volumes")
    if not cum:
        return {}
    out = {}
    for phi, tag in ((0.18, "phi018"), (0.20, "phi020")):
        k = min(range(len(cum["phi"])), key=lambda i: abs(cum["phi"][i] - phi))
        if abs(cum["phi"][k] - phi) < 1e-9:
            out[f"compacted_volume_2d_{tag}"] = cum["volume_2d"][k]
            out[f"compacted_volume_revolved_{tag}"] = cum["volume_revolved"][k]
    return out


def merge(rows: list[dict], new: list[dict]) -> list[dict]:
    """Replace the rungs (scene, h mode, resolution) that `new` measures; keep the others."""
    key = lambda r: (r["scene"], r["h_mode"], round(r["resolution"], 6))  # noqa: E731
    have = {key(r) for r in new}
    return [r for r in rows if key(r) not in have] + new


def lines_of(rows: list[dict], column: str) -> dict[tuple, list[dict]]:
    """(scene, h mode) -> its rungs with a value in `column`, coarse to fine."""
    out: dict[tuple, list[dict]] = {}
    for r in rows:
        if r.get(column) is None:
            continue
        out.setdefault((r["scene"], r["h_mode"]), []).append(r)
    for v in out.values():
        v.sort(key=lambda r: r["resolution"])
    return out


def reference(rows: list[dict], scene: str, column: str) -> dict | None:
    """The scene's finest fixed-h rung with a value in `column`."""
    cand = [r for r in rows if r["scene"] == scene and r["h_mode"] == "fixed" and r.get(column) is not None]
    return max(cand, key=lambda r: r["resolution"]) if cand else None


def order(f1: float, f2: float, f3: float, r: float) -> tuple[float | None, float | None, str]:
    """Observed order p and Richardson estimate f_inf from three rungs at a constant refinement ratio r
    (`mpisph.app.converge.observed_order`, the spacings r^2, r, 1)."""
    if f1 == f2 or f2 == f3:
        return None, None, "two rungs equal (to the digits given): no order"
    o = observed_order([r * r, r, 1.0], [f1, f2, f3])
    if not o["monotone"]:
        return None, None, "not monotone: no order"
    if o["order"] <= 0:
        return o["order"], None, "differences grow: no order"
    return o["order"], o["richardson"], ""


def order_general(f1: float, f2: float, f3: float, ra: float, rb: float) -> tuple[float | None, float | None, str]:
    """As `order` for ratios ra (rungs 1 -> 2) and rb (2 -> 3) that differ: p from
    (f1 - f2) / (f2 - f3) = rb^p (ra^p - 1) / (rb^p - 1), by bisection."""
    d12, d23 = f1 - f2, f2 - f3
    if d12 == 0 or d23 == 0:
        return None, None, "two rungs equal (to the digits given): no order"
    if (d12 > 0) != (d23 > 0):
        return None, None, "not monotone: no order"
    target = math.log(d12 / d23)
    g = lambda p: p * math.log(rb) + math.log((ra ** p - 1) / (rb ** p - 1))  # noqa: E731 (increasing in p)
    lo, hi = 1e-9, 30.0
    if target <= g(lo):
        return None, None, "differences grow: no order"
    if target >= g(hi):
        return None, None, "order above 30: no estimate"
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(mid) < target else (lo, mid)
    p = 0.5 * (lo + hi)
    return p, f3 + (f3 - f2) / (rb ** p - 1), ""


def triples(line: list[dict]) -> list[tuple[dict, dict, dict, float]]:
    """Every three rungs (coarse to fine, not necessarily adjacent) whose resolutions grow by one ratio."""
    out = []
    n = len(line)
    for i in range(n):
        for j in range(i + 1, n):
            for k in range(j + 1, n):
                a, b, c = (line[m]["resolution"] for m in (i, j, k))
                r1, r2 = b / a, c / b
                if abs(r1 - r2) <= 1e-6 * r1:
                    out.append((line[i], line[j], line[k], r1))
    return out


def rung_name(r: dict) -> str:
    if r["ladder"] == "bead":
        return f"{r['spacing_over_seed']:g}x"
    return f"{r['particles_per_radius']:g}"


def fmt(x: float | None, digits: int = 4) -> str:
    return "" if x is None else f"{x:.{digits}g}"


def order_table(all_rows: dict[str, list[dict]]) -> list[str]:
    """Markdown rows: every constant-ratio triple of a line, and its three finest rungs where their ratios differ."""
    out = ["| observable | scene, h | rungs (coarse to fine) | ratio r (or r_a, r_b) | f1, f2, f3 | observed order p "
           "| Richardson f_inf |",
           "| --- | --- | --- | ---: | --- | ---: | ---: |"]
    for stem, ladders, column, label, _ in OBSERVABLES:
        rows = [r for lad in ladders for r in all_rows.get(lad, [])]
        for (scene, h), line in lines_of(rows, column).items():
            who = f"{scene}, {H_LABEL.get(h, h)}"
            found = []
            for a, b, c, r in triples(line):
                found.append((a, b, c, f"{r:g}", order(a[column], b[column], c[column], r)))
            if len(line) >= 3 and not any(t[0] is line[-3] and t[1] is line[-2] for t in found):
                a, b, c = line[-3:]
                ra, rb = b["resolution"] / a["resolution"], c["resolution"] / b["resolution"]
                found.append((a, b, c, f"{ra:.3g}, {rb:.3g}", order_general(a[column], b[column], c[column], ra, rb)))
            if not found:
                res = ", ".join(rung_name(r) for r in line)
                out.append(f"| {column} | {who} | {res} | | | fewer than three rungs | |")
            for a, b, c, r, (p, finf, why) in found:
                out.append(f"| {column} | {who} | {rung_name(a)}, {rung_name(b)}, {rung_name(c)} | {r} | "
                           f"{fmt(a[column])}, {fmt(b[column])}, {fmt(c[column])} | "
                           f"{why or fmt(p, 2)} | {fmt(finf) if not why else ''} |")
    return out


def plot(all_rows: dict[str, list[dict]], img: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    img.mkdir(parents=True, exist_ok=True)
    written = []
    markers = {"fixed": "o", "follows_rho": "s"}
    colours = {"wall": "C0", "two_body": "C1", "bead": "C2", "calibrated": "C3", "shifted": "C4"}
    for stem, ladders, column, label, lab in OBSERVABLES:
        rows = [r for lad in ladders for r in all_rows.get(lad, [])]
        lines = lines_of(rows, column)
        if not lines:
            continue
        fig, (ax_v, ax_e) = plt.subplots(1, 2, figsize=(11, 5.2))
        if lab is not None:
            ax_v.axhspan(lab[0], lab[1], color="0.9", zorder=0, label=lab[2])
        errs = {}
        for (scene, h), line in lines.items():
            pts = [r for r in line if r["cpu_s"] is not None]
            ref = reference(rows, scene, column)
            if ref is not None:
                errs[(scene, h)] = (ref, [(r["cpu_s"], abs(r[column] - ref[column]), r) for r in pts if r is not ref])
        nonzero = [e[1] for _, es in errs.values() for e in es if e[1] > 0]
        floor = 0.5 * min(nonzero) if nonzero else None
        refs_done, zero_labelled = set(), False
        no_cpu = [f"{scene.replace('_', ' ')} {rung_name(r)}" for (scene, _), line in lines.items()
                  for r in line if r["cpu_s"] is None]
        if no_cpu:
            ax_v.text(0.02, 0.02, "no CPU figure, not drawn: " + ", ".join(no_cpu), transform=ax_v.transAxes,
                      fontsize=7, va="bottom")
        for (scene, h), line in lines.items():
            pts = [r for r in line if r["cpu_s"] is not None]
            colour = colours.get(scene)
            style = dict(marker=markers.get(h, "^"), color=colour, linestyle="-" if h == "fixed" else "--",
                         mfc="none" if h != "fixed" else colour)
            name = f"{scene.replace('_', ' ')}, {H_LABEL.get(h, h)}"
            if pts:
                ax_v.plot([r["cpu_s"] for r in pts], [r[column] for r in pts], label=name, **style)
                for r in pts:
                    ax_v.annotate(rung_name(r), (r["cpu_s"], r[column]), textcoords="offset points",
                                  xytext=(4, 4), fontsize=7)
            if (scene, h) not in errs:
                continue
            ref, es = errs[(scene, h)]
            nz = [e for e in es if e[1] > 0]
            if nz:
                ax_e.plot([e[0] for e in nz], [e[1] for e in nz], label=name, **style)
            for x, y, r in es:
                if y > 0:
                    ax_e.annotate(rung_name(r), (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
                elif floor is not None:
                    ax_e.plot([x], [floor], marker="v", color=colour, linestyle="none",
                              label=None if zero_labelled else "equal to the reference (to the digits given)")
                    zero_labelled = True
                    ax_e.annotate(rung_name(r), (x, floor), textcoords="offset points", xytext=(4, 4), fontsize=7)
            if scene not in refs_done and ref["cpu_s"] is not None:
                refs_done.add(scene)
                unit = " per radius" if ref["ladder"] != "bead" else ""
                ax_e.axvline(ref["cpu_s"], color=colour or "k", linestyle=":", linewidth=1.2,
                             label=f"reference, {scene.replace('_', ' ')}: {rung_name(ref)}{unit}, fixed h, "
                                   f"{ref[column]:g}")
        for ax in (ax_v, ax_e):
            ax.set_xscale("log")
            ax.set_xlabel("CPU seconds of the run (all ranks)")
            ax.grid(True, which="major", alpha=0.4)
            ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
        ax_v.set_ylabel(label)
        ax_v.set_title("the value (labels: particles per radius, or spacing in seed spacings)", fontsize=9)
        if nonzero:
            ax_e.set_yscale("log")
        ax_e.set_ylabel("|value - value of the finest fixed-h run|")
        ax_e.set_title("difference from the finest fixed-h run of the same scene", fontsize=9)
        fig.suptitle(label, fontsize=10)
        fig.tight_layout()
        path = img / f"convergence_{stem}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--csv", type=Path, default=ROOT / "docs" / "accuracy", help="folder of the ladders' CSVs")
    ap.add_argument("--img", type=Path, default=ROOT / "docs" / "img", help="where the PNGs go")
    ap.add_argument("--study", action="append", default=[], metavar="LADDER=DIR",
                    help="a convergence.sh study folder whose study.csv replaces the CSV's rungs it measures "
                         "(bounce, two_body, bead, fragmentation; fragmentation folders named *shifted* are the "
                         "shifted set)")
    ap.add_argument("--ranks-per-case", type=int, default=1,
                    help="ranks each --study case ran on (study.csv's cpu_time_s is per rank)")
    ap.add_argument("--table-only", action="store_true", help="print the order table, write no PNG")
    args = ap.parse_args(argv)
    all_rows = {lad: read_ladder(args.csv, lad) for lad in LADDERS}
    for item in args.study:
        lad, _, folder = item.partition("=")
        if lad not in LADDERS or not folder:
            ap.error(f"--study {item!r}: expected LADDER=DIR with LADDER one of {', '.join(LADDERS)}")
        all_rows[lad] = merge(all_rows[lad], study_rows(lad, Path(folder), args.ranks_per_case))
    print("\n".join(order_table(all_rows)))
    if not args.table_only:
        for p in plot(all_rows, args.img):
            print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
