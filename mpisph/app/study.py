"""`python -m mpisph study JOB.toml --vary key=v1,v2,... [--vary ...]`: what accuracy costs in time.
(`--converge KEY=V1,V2,...` runs a resolution ladder instead: `mpisph.app.converge`.)

Runs the scene over the grid (outer product) of the numerical choices given, and reports for each case the
scene's diagnostics, their deviation from the reference case (by default the last value of every --vary
key, e.g. the finest resolution; `--reference k` picks case k) and from a lab figure (`--lab key=value`),
the wall and CPU time (without the first step, which compiles) and particle-steps per second: a CSV, a table
on the terminal, a PNG of error against cost with the Pareto front (study.png) and, with one --vary key, the
plotted diagnostic against that key with the lab's figure (study_vs_key.png). The plotted diagnostic is --metric,
else the first --lab one, else the scene diagnostic's primary observable (the bounce's e, the stuck fraction, the
penetration depth). Under `mpirun -n N` the cases run as
independent jobs, several at once: the communicator is split into min(N, cases) groups, each running its share
of the cases.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

from ..errors import ConfigError, one_line
from .cases import cases, numeric_leaves, parse_lab, parse_vary, vary_keys  # noqa: F401  (study's own names)


def pareto(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the points not dominated in (cost, error), both to be small."""
    front = []
    for i, (c, e) in enumerate(points):
        if not any((c2 <= c and e2 <= e) and (c2 < c or e2 < e) for j, (c2, e2) in enumerate(points) if j != i):
            front.append(i)
    return sorted(front, key=lambda i: points[i][0])


def main(argv: list[str], comm=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mpisph study")
    ap.add_argument("job")
    ap.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...",
                    help="a scene key and its values; keys varied together: K1,K2=[a1,a2],[b1,b2]")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--out", default=None)
    ap.add_argument("--max-steps", type=int, default=None)
    ap.add_argument("--reference", type=int, default=None, help="index of the reference case (default: the last)")
    ap.add_argument("--lab", action="append", default=[], metavar="DIAGNOSTIC=VALUE",
                    help="a lab figure to compare a diagnostic with, e.g. coefficient_of_restitution=0.2")
    ap.add_argument("--metric", default=None,
                    help="diagnostic plotted (default: the first --lab one, else the scene diagnostic's primary one)")
    from . import converge
    converge.add_arguments(ap)
    args = ap.parse_args(argv)
    if args.converge is not None:
        if args.vary:
            raise ConfigError("--converge runs one ladder: give it without --vary")
        return converge.main(args, comm)
    if not args.vary:
        raise ConfigError("study: give --vary KEY=V1,V2,... (a grid of cases) or --converge KEY=V1,V2,... (a "
                          "resolution ladder)")
    from ..scene import reader as scene_mod
    from ..jobs import scene_file
    from .run import default_out_dir, run_scene
    from ..solver.simulation import NonFiniteError
    from ..solver.timestep import StepCollapse
    path = scene_file(args.job)
    vary = parse_vary(args.vary)
    grid = cases(vary)
    base = scene_mod.load(path, args.overrides)
    for c in grid:  # validate every case before running any
        scene_mod.load(path, args.overrides + c)
    out = Path(args.out or default_out_dir(base).with_name(base["scene"]["name"] + "_study"))
    lab = parse_lab(args.lab)
    size = comm.size if comm is not None else 1
    rank = comm.rank if comm is not None else 0
    n_groups = max(1, min(size, len(grid)))
    color = rank % n_groups
    sub = comm.Split(color, rank) if comm is not None else None
    mine = []
    for k in range(color, len(grid), n_groups):
        sc = scene_mod.load(path, args.overrides + grid[k])
        try:
            s = run_scene(sc, out / f"case_{k:03d}", comm=sub, max_steps=args.max_steps, quiet=True).summary
        except (NonFiniteError, StepCollapse) as e:  # collective on the case's ranks: record it, go on
            s = {"failed": one_line(e), "wall_time_s": float("nan"), "first_step_s": 0.0,
                 "cpu_time_s": float("nan"), "particle_steps_per_s": None, "particles": None, "steps": None}
        if sub is None or sub.rank == 0:
            mine.append((k, s))
    allres = comm.gather(mine, root=0) if comm is not None else [mine]
    if rank != 0:
        return 0
    results = dict(kv for part in allres for kv in part)
    ref_k = len(grid) - 1 if args.reference is None else args.reference
    if not 0 <= ref_k < len(grid):
        raise ConfigError(f"--reference = {args.reference}: allowed 0..{len(grid) - 1}")
    if "failed" in results[ref_k]:
        print(f"study: the reference case {ref_k} failed ({results[ref_k]['failed']}); deviations are not computed")
    ref = numeric_leaves(results[ref_k].get("diagnostics", {}))
    rows = []
    for k, c in enumerate(grid):
        s = results[k]
        diag = numeric_leaves(s.get("diagnostics", {}))
        row = {"case": k, **{kv.split("=", 1)[0]: kv.split("=", 1)[1] for kv in c},
               "wall_time_s": s["wall_time_s"] - s["first_step_s"], "cpu_time_s": s["cpu_time_s"],
               "particle_steps_per_s": s["particle_steps_per_s"],
               "particles": s["particles"], "steps": s["steps"], "failed": s.get("failed", "")}
        for key, val in diag.items():
            row[key] = val
            if key in ref and ref[key] != 0:
                row[f"{key}.rel_dev_from_reference"] = (val - ref[key]) / abs(ref[key])
            if key in lab and lab[key] != 0:
                row[f"{key}.rel_dev_from_lab"] = (val - lab[key]) / abs(lab[key])
        rows.append(row)
    out.mkdir(parents=True, exist_ok=True)
    cols = list(dict.fromkeys(k for r in rows for k in r))
    with open(out / "study.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    (out / "study.json").write_text(json.dumps({"cases": grid, "reference": ref_k, "lab": lab, "rows": rows},
                                               indent=2, default=float))
    metric = args.metric or default_metric(base, lab, ref)
    _print_table(rows, vary_keys(vary), metric)
    if metric is not None:
        _plot(rows, metric, out / "study.png", ref_k)
        if len(vary) == 1:
            _plot_against(rows, vary_keys(vary)[0], metric, lab.get(metric), out / "study_vs_key.png")
    print(f"study: {len(grid)} cases; {out / 'study.csv'}, {out / 'study.png'}")
    return 0


