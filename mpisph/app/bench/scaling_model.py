"""`python -m mpisph bench traffic` and `bench model`: counts on many ranks, and strong and weak scaling to 1,024
ranks predicted from them.

    python -m mpisph bench traffic --job JOB --ranks 1 2 4 8 16 32 64 [--steps 3] [--set KEY=VALUE ...] --out F.json
    python -m mpisph bench model --traffic NAME=F.json[,F2.json] [...] --calibration C.json [C2.json ...]
        [--latency S] [--bandwidth B_PER_S] [--out DIR]

`traffic` runs `mpisph.app.bench.traffic` under mpiexec on each rank count in turn (oversubscribed on a small
machine: only its counts mean anything there), after a one-rank warm-up that compiles numba's cache once and collects the summaries: per rank count, the mean and largest
over the ranks of the owned rows, ghosts, wall mirrors and pair-list entries per step, and of what a rank sends
per step and per rebuild, by purpose (`decomposition.traffic`); each rank count's raw records go to raw/ beside.

`model` predicts the seconds of a step on P ranks as the slowest rank's

    t = a pairs + b rows + c  +  t_pack ghosts_refreshed  +  t_net,                                     (1)

- a (s per pair-list entry) from the compiled loops' CPU seconds per entry in the steps without a rebuild of the
  `--calibration` runs (`traffic` files of one rank, from a few dozen particles up); b (s per row: owned + mirrors)
  and c (s per step: the Python around the compiled calls) by relative least squares to the rest of those steps'
  CPU seconds; a rebuild adds d rows (the neighbour search, the halo and mirror build), d from
  their rebuild steps, times the rebuild rate (rebuild steps per step) measured in them;
- t_pack (s per ghost row and refresh: numba's pack and unpack of the refreshed fields) timed here, on the
  calibration runs' own refresh width;
- t_net, the interconnect (on paper: `--latency`, `--bandwidth`): point-to-point rows messages x alpha + bytes /
  beta; an Allreduce ceil(log2 P) (alpha + payload / beta) (recursive doubling); the Alltoall of row counts
  (Bruck) ceil(log2 P) (alpha + 4 P / beta); the layout allgather ceil(log2 P) alpha + P payload / beta.

Beyond the rank counts measured, the counts per rank are extrapolated from the measured ones (`extrapolate`): the
ghosts per rank as the shell of a cube of the owned rows n, g = f ((n^(1/3) + 2 r)^3 - n) with r the halo reach in
spacings (2 h + skin) and f from the largest measured rank count (where most box faces are interior), the imbalance
(largest over mean owned rows) as there, the pair entries as the owned ones per owned row plus the measured entries per
ghost, the messages per refresh held at the largest measured figure, the bytes per ghost row as measured.
Every step ends in reductions that wait for all ranks, so the slowest rank's compute is taken as its mean times
1 + cv sqrt(2 ln P) (`jitter_factor`: the expected largest of P normal samples), cv the step-to-step spread of the
CPU seconds (std/mean) measured in the problem's one-rank run, or `--jitter`; the curves without it are given beside.
It writes the predictions (JSON), the check of the compute part against the calibration runs and the problem's own
one- and two-rank runs (run them with a core per rank, alone), and a plot of the strong and weak scaling.
Figures only, never a test.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from ...decomposition.traffic import PURPOSES, ROWS
from .scaling import _mpiexec, scene_file

RANKS_MODEL = (1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024)
#: the interconnect of the model, on paper (docs: benchmarks/README.md, "The scaling model")
LATENCY_S = 2.0e-6
BANDWIDTH_B_S = 1.0e10
WEAK_PER_RANK = 30000


# ---- bench traffic -----------------------------------------------------------------------------------------
def summarise(run: dict) -> dict:
    """One `traffic` file: per-rank means over the counted steps (medians for seconds: a step that loads compiled
    code or meets a neighbour's burst does not move them), then the mean and the largest over the ranks."""
    ranks = run["per_rank"]
    keys = ("owned", "ghosts", "mirrors", "pairs", "cpu_s", "wall_s", "loop_cpu_s")

    def per_rank(rows, key):
        if not rows:
            return math.nan
        return (statistics.median if key.endswith("_s") else statistics.fmean)(r[key] for r in rows)

    out = {"ranks": run["ranks"], "particles": run["particles"], "job": run["job"], "sets": run["sets"],
           "decomposition": run["decomposition"], "reach_over_dx": run.get("reach_over_dx")}
    normal = [[s for s in r["steps"] if not s["forced"]] for r in ranks]
    quiet = [[s for s in st if not s["rebuilt"]] for st in normal]
    forced = [[s for s in r["steps"] if s["forced"]] for r in ranks]
    out["steps_counted"] = len(normal[0])
    out["rebuild_fraction"] = statistics.fmean(s["rebuilt"] for s in normal[0]) if normal[0] else math.nan
    cvs = [statistics.pstdev(x) / statistics.fmean(x) for x in ([s["cpu_s"] for s in q] for q in quiet) if len(x) > 2]
    out["step_cpu_cv"] = statistics.median(cvs) if cvs else math.nan  # a rank's step-to-step spread, std/mean
    for key in keys:
        vals = [per_rank(q, key) for q in quiet]
        out[key] = {"mean": statistics.fmean(vals), "max": max(vals)}
    vals = [per_rank(f, "cpu_s") for f in forced]
    out["rebuild_cpu_s"] = {"mean": statistics.fmean(vals), "max": max(vals)} if forced[0] else None
    for label, sets in (("per_step", quiet), ("per_rebuild", forced)):
        out[label] = {}
        for purpose in PURPOSES:
            fig = {}
            for q in ("calls", "messages", "bytes"):
                vals = [per_rank([s["traffic"].get(purpose, {q: 0}) for s in st], q) if st and st[0]["traffic"]
                        else 0.0 for st in sets]
                fig[q] = {"mean": statistics.fmean(vals), "max": max(vals)}
            out[label][purpose] = fig
    return out


def run_traffic(args) -> int:
    job = str(scene_file(args.job))
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)

    def counted(ranks: int | None, steps: int, rebuilds: int, raw: Path, what: str) -> None:
        """`mpisph.app.bench.traffic` on `ranks` ranks (None: one, without mpiexec), its records to `raw`."""
        cmd = [sys.executable, "-m", "mpisph.app.bench.traffic", "--job", job, "--steps", str(steps), "--rebuilds",
               str(rebuilds), "--out", str(raw), *sum((["--set", s] for s in args.sets), [])]
        if ranks is not None:
            cmd = [_mpiexec(), "-n", str(ranks), *cmd]
        pr = subprocess.run(cmd, env=env, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                            timeout=args.timeout)
        if pr.returncode != 0:
            last = pr.stderr.strip().splitlines()[-1] if pr.stderr.strip() else pr.returncode
            raise SystemExit(f"bench traffic: {what} failed: {last}")

    # compile (or load) numba's cache once on one rank: P ranks that each compile would take P times the CPU (and
    # numba's cache key changes with any source of the package)
    counted(None, 1, 1, out.parent / "raw" / f"{out.stem}_warm.json", "the one-rank warm-up")
    runs = []
    for p in args.ranks:
        raw = out.parent / "raw" / f"{out.stem}_p{p}.json"  # every rank's records, apart from the summaries
        t0 = time.perf_counter()
        counted(p, args.steps, args.rebuilds, raw, f"{p} ranks")
        s = summarise(json.loads(raw.read_text()))
        s["bench_wall_s"] = time.perf_counter() - t0
        s["raw"] = str(raw.relative_to(out.parent))
        runs.append(s)
        ref = s["per_step"]["refresh"]
        print(f"{p:5d} ranks: {s['particles']} particles, owned {s['owned']['mean']:.0f} (max {s['owned']['max']:.0f}), "
              f"ghosts {s['ghosts']['mean']:.0f} (max {s['ghosts']['max']:.0f}), pairs {s['pairs']['max']:.3g}; "
              f"refresh {ref['messages']['max']:.0f} messages, {ref['bytes']['max'] / 1e6:.3f} MB per step (max); "
              f"{s['bench_wall_s']:.0f} s", flush=True)
    out.write_text(json.dumps({"job": args.job, "sets": args.sets, "runs": runs}, indent=2))
    print(f"written: {out}")
    return 0


