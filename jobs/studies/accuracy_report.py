"""Tables and figures of docs/ACCURACY.md from the bounce studies' output folders (jobs/studies/bounce_*.sh).

    python jobs/studies/accuracy_report.py STUDY_DIR [STUDY_DIR ...] [--img docs/img] [--lab 0.2 --band 0.1]

For each folder (a `python -m mpisph study` output: study.csv, study.json, case_NNN/summary.json) prints a
Markdown table (setting, restitution e, peak rebound velocity / impact velocity, separated or stuck, largest
filling factor, particles, steps, wall and CPU time, particle-steps per wall and per CPU second, deviation of e
and max phi from the reference case, of e from the lab figure) and writes IMG/accuracy_<folder name>.png: e and
the largest filling factor against CPU time (particle-steps for a study without CPU times), with the lab band,
and the centre-of-mass velocity traces.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import tomllib
from pathlib import Path

import numpy as np

RADIUS_M = 0.5e-3  # the aggregate's radius in jobs/bouncing_aggregate.toml


def load(folder: Path, keys: list[str] | None = None) -> tuple[list[str], int, list[dict]]:
    """The study's rows; for a study still running (no study.json yet) the finished cases, read from
    case_NNN/summary.json and scene.toml for the given keys, the last finished case as reference."""
    if (folder / "study.json").exists():
        meta = json.loads((folder / "study.json").read_text())
        keys = [kv.split("=", 1)[0] for kv in meta["cases"][0]]
        ref = int(meta["reference"])
        with open(folder / "study.csv") as f:
            rows = list(csv.DictReader(f))
    else:
        if not keys:
            raise SystemExit(f"{folder}: no study.json yet; name the varied keys with --keys")
        rows = []
        for case in sorted(folder.glob("case_*/summary.json")):
            summ = json.loads(case.read_text())
            sc = tomllib.loads((case.parent / "scene.toml").read_text())
            rows.append({"case": case.parent.name[5:], **{k: str(lookup(sc, k)) for k in keys},
                         "wall_time_s": summ["wall_time_s"] - summ["first_step_s"],
                         "particle_steps_per_s": summ["particle_steps_per_s"], "particles": summ["particles"],
                         "steps": summ["steps"], **numeric(summ.get("diagnostics", {}))})
        ref = len(rows) - 1
    for r in rows:
        summ = folder / f"case_{int(r['case']):03d}" / "summary.json"
        d = json.loads(summ.read_text()).get("diagnostics", {}) if summ.exists() else {}
        r["separated"] = d.get("separated")
        r["contact_time_s"] = d.get("contact_time_s")
        trace = folder / f"case_{int(r['case']):03d}" / "bounce.csv"
        if trace.exists():  # largest rebound of the centre of mass: the residual oscillation of a stuck aggregate
            v = np.loadtxt(trace, delimiter=",", skiprows=2, ndmin=2)[:, 1]
            r["peak_rebound"] = float(v.max() / -v[0]) if len(v) else float("nan")
    return keys, ref, rows


def lookup(scene: dict, key: str):
    """scene[section][key], or for `bodies.NAME.key` the body called NAME."""
    sec, *rest = key.split(".")
    if sec == "bodies":
        return next(b for b in scene["bodies"] if b["name"] == rest[0])[rest[1]]
    return scene[sec][rest[0]]


def numeric(d: dict) -> dict:
    return {k: v for k, v in d.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}


def num(r: dict, k: str) -> float:
    try:
        return float(r.get(k) or "nan")
    except ValueError:
        return float("nan")


def label(r: dict, keys: list[str]) -> str:
    parts = []
    for k in keys:
        v = r[k]
        if k.endswith(".spacing"):
            v = f"{float(v):.4g} m ({RADIUS_M / float(v):.0f}/R)"
        parts.append(f"{k.split('.')[-1]} = {v}")
    return ", ".join(parts)


def short_label(r: dict, keys: list[str]) -> str:
    return ", ".join(str(r[k]) if not k.endswith(".spacing") else f"{RADIUS_M / float(r[k]):.0f}/R" for k in keys)


def table(keys, ref, rows, lab: float) -> str:
    out = ["| setting | e | peak v_n/v0 | outcome | max phi | particles | steps | particle-steps | wall s | CPU s "
           "| p-steps/s (wall) | p-steps/s (CPU) | e - e_ref | max phi vs ref | e - lab |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    e_ref, phi_ref = (num(rows[ref], k) for k in ("coefficient_of_restitution", "max_filling_factor"))
    for i, r in enumerate(rows):
        if r.get("failed"):
            out.append(f"| {label(r, keys)} | failed: {r['failed']} |" + " |" * 13)
            continue
        e, cpu, steps, n = (num(r, k) for k in ("coefficient_of_restitution", "cpu_time_s", "steps", "particles"))
        phi = num(r, "max_filling_factor")
        outcome = "bounces" if r["separated"] else "sticks"
        rate = n * (steps - 1) / cpu if cpu > 0 else float("nan")
        dev = "reference | reference" if i == ref else f"{e - e_ref:+.4f} | {(phi - phi_ref) / phi_ref:+.1%}"
        out.append(f"| {label(r, keys)} | {e:.4f} | {num(r, 'peak_rebound'):.3f} | {outcome} | {phi:.3f} | {n:.0f} "
                   f"| {steps:.0f} | {n * steps:.3g} | {num(r, 'wall_time_s'):.1f} | {cpu:.1f} "
                   f"| {num(r, 'particle_steps_per_s'):.3g} "
                   f"| {rate:.3g} | {dev} | {e - lab:+.3f} |")
    return "\n".join(out)


def figure(folder, name, keys, ref, rows, lab: float, band: float, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ok = [r for r in rows if not r.get("failed")]
    cpu = [num(r, "cpu_time_s") for r in ok]
    xlabel = "CPU time (s, first step excluded)"
    if not all(math.isfinite(c) for c in cpu):  # a study run without CPU times: the deterministic cost
        cpu = [num(r, "particles") * num(r, "steps") for r in ok]
        xlabel = "particle-steps (particles x steps)"
    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(13.0, 3.8))
    a1.axhspan(lab - band, lab + band, color="0.85", label=f"lab e = {lab} +- {band} (seed 5.1.1)")
    a1.axhline(lab, color="k", ls="--", lw=0.8)
    a1.axhline(0.0, color="0.5", lw=0.5)
    for r, c in zip(ok, cpu):
        e, phi = num(r, "coefficient_of_restitution"), num(r, "max_filling_factor")
        mk = dict(marker="o", ms=7, mfc="C0" if r["separated"] else "white", mec="C3" if rows.index(r) == ref
                  else "C0", mew=1.5)
        a1.plot([c], [e], ls="none", **mk)
        a1.plot([c], [num(r, "peak_rebound")], ls="none", marker="x", color="C2", ms=6,
                label="peak v_n/v0 over the run" if r is ok[0] else None)
        a2.plot([c], [phi], ls="none", **mk)
        short = short_label(r, keys)
        a1.annotate(short, (c, e), fontsize=7, xytext=(4, 4), textcoords="offset points")
        a2.annotate(short, (c, phi), fontsize=7, xytext=(4, 4), textcoords="offset points")
    a1.margins(x=0.3)
    a2.margins(x=0.3)
    for r in ok:  # the centre-of-mass velocity traces
        trace = folder / f"case_{int(r['case']):03d}" / "bounce.csv"
        if trace.exists():
            d = np.loadtxt(trace, delimiter=",", skiprows=2, ndmin=2)
            a3.plot(d[:, 0] * 1e3, d[:, 1] / -d[0, 1], lw=1.2 if rows.index(r) == ref else 0.9,
                    label=short_label(r, keys))
    a3.axhline(lab, color="k", ls="--", lw=0.8)
    a3.axhline(0.0, color="0.5", lw=0.5)
    a3.set_xlabel("t (ms)")
    a3.set_ylabel("v_n / v0 (centre of mass)")
    a3.legend(fontsize=7)
    a1.set_xlabel(xlabel)
    a1.set_ylabel("coefficient of restitution e")
    a1.set_ylim(min(-0.05, min(num(r, "coefficient_of_restitution") for r in ok) - 0.02), lab + band + 0.05)
    a1.legend(fontsize=7, loc="upper right")
    a2.set_xlabel(xlabel)
    a2.set_ylabel("largest filling factor")
    if any(c > 0 and math.isfinite(c) for c in cpu) and max(cpu) / max(min(cpu), 1e-9) > 20:
        a1.set_xscale("log")
        a2.set_xscale("log")
    fig.suptitle(f"{name}: e = -v_n(t_end)/v0; open circle = sticks, filled = bounces, red edge = reference",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("folders", nargs="+", type=Path)
    ap.add_argument("--img", type=Path, default=Path("docs/img"))
    ap.add_argument("--lab", type=float, default=0.2, help="lab restitution (seed 5.1.1)")
    ap.add_argument("--keys", nargs="*", default=None, help="varied keys, for a study still running")
    ap.add_argument("--band", type=float, default=0.1, help="half width of the lab band")
    args = ap.parse_args()
    args.img.mkdir(parents=True, exist_ok=True)
    for folder in args.folders:
        keys, ref, rows = load(folder, args.keys)
        name = folder.name
        print(f"### {name}\n\n{table(keys, ref, rows, args.lab)}\n")
        figure(folder, name, keys, ref, rows, args.lab, args.band, args.img / f"accuracy_{name}.png")


if __name__ == "__main__":
    main()