def default_metric(scene: dict, lab: dict, ref: dict) -> str | None:
    """The diagnostic a study plots without --metric: the first --lab one, else the scene diagnostic's PRIMARY
    observable (the bounce's e, the stuck fraction, the penetration depth), else the first numeric one."""
    from ..diagnostics import for_scene
    if lab:
        return next(iter(lab))
    primary = getattr(for_scene(scene), "PRIMARY", None)
    return primary if primary in ref else next(iter(ref), None)


def _print_table(rows, keys, metric):
    head = ["case", *keys, "wall_time_s", "cpu_time_s", "particle_steps_per_s"]
    if metric:
        head += [metric, f"{metric}.rel_dev_from_reference"]
    cells = [[f"{r.get(h, ''):.4g}" if isinstance(r.get(h), float) else str(r.get(h, "")) for h in head] for r in rows]
    width = [max([len(h)] + [len(c[i]) for c in cells]) for i, h in enumerate(head)]  # full names, never cut
    print("  ".join(f"{h:>{w}}" for h, w in zip(head, width)))
    for c in cells:
        print("  ".join(f"{v:>{w}}" for v, w in zip(c, width)))


def _plot(rows, metric, path, ref_k):
    from ..plotting import pyplot
    plt = pyplot()
    key = f"{metric}.rel_dev_from_reference"
    pts = [(r["wall_time_s"], abs(r.get(key, float("nan"))), r["case"]) for r in rows
           if r["case"] != ref_k and math.isfinite(r.get(key, float("nan")))]
    fig, ax = plt.subplots(figsize=(6, 4.5))
    if pts:
        ax.scatter([p[0] for p in pts], [max(p[1], 1e-16) for p in pts], label="cases")
        for c, e, k in pts:
            ax.annotate(str(k), (c, max(e, 1e-16)), fontsize=8)
        front = pareto([(p[0], p[1]) for p in pts])
        ax.plot([pts[i][0] for i in front], [max(pts[i][1], 1e-16) for i in front], "r-", label="Pareto front")
        ax.set_yscale("log")
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel(f"|relative deviation of {metric}| from case {ref_k}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _plot_against(rows, key, metric, lab, path):
    """`metric` against the varied `key` (one point per case, failed cases left out), with the lab's figure as a
    horizontal line when --lab gave one."""
    from ..plotting import pyplot
    plt = pyplot()
    pts = []
    for r in rows:
        try:
            x, y = float(r[key]), float(r.get(metric))
        except (TypeError, ValueError):
            continue
        if math.isfinite(x) and math.isfinite(y):
            pts.append((x, y))
    fig, ax = plt.subplots(figsize=(6, 4.5))
    if pts:
        pts.sort()
        ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", label="mpisph")
    if lab is not None:
        ax.axhline(lab, color="k", ls="--", label=f"lab {lab:g}")
    ax.set_xlabel(key)
    ax.set_ylabel(metric)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