# ---- bench model -------------------------------------------------------------------------------------------
def calibrate(runs: list[dict]) -> dict:
    """a from the compiled loops' CPU seconds over their pair entries (all quiet steps of the one-rank runs); b and c
    by relative least squares, both >= 0, to the rest of each run's CPU seconds per quiet step against its rows
    (one point per run; include runs of a few dozen particles, whose step is nearly all c); d
    per row of a rebuild from their forced rebuild steps; the rebuild rate as the mean of the runs' fractions."""
    one = [r for r in runs if r["ranks"] == 1]
    if len(one) < 2:
        raise SystemExit(f"bench model: --calibration needs >= 2 one-rank runs of different sizes, got {len(one)}")
    a = sum(r["loop_cpu_s"]["mean"] for r in one) / sum(r["pairs"]["mean"] for r in one)
    rows = np.array([r["owned"]["mean"] + r["mirrors"]["mean"] for r in one])
    t = np.array([r["cpu_s"]["mean"] for r in one])
    rest = t - a * np.array([r["pairs"]["mean"] for r in one])
    # relative least squares (each run's residual over its step time), so that the smallest runs (a few dozen
    # particles: the step's fixed Python) set c and the large ones b; neither may be negative
    B = np.stack([rows, np.ones_like(rows)], axis=1) / t[:, None]
    (b, c), *_ = np.linalg.lstsq(B, rest / t, rcond=None)
    if c < 0.0 or b < 0.0:
        col = 0 if c < 0.0 else 1
        only = float(np.linalg.lstsq(B[:, col:col + 1], rest / t, rcond=None)[0][0])
        b, c = (max(only, 0.0), 0.0) if col == 0 else (0.0, max(only, 0.0))
    b, c = float(b), float(c)
    coef = np.array([a, b, c])
    A = np.array([[r["pairs"]["mean"], rows[i], 1.0] for i, r in enumerate(one)])
    d_vals = [(r["rebuild_cpu_s"]["mean"] - A[i] @ coef) / rows[i] for i, r in enumerate(one) if r["rebuild_cpu_s"]]
    fit = A @ coef
    return {"a_s_per_pair": a, "b_s_per_row": b, "c_s_per_step": c,
            "d_s_per_row_rebuild": float(statistics.median(d_vals)) if d_vals else 0.0,
            "rebuild_fraction": statistics.fmean(r["rebuild_fraction"] for r in one),
            "points": [{"particles": r["particles"], "pairs": r["pairs"]["mean"], "rows": float(rows[i]),
                        "cpu_s": float(t[i]), "fit_s": float(fit[i])} for i, r in enumerate(one)]}


