"""`python -m mpisph study JOB --converge KEY=V1,V2,... [--metric M] [--tol T] [--budget-cpu S]`: a resolution
ladder of any scene, run until its observable stops changing or the budget is spent.

The cases run in the order given (coarse to fine, e.g. `bodies.aggregate.spacing=1e-4,7e-5,5e-5`). After each one
the observable M (a summary diagnostic; default the scene diagnostic's primary one: the bounce's e, the stuck
fraction, the penetration depth) is compared with the case before: the ladder has converged when
|M_k - M_{k-1}| <= T |M_k| (T default 0.02), and it stops when the CPU seconds spent (all ranks) reach the budget
before the next case. Where three cases with a numeric key allow it, the observed order of convergence
p = ln(|M_{k-1} - M_{k-2}| / |M_k - M_{k-1}|) / ln r (r = the key's ratio between cases, constant within 2 %) and
the Richardson estimate M_k + (M_k - M_{k-1}) / (r^p - 1) are given. Writes converge.csv, converge.json and
converge.png (M and |change| against CPU seconds, with the lab figure of --lab) in --out; each case's run folder
is case_NNN beside them. Under mpirun every case runs on all the ranks.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

from ..errors import ConfigError


def observed_order(keys: list[float], values: list[float]) -> dict | None:
    """Observed order and Richardson estimate from the last three cases (see the module docstring), or None."""
    if len(values) < 3 or len(keys) < 3:
        return None
    k0, k1, k2 = keys[-3:]
    m0, m1, m2 = values[-3:]
    if min(k0, k1, k2) <= 0:
        return None
    r1, r2 = k0 / k1, k1 / k2
    if abs(r1 - 1.0) < 1e-9 or abs(r1 / r2 - 1.0) > 0.02:
        return None
    d1, d2 = m1 - m0, m2 - m1
    if d1 == 0.0 or d2 == 0.0 or (d1 > 0) != (d2 > 0):  # not monotone: no order to observe
        return {"order": None, "richardson": None, "ratio": r2, "monotone": False}
    p = math.log(abs(d1) / abs(d2)) / math.log(abs(r2))
    rp = abs(r2) ** p
    return {"order": p, "richardson": m2 + d2 / (rp - 1.0) if rp != 1.0 else None, "ratio": r2, "monotone": True}


def converged(prev: float | None, cur: float, tol: float) -> bool:
    """|cur - prev| <= tol |cur| (never for the first case)."""
    return prev is not None and abs(cur - prev) <= tol * abs(cur)


def main(args, comm=None) -> int:
    from ..scene import reader as scene_mod
    from ..diagnostics import for_scene
    from ..jobs import scene_file
    from .run import default_out_dir, run_scene
    from .cases import numeric_leaves, parse_lab, parse_vary
    if args.tol is not None and not args.tol > 0:
        raise ConfigError(f"--tol {args.tol}: must be > 0 (a relative change)")
    vary = parse_vary([args.converge])
    if len(vary) != 1 or "," in vary[0][0]:
        raise ConfigError(f"--converge {args.converge!r}: one key and its ladder of values, e.g. "
                          "bodies.aggregate.spacing=1e-4,7e-5,5e-5")
    key, values = vary[0]
    path = scene_file(args.job)
    base = scene_mod.load(path, args.overrides)
    for v in values:  # every rung validates before any runs
        scene_mod.load(path, args.overrides + [f"{key}={v}"])
    metric = args.metric or getattr(for_scene(base), "PRIMARY", None)
    if metric is None:
        raise ConfigError("--converge: give --metric DIAGNOSTIC (this scene has no [diagnostics] kind)")
    lab = parse_lab(args.lab).get(metric)
    tol = 0.02 if args.tol is None else args.tol
    out = Path(args.out or default_out_dir(base).with_name(base["scene"]["name"] + "_converge"))
    root = comm is None or comm.rank == 0
    size = comm.size if comm is not None else 1
    rows, prev, spent, status = [], None, 0.0, "ladder ended before converging"
    for k, v in enumerate(values):
        if k > 0 and args.budget_cpu is not None and spent >= args.budget_cpu:  # the first case always runs
            status = f"budget of {args.budget_cpu:g} CPU-s spent before case {k}"
            break
        sc = scene_mod.load(path, args.overrides + [f"{key}={v}"])
        s = run_scene(sc, out / f"case_{k:03d}", comm=comm, max_steps=args.max_steps, quiet=True).summary
        diag = numeric_leaves(s.get("diagnostics", {}))
        if metric not in diag:
            raise ConfigError(f"--metric {metric!r}: case {k} ({key}={v}) reports no such number; it has "
                              f"{', '.join(sorted(diag)) or 'no diagnostics'}")
        cur = diag[metric]
        cpu = (s["cpu_time_s"] + s["first_step_s"]) * size  # all ranks; the first (compiling) step counted
        spent += cpu
        rows.append({"case": k, key: v, metric: cur, "change": None if prev is None else cur - prev,
                     "rel_change": None if prev is None or cur == 0 else (cur - prev) / abs(cur),
                     "cpu_s": cpu, "cpu_s_total": spent, "wall_s": s["wall_time_s"], "particles": s["particles"],
                     "steps": s["steps"], "ranks": size})
        if converged(prev, cur, tol):
            status = f"converged: |change| <= {tol:g} |{metric}| from case {k - 1} to {k}"
            break
        prev = cur
    try:
        keys = [float(r[key]) for r in rows]
    except ValueError:
        keys = []
    order = observed_order(keys, [r[metric] for r in rows])
    if not root:
        return 0
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "converge.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    result = {"key": key, "metric": metric, "tol": tol, "status": status, "lab": lab, "order": order, "rows": rows}
    (out / "converge.json").write_text(json.dumps(result, indent=2, default=float))
    _plot(rows, key, metric, lab, out / "converge.png")
    width = max(len(key), 12)
    print(f"{'case':>4}  {key:>{width}}  {metric:>14}  {'rel. change':>11}  {'CPU-s':>9}")
    for r in rows:
        rel = "" if r["rel_change"] is None else f"{r['rel_change']:+.3e}"
        print(f"{r['case']:>4}  {str(r[key]):>{width}}  {r[metric]:>14.6g}  {rel:>11}  {r['cpu_s']:>9.1f}")
    if order and order.get("order") is not None:
        print(f"observed order {order['order']:.2f} (ratio {order['ratio']:.3g}), Richardson estimate "
              f"{order['richardson']:.6g}")
    print(f"converge: {status}; {out / 'converge.csv'}, {out / 'converge.png'}")
    return 0


def _plot(rows, key, metric, lab, path):
    from ..plotting import pyplot
    plt = pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.2))
    cpu = [r["cpu_s_total"] for r in rows]
    a1.plot(cpu, [r[metric] for r in rows], "o-", label="mpisph")
    for r in rows:
        a1.annotate(f"{key.rsplit('.', 1)[-1]}={r[key]}", (r["cpu_s_total"], r[metric]), fontsize=7)
    if lab is not None:
        a1.axhline(lab, color="k", ls="--", label=f"lab {lab:g}")
    a1.set_xlabel("CPU seconds spent (cumulative, all ranks)")
    a1.set_ylabel(metric)
    a1.legend()
    ch = [(r["cpu_s_total"], abs(r["rel_change"])) for r in rows if r["rel_change"]]
    if ch:
        a2.plot([c for c, _ in ch], [e for _, e in ch], "o-")
        a2.set_yscale("log")
    a2.set_xlabel("CPU seconds spent (cumulative, all ranks)")
    a2.set_ylabel(f"|relative change of {metric}| from the case before")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The --converge options of `study`."""
    ap.add_argument("--converge", default=None, metavar="KEY=V1,V2,...",
                    help="a resolution ladder (coarse to fine), run until --metric changes by less than --tol")
    ap.add_argument("--tol", type=float, default=None, help="--converge: relative change that ends it (0.02)")
    ap.add_argument("--budget-cpu", type=float, default=None, metavar="S",
                    help="--converge: stop before the next case once S CPU-seconds (all ranks) are spent")

