"""What sets the time step: for each step of a serial run, the limit that chose dt (`mpisph.solver.timestep`:
sound speed, acceleration, dt_max, halo skin, or an effect's limit such as the viscosity's) and the particle it
came from. Prints the share of steps per limit, how many distinct particles set dt, and what they are (body,
filling factor, speed), with the run's wall and CPU time. A measurement, never a test.

    python benchmarks/dt_limits.py default
    python benchmarks/dt_limits.py fragmentation --set bodies.aggregate.spacing=1e-4 --set scene.t_end=5e-4
"""
import argparse
import collections
import sys
import time

import numpy as np

import mpisph
from mpisph.solver import timestep


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("job")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--out", default="runs/dt_limits")
    args = ap.parse_args(argv)
    scene = mpisph.Scene.load(args.job, args.overrides).output(every_time=0.0, every_steps=0)
    log = []
    bins = []  # per step: the mean over particles of dt / (its binned dt)
    original = timestep.candidate

    def logged(p, rates, numerics, h_max, skin, moved=0.0, limits=()):
        dt, gid, k = original(p, rates, numerics, h_max, skin, moved, limits)
        names = timestep.LIMITS + tuple(name for name, _ in limits)
        n = p.n_local
        row = int(np.flatnonzero(p.gid[:n] == gid)[0]) if gid >= 0 else -1
        phi = float(p.rho[row] / rho_s[p.mat[row]]) if row >= 0 else float("nan")
        speed = float(np.linalg.norm(p.v[row])) if row >= 0 else float("nan")
        c = float(rates.c[row]) if row >= 0 else float("nan")
        log.append((dt, names[k], gid, phi, speed, c, float(p.h[row]) if row >= 0 else float("nan")))
        # power-of-two bins (GADGET, SWIFT): each particle would step with dt 2^floor(log2(dt_i / dt)), dt_i its
        # own sound-speed limit; the evaluations it needs per unit time, against all on the smallest dt
        ci = rates.c[:n]
        own = np.where(ci > 0, numerics["courant"] * p.h[:n] / np.where(ci > 0, ci, 1.0), np.inf)
        ratio = np.maximum(own / dt, 1.0)
        binned = 2.0 ** np.floor(np.log2(ratio))
        bins.append(float(np.mean(1.0 / binned)))
        return dt, gid, k

    resolved = scene.resolve()
    from mpisph.materials import RHO0, material_table
    rho_s = material_table(list(resolved["materials"].values()))[:, RHO0]
    timestep.candidate = logged
    w0, c0 = time.perf_counter(), time.process_time()
    try:
        res = mpisph.run(resolved, args.out, overwrite=True, quiet=True)
    finally:
        timestep.candidate = original
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    steps = res.summary["steps"]
    dts = np.array([r[0] for r in log])
    print(f"{args.job}: {res.summary['particles']} particles, {steps} steps to t = {res.summary['simulated_time_s']:.4g} s, "
          f"wall {wall:.1f} s, CPU {cpu:.1f} s (serial; {len(log)} dt decisions)")
    print(f"dt: min {dts.min():.3e} s, median {np.median(dts):.3e} s, max {dts.max():.3e} s")
    by = collections.Counter(r[1] for r in log)
    for name, k in by.most_common():
        sel = [r for r in log if r[1] == name]
        gids = collections.Counter(r[2] for r in sel)
        phis = np.array([r[3] for r in sel])
        print(f"  {name:<14} {k / len(log):6.1%} of the steps, {len(gids)} distinct particles (the top one "
              f"{gids.most_common(1)[0][1] / k:.0%}), phi {np.nanmin(phis):.3f}-{np.nanmax(phis):.3f}, "
              f"c {np.nanmin([r[5] for r in sel]):.3g}-{np.nanmax([r[5] for r in sel]):.3g} m/s, "
              f"|v| up to {np.nanmax([r[4] for r in sel]):.3g} m/s")
    print(f"power-of-two time-step bins by each particle's own sound-speed limit (acceleration and viscosity "
          f"limits left out): {np.mean(bins):.3f} of today's particle updates, {1 / np.mean(bins):.2f}x fewer")


if __name__ == "__main__":
    sys.exit(main())