def pack_seconds_per_row(width: int, rows: int = 20000, repeats: int = 20) -> float:
    """CPU seconds to pack and unpack one refreshed ghost row of `width` float64 (`exchange.pack_f64`/
    `unpack_f64`, as `RefreshProgram.run` does), the fastest of `repeats`."""
    from ...decomposition.exchange import pack_f64, unpack_f64
    rng = np.random.default_rng(0)
    views = (np.ascontiguousarray(rng.random((rows * 2, width))),)
    idx = np.sort(rng.choice(rows * 2, rows, replace=False)).astype(np.int64)
    buf = np.empty((rows, width))
    pack_f64(views, idx, buf)
    unpack_f64(buf, views, rows)
    best = math.inf
    for _ in range(repeats):
        c0 = time.thread_time()
        pack_f64(views, idx, buf)
        unpack_f64(buf, views, rows)
        best = min(best, time.thread_time() - c0)
    return best / rows


def _log2(p: int) -> int:
    return math.ceil(math.log2(p)) if p > 1 else 0


def net_seconds(traffic: dict, p: int, latency: float, bandwidth: float) -> float:
    """t_net of eq. (1) for one rank's traffic of one step or rebuild ({purpose: {calls, messages, bytes}}, the
    largest over the ranks of each figure)."""
    if p == 1:
        return 0.0
    t = 0.0
    for purpose, fig in traffic.items():
        calls, msgs, nbytes = fig["calls"], fig["messages"], fig["bytes"]
        if purpose in ROWS:
            t += msgs * latency + nbytes / bandwidth
        elif purpose == "reduce":
            t += _log2(p) * (calls * latency + nbytes / bandwidth)
        elif purpose == "counts":
            t += calls * _log2(p) * (latency + 4.0 * p / bandwidth)
        elif purpose == "layout":
            t += calls * _log2(p) * latency + p * nbytes / bandwidth
        else:  # sync: barrier, bcast of small objects
            t += calls * _log2(p) * latency
    return t


