"""The 8.4 m/s fragmentation (seed 5.1.2) over a resolution ladder: the shipped `fragmentation` scene (or another
fragmentation scene) at several particles per radius, each to the same end time, with settings on top. Prints one
row per resolution (stuck and sliding fractions, the mass of the stuck particles in the first particle layer,
fragments, largest piece, power-law index, median ejection angle, the energy ledger's residual, steps and cost)
and, for the two finest, the issue's convergence checks: stuck fractions within 0.05, power-law index within
0.15, largest fragment within 25 %.

    mpirun -n 2 python jobs/studies/fragmentation_ladder.py --per-radius 7.5 10 12.5 15 --t-end 2e-3 \
        --set walls.0.slip=true --set tensorial_correction.form=consistent [--set effects.damage=true ...]

With `--seeds` and a `bodies.aggregate.phi_std` setting, every resolution runs once per random-field seed
(`bodies.aggregate.phi_seed`), and the checks use the seeds' means and standard deviations.
"""
import argparse
import statistics
import time

import mpisph

RADIUS = 0.5e-3  # m: the seed's 1 mm aggregate


def one(scene: str, per_radius: float, t_end: float, sets: list, seed, out: str) -> dict:
    """The summary figures of one run (every rank gets them)."""
    s = mpisph.Scene.load(scene).apply(list(sets))
    s.set("bodies.aggregate.spacing", RADIUS / per_radius)
    s.set("scene.t_end", t_end)
    s.set("output.every_time", 0.0)
    s.set("diagnostics.energy_ledger", True)
    if seed is not None:
        s.set("bodies.aggregate.phi_seed", seed)
    name = f"{scene}_{per_radius:g}R" + ("" if seed is None else f"_seed{seed}")
    t0, c0 = time.perf_counter(), time.process_time()
    res = mpisph.run(s, f"{out}/{name}", overwrite=True, quiet=True)
    d, led = res.summary["diagnostics"], res.summary["energy_ledger"]
    layer = first_layer(res.particles(), res.simulation.scene, RADIUS / per_radius, d["impact_velocity_m_s"])
    return {"per_radius": per_radius, "seed": seed, "particles": res.summary["particles"],
            "stuck": d["sticking_mass_fraction"], "sliding": d["sliding_mass_fraction"],
            "fragments": d["n_fragments"], "largest": d["largest_fragment_mass_fraction"],
            "k": d["power_law_exponent"], "angle": d["median_ejection_angle_deg"],
            "failed": res.summary["safeguards"].get("damage_failed"),
            "first_layer": layer, "residual": led["residual_fraction"],
            "viscous": led["dissipated_viscous_J"] / led["initial_kinetic_J"],
            "steps": res.summary["steps"], "wall": time.perf_counter() - t0, "cpu": time.process_time() - c0}


def first_layer(p, scene: dict, dx: float, v0: float):
    """The mass of the stuck particles in the first particle layer (within one spacing dx of the target plane), as
    a fraction of the projectile's mass (`scene`: the run's resolved scene, its target a wall). Per particle, not
    per piece: a particle counts when it touches the target (`fragments.Wall.touching`, within 2 h) and moves
    slower than `fragments.STUCK_SPEED` v0 along every axis. None off rank 0 (the particles are gathered there)."""
    if p is None:
        return None
    import numpy as np
    from mpisph.diagnostics import fragments
    names = [b["name"] for b in scene["bodies"]]
    wall, _ = fragments.choose_target(scene, names.index(scene["diagnostics"]["projectile"]))
    stuck = wall.touching(p["x"], p["h"]) & (np.abs(p["v"]).max(axis=1) < fragments.STUCK_SPEED * v0)
    gap = (p["x"][:, wall.axis] - wall.plane) * wall.sign
    return float(p["m"][stuck & (gap < dx)].sum() / p["m"].sum())


def _stats(rows: list, key: str) -> tuple[float, float]:
    vals = [r[key] for r in rows if r[key] is not None]
    return statistics.fmean(vals), (statistics.stdev(vals) if len(vals) > 1 else 0.0)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="fragmentation")
    ap.add_argument("--per-radius", type=float, nargs="+", default=[7.5, 10.0, 12.5, 15.0])
    ap.add_argument("--t-end", type=float, default=2.0e-3, help="s")
    ap.add_argument("--seeds", type=int, nargs="*", default=None, help="random-field seeds (phi_seed)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a scene setting on top")
    ap.add_argument("--out", default="runs/fragmentation_ladder")
    args = ap.parse_args(argv)
    w = mpisph.world()
    say = (lambda *a: print(*a, flush=True)) if (w is None or w.rank == 0) else (lambda *a: None)
    say("settings:", " ".join(args.set) or "(the scene as shipped)")
    say("per_radius seed particles stuck stuck_first_layer sliding fragments largest k angle_deg failed residual "
        "viscous steps wall_s cpu_s_rank0")
    rows = {}
    for n in args.per_radius:
        for seed in (args.seeds or [None]):
            r = one(args.scene, n, args.t_end, args.set, seed, args.out)
            rows.setdefault(n, []).append(r)
            say(f"{n:g} {'-' if seed is None else seed} {r['particles']} {r['stuck']:.4f} "
                f"{'-' if r['first_layer'] is None else format(r['first_layer'], '.4f')} {r['sliding']:.4f} "
                f"{r['fragments']} {r['largest']:.4f} {r['k']:.3f} {r['angle']:.1f} "
                f"{'-' if r['failed'] is None else r['failed']} {r['residual']:+.5f} {r['viscous']:.3f} "
                f"{r['steps']} {r['wall']:.0f} {r['cpu']:.0f}")
    if len(rows) < 2:
        return
    a, b = sorted(rows)[-2:]
    (sa, da), (sb, db) = _stats(rows[a], "stuck"), _stats(rows[b], "stuck")
    (ka, _), (kb, _) = _stats(rows[a], "k"), _stats(rows[b], "k")
    (la, _), (lb, _) = _stats(rows[a], "largest"), _stats(rows[b], "largest")
    say(f"two finest ({a:g}, {b:g} per radius):")
    say(f"  stuck {sa:.4f} / {sb:.4f}: difference {abs(sa - sb):.4f} (target <= 0.05), "
        f"seed-to-seed sd {da:.4f} / {db:.4f} (target <= 0.05); lab band 0.05-0.20")
    say(f"  power-law index {ka:.3f} / {kb:.3f}: difference {abs(ka - kb):.3f} (target <= 0.15)")
    say(f"  largest fragment {la:.4f} / {lb:.4f}: ratio {lb / la:.3f} (target 0.75-1.25)")


if __name__ == "__main__":
    main()