def _fig(traffic: dict, q: str = "max") -> dict:
    return {k: {f: v[f][q] for f in ("calls", "messages", "bytes")} for k, v in traffic.items()}


def step_seconds(counts: dict, cal: dict, pack_s: float, p: int, latency: float, bandwidth: float) -> dict:
    """Eq. (1) for one rank count's counts (a `summarise` record, or an extrapolated one): compute and network
    seconds per step of the slowest rank, rebuilds included at the calibration's rebuild rate."""
    rows = counts["owned"]["max"] + counts["mirrors"]["max"]
    ghosts = counts["ghosts"]["max"]
    refreshes = counts["per_step"]["refresh"]["calls"]["max"]
    compute = (cal["a_s_per_pair"] * counts["pairs"]["max"] + cal["b_s_per_row"] * rows + cal["c_s_per_step"]
               + pack_s * ghosts * refreshes)
    rebuild = cal["d_s_per_row_rebuild"] * (rows + ghosts)
    net_step = net_seconds(_fig(counts["per_step"]), p, latency, bandwidth)
    net_build = net_seconds(_fig(counts["per_rebuild"]), p, latency, bandwidth) if counts.get("per_rebuild") else 0.0
    f = cal["rebuild_fraction"]
    return {"compute_s": compute + f * rebuild, "net_s": net_step + f * max(net_build - net_step, 0.0)}


def extrapolate(measured: list[dict], p: int, n_total: float) -> dict:
    """Counts per rank on `p` ranks for `n_total` particles from the measured runs (see the module docstring); the
    measured record itself where `p` was run with that many particles."""
    for r in measured:
        if r["ranks"] == p and abs(r["particles"] - n_total) <= 1e-6 * n_total:
            return r
    ref = max((r for r in measured if r["ranks"] > 1), key=lambda r: r["ranks"])
    n_ref = ref["owned"]["mean"]
    reach = ref["reach_over_dx"]

    def cube_shell(n):  # rows within `reach` spacings of a cube of n rows, outside it
        return (n ** (1 / 3) + 2 * reach) ** 3 - n

    f = ref["ghosts"]["mean"] / cube_shell(n_ref)
    n = n_total / p
    # the imbalance (largest over mean owned rows) of the measured multi-rank run nearest in rows per rank; one rank
    # holds everything
    near = min((r for r in measured if r["ranks"] > 1), key=lambda r: abs(math.log(r["owned"]["mean"] / n)))
    imb = near["owned"]["max"] / near["owned"]["mean"] if p > 1 else 1.0
    ghosts = f * cube_shell(n) if p > 1 else 0.0
    g_max = ghosts * ref["ghosts"]["max"] / ref["ghosts"]["mean"]
    one = next((r for r in measured if r["ranks"] == 1), None)
    if one is not None:  # entries per owned row as on one rank
        per_owned = one["pairs"]["mean"] / one["owned"]["mean"]
    else:  # no one-rank run: the reference's entries shared by its owned rows and ghosts in proportion
        per_owned = ref["pairs"]["mean"] / (n_ref + ref["ghosts"]["mean"])
    per_ghost = max((ref["pairs"]["mean"] - per_owned * n_ref) / max(ref["ghosts"]["mean"], 1.0), 0.0)
    mirrors = ref["mirrors"]["mean"] / n_ref * n
    scale = g_max / max(ref["ghosts"]["max"], 1.0)

    def traffic(t):  # rows' bytes scale with the ghosts, messages and collectives stay as at the reference
        return {purpose: {**fig, "bytes": {q: v * scale for q, v in fig["bytes"].items()}} if purpose in ROWS
                else fig for purpose, fig in t.items()}

    return {"ranks": p, "particles": n_total, "extrapolated": True,
            "owned": {"mean": n, "max": n * imb}, "ghosts": {"mean": ghosts, "max": g_max},
            "mirrors": {"mean": mirrors, "max": mirrors * imb},
            "pairs": {"mean": per_owned * n + per_ghost * ghosts, "max": (per_owned * n + per_ghost * g_max) * imb},
            "per_step": traffic(ref["per_step"]), "per_rebuild": traffic(ref["per_rebuild"])}


def jitter_factor(p: int, cv: float) -> float:
    """The slowest of p ranks against one, when each rank's compute varies from step to step by `cv` (std/mean)
    independently and every step ends in a reduction that waits for all: the expected largest of p normal
    samples, about mean (1 + cv sqrt(2 ln p))."""
    return 1.0 + cv * math.sqrt(2.0 * math.log(p)) if p > 1 else 1.0


def predict(measured: list[dict], cal: dict, pack_s: float, latency: float, bandwidth: float,
            weak_per_rank: int | None = None, cv: float = 0.0) -> list[dict]:
    """Eq. (1) on each of RANKS_MODEL, for the measured problem (strong scaling) or `weak_per_rank` particles per
    rank (weak scaling); with `cv`, the compute of the slowest rank times `jitter_factor`."""
    n_total = max(r["particles"] for r in measured)
    out = []
    for p in RANKS_MODEL:
        n = weak_per_rank * p if weak_per_rank else n_total
        counts = extrapolate(measured, p, n)
        t = step_seconds(counts, cal, pack_s, p, latency, bandwidth)
        t["compute_s"] *= jitter_factor(p, cv)
        out.append({"ranks": p, "particles": n, "measured_counts": not counts.get("extrapolated", False),
                    "owned_max": counts["owned"]["max"], "ghosts_max": counts["ghosts"]["max"],
                    "pairs_max": counts["pairs"]["max"], **t, "step_s": t["compute_s"] + t["net_s"]})
    t1 = out[0]["step_s"]
    for r in out:
        r["efficiency"] = (t1 / r["step_s"] / r["ranks"]) if not weak_per_rank else t1 / r["step_s"]
    return out


def check(runs: list[dict], cal: dict, pack_s: float) -> list[dict]:
    """The compute part of eq. (1) against the measured CPU seconds per step (slowest rank) of runs with a core
    per rank."""
    rows = []
    for r in runs:
        pred = step_seconds(r, {**cal, "rebuild_fraction": 0.0}, pack_s, r["ranks"], 0.0, math.inf)["compute_s"]
        rows.append({"job": r["job"], "ranks": r["ranks"], "particles": r["particles"], "measured_cpu_s":
                     r["cpu_s"]["max"], "predicted_compute_s": pred, "ratio": pred / r["cpu_s"]["max"]})
    return rows


def plot(curves: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    last = None
    for name, (kind, pts) in curves.items():
        p = [r["ranks"] for r in pts]
        ax = axes[1] if kind == "weak" else axes[0]
        if kind == "strong-dashed":  # the same problem without the jitter, in the colour of the line before
            ax.plot(p, [r["efficiency"] for r in pts], ls="--", color=last, label=name)
            continue
        line, = ax.plot(p, [r["efficiency"] for r in pts], marker="o", label=name)
        last = line.get_color()
        ax.plot([r["ranks"] for r in pts if r["measured_counts"]],
                [r["efficiency"] for r in pts if r["measured_counts"]], "o", color=line.get_color(), mfc="white")
    for ax, title in zip(axes, ("strong scaling (fixed problem)", f"weak scaling ({WEAK_PER_RANK:,} per rank)")):
        ax.set_xscale("log", base=2)
        ax.set_ylim(0, 1.05)
        ax.set_xlabel("ranks")
        ax.set_ylabel("parallel efficiency")
        ax.set_title(title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.text(0.5, 0.005, "model: eq. (1), benchmarks/README.md; open markers: counts measured on that many ranks, "
             "filled: extrapolated; interconnect on paper", ha="center", fontsize=8)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path, dpi=110)


def _named_files(specs: list[str]) -> dict[str, list[dict]]:
    """NAME=F1.json,F2.json ... (or F.json, named by its stem) -> {NAME: the files' runs by rank count}."""
    out: dict[str, list[dict]] = {}
    for spec in specs:
        name, _, files = spec.rpartition("=")
        files = files.split(",")
        for f in files:
            for r in json.loads(Path(f).read_text())["runs"]:
                raw = Path(f).parent / r.get("raw", f"raw/{Path(f).stem}_p{r['ranks']}.json")
                if raw.exists():  # summarised again from the ranks' records, by this version of `summarise`
                    r = {**summarise(json.loads(raw.read_text())), "raw": r.get("raw")}
                out.setdefault(name or Path(files[0]).stem, []).append(r)
    return {k: sorted(v, key=lambda r: r["ranks"]) for k, v in out.items()}


def _fmt_counts(r: dict) -> str:
    per_step, per_build = r["per_step"], r["per_rebuild"]
    rows_bytes = sum(per_step[k]["bytes"]["max"] for k in ROWS) / 1e6
    build_msgs = sum(per_build[k]["messages"]["max"] for k in ("halo", "migrate"))
    return (f"{r['ranks']:5d} ranks: owned {r['owned']['mean']:9.0f} (max {r['owned']['max']:9.0f}), ghosts "
            f"{r['ghosts']['mean']:7.0f} (max {r['ghosts']['max']:7.0f}) = {r['ghosts']['mean'] / r['owned']['mean']:.2f} "
            f"per owned; pair entries {r['pairs']['max']:.3g}; per step {per_step['refresh']['messages']['max']:.0f} "
            f"messages, {rows_bytes:.3f} MB, {per_step['reduce']['calls']['max']:.1f} reductions; per rebuild "
            f"{build_msgs:.0f} messages, {sum(per_build[k]['bytes']['max'] for k in ('halo', 'migrate')) / 1e6:.3f} MB, "
            f"migrated {per_build['migrate']['bytes']['max'] / 1e6:.4f} MB")


def run_model(args) -> int:
    measured = _named_files(args.traffic)
    cal_sets = _named_files(args.calibration)
    res = {"latency_s": args.latency, "bandwidth_B_s": args.bandwidth, "weak_per_rank": WEAK_PER_RANK,
           "problems": {}}
    curves = {}
    for name, runs in measured.items():
        cal_runs = cal_sets.get(name) or cal_sets.get("") or next(iter(cal_sets.values()))
        cal = calibrate(cal_runs)
        multi = [r for r in runs if r["ranks"] > 1 and r["ghosts"]["mean"] > 0]
        width = int(round(statistics.fmean(
            r["per_step"]["refresh"]["bytes"]["mean"] / max(r["per_step"]["refresh"]["calls"]["mean"], 1e-9)
            / r["ghosts"]["mean"] / 8 for r in multi))) if multi else 1
        pack_s = pack_seconds_per_row(max(width, 1))
        cv = args.jitter
        if cv is None:  # the spread of the problem's own one-rank steps, measured
            one = next((r for r in runs if r["ranks"] == 1), None)
            cv = one["step_cpu_cv"] if one is not None and math.isfinite(one.get("step_cpu_cv", math.nan)) else 0.0
        strong = predict(runs, cal, pack_s, args.latency, args.bandwidth, cv=cv)
        steady = predict(runs, cal, pack_s, args.latency, args.bandwidth)
        weak = predict(runs, cal, pack_s, args.latency, args.bandwidth, WEAK_PER_RANK, cv=cv) if multi else []
        checked = check([r for r in cal_runs if r["ranks"] == 1] + [r for r in runs if r["ranks"] <= 2], cal, pack_s)
        res["problems"][name] = {"calibration": cal, "refresh_width_float64": width, "pack_s_per_ghost_row": pack_s,
                                 "step_cpu_cv": cv, "measured": runs, "strong": strong, "strong_without_jitter": steady,
                                 "weak": weak, "check": checked}
        n = max(r["particles"] for r in runs)
        curves[f"{name}, {n:,} particles, jitter {cv:.2f}"] = ("strong", strong)
        curves[f"{name}, {n:,} particles, no jitter"] = ("strong-dashed", steady)
        if weak:
            curves[f"{name}: its counts at {WEAK_PER_RANK:,} per rank, jitter {cv:.2f}"] = ("weak", weak)
        print(f"== {name}: {n} particles, reach {runs[-1]['reach_over_dx']:.2f} spacings")
        for r in runs:
            print("  " + _fmt_counts(r))
        print(f"  calibration: a = {cal['a_s_per_pair'] * 1e9:.2f} ns per pair entry, b = {cal['b_s_per_row'] * 1e9:.0f} "
              f"ns per row, c = {cal['c_s_per_step'] * 1e3:.3f} ms per step, rebuild d = "
              f"{cal['d_s_per_row_rebuild'] * 1e9:.0f} ns per row at {cal['rebuild_fraction']:.3f} rebuilds per step; "
              f"pack+unpack {pack_s * 1e9:.1f} ns per ghost row of {width} float64; jitter (std/mean of a step) {cv:.3f}")
        print("  check of the compute part (CPU s per step, slowest rank):")
        for r in checked:
            print(f"    {r['particles']:8d} particles, {r['ranks']} rank(s): measured {r['measured_cpu_s'] * 1e3:9.2f} ms, "
                  f"predicted {r['predicted_compute_s'] * 1e3:9.2f} ms ({r['ratio']:.3f})")
        for kind, pts in (("strong", strong), ("strong without jitter", steady), ("weak", weak)):
            if pts:
                print(f"  {kind}: " + ", ".join(f"{r['ranks']}: {r['efficiency']:.2f} ({r['step_s'] * 1e3:.3g} ms, "
                                               f"net {r['net_s'] / r['step_s']:.2f})" for r in pts))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "scaling_model.json").write_text(json.dumps(res, indent=2))
    plot(curves, out / "scaling_model.png")
    print(f"written: {out / 'scaling_model.json'}, {out / 'scaling_model.png'}")
    return 0


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m mpisph bench traffic|model")
    sub = ap.add_subparsers(dest="which", required=True)
    t = sub.add_parser("traffic", help="counts per rank on several rank counts")
    t.add_argument("--job", default="bouncing_aggregate")
    t.add_argument("--ranks", type=int, nargs="+", default=[1, 2, 4, 8, 16, 32, 64])
    t.add_argument("--steps", type=int, default=3)
    t.add_argument("--rebuilds", type=int, default=1)
    t.add_argument("--set", dest="sets", action="append", default=[])
    t.add_argument("--timeout", type=float, default=3600.0, help="seconds per rank count (default 3600)")
    t.add_argument("--out", default="runs/bench/traffic.json")
    m = sub.add_parser("model", help="strong and weak scaling predicted from traffic files")
    m.add_argument("--traffic", nargs="+", required=True, help="NAME=F1.json,F2.json (or F.json): one problem's "
                   "`bench traffic` files, one curve")
    m.add_argument("--calibration", nargs="+", required=True, help="NAME=F1.json,... (or F.json for every problem): "
                   "`bench traffic` files whose one-rank runs set a, b, c, d for the problem of that NAME")
    m.add_argument("--latency", type=float, default=LATENCY_S, help=f"s (default {LATENCY_S})")
    m.add_argument("--bandwidth", type=float, default=BANDWIDTH_B_S, help=f"B/s (default {BANDWIDTH_B_S:g})")
    m.add_argument("--jitter", type=float, default=None, help="std/mean of a rank's step time (default: measured in "
                   "the problem's one-rank run)")
    m.add_argument("--out", default="runs/bench/model")
    args = ap.parse_args(argv)
    for r in getattr(args, "ranks", []):
        if r < 1:
            ap.error(f"--ranks {r}: allowed integers >= 1")
    return run_traffic(args) if args.which == "traffic" else run_model(args)
