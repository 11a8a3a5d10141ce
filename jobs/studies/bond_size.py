"""Size and the interface bond: two equal 1 mm-scene aggregates (phi 0.15, the parameter set) head-on at one
relative speed, scaled in radius at a fixed number of particles per radius, with the interface bond of work of
separation W (docs/PHYSICS.md: the interface bond; or with `--adhesion potential` the surface attraction) or without adhesion (W = 0: weld_pressure = inf, no bond).
Prints, per radius, e (or "stuck"), the peak rebound velocity and the cost. Without a length in the material e
would be the same at every radius (docs/VALIDATION.md, "The interface bond").

    mpirun -n 2 python jobs/studies/bond_size.py --speed 0.02 --work 5e-5 --radius 0.125e-3 0.5e-3 2e-3
"""
import argparse
import math
import time

import mpisph
from mpisph import stop

K0, PHI, RHO_S, MU_RATIO = 1.0e4, 0.15, 2000.0, 0.5  # the parameter set's dust (docs/VALIDATION.md)


def hertz_time(radius: float, speed: float) -> float:
    """Hertz's contact time (s) of the two spheres at the dust's initial elastic moduli: a time scale only."""
    k, mu = K0, MU_RATIO * K0
    e = 9 * k * mu / (3 * k + mu)
    nu = (3 * k - 2 * mu) / (2 * (3 * k + mu))
    es, rs = e / (2 * (1 - nu ** 2)), radius / 2
    ms = 4 / 3 * math.pi * radius ** 3 * PHI * RHO_S / 2
    return 2.87 * (ms ** 2 / (rs * es ** 2 * speed)) ** 0.2


def scene(radius: float, speed: float, per_radius: int, work: float, hold_factor: float,
          adhesion: str = "bond") -> "mpisph.Scene":
    dx = radius / per_radius
    s = mpisph.Scene.load("two_aggregates")
    gap = 0.5 * dx  # surfaces about one spacing apart: the contact starts at once
    t_max = 0.5 * gap / speed + hold_factor * hertz_time(radius, speed)
    s.set("scene.name", f"bond_size_{radius * 1e3:g}mm_{speed:g}ms_{per_radius}")
    s.set("scene.t_end", t_max)
    s.set("output.every_time", 0.0)
    s.set("contact.weld_pressure", math.inf)
    for name, sign in (("upper", 1.0), ("lower", -1.0)):
        s.set(f"bodies.{name}.radius", radius)
        s.set(f"bodies.{name}.spacing", dx)
        s.set(f"bodies.{name}.center", [0.0, 0.0, sign * (radius + gap)])
        s.set(f"bodies.{name}.velocity", [0.0, 0.0, -sign * 0.5 * speed])
    if work > 0.0 and adhesion == "bond":
        s.set("effects.damage", True)
        s.set("materials.dust.fracture_energy", 0.03)
        s.set("materials.dust.work_of_separation", work)
    elif work > 0.0:
        s.set("contact.adhesion", "potential")
        s.set("materials.dust.work_of_separation", work)
    return s


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--radius", type=float, nargs="+", default=[0.125e-3, 0.5e-3, 2e-3], help="m")
    ap.add_argument("--speed", type=float, default=0.02, help="relative speed, m/s")
    ap.add_argument("--per-radius", type=int, default=6)
    ap.add_argument("--work", type=float, default=5e-5, help="W, J/m^2 (0: no adhesion)")
    ap.add_argument("--hold", type=float, default=12.0, help="t_end in Hertz contact times")
    ap.add_argument("--adhesion", choices=("bond", "potential"), default="bond",
                    help="the interface bond (with damage) or the surface attraction (docs/PHYSICS.md)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a scene setting on top (e.g. effects.tensorial_correction=false)")
    ap.add_argument("--out", default="runs/bond_size")
    args = ap.parse_args(argv)
    w = mpisph.world()
    root = w is None or w.rank == 0
    if root:
        print(f"adhesion {args.adhesion}")
        print("radius_mm speed_m_s per_radius W_J_m2 e status max_rebound_m_s steps wall_s cpu_s_rank0")
    for radius in args.radius:
        s = scene(radius, args.speed, args.per_radius, args.work, args.hold, args.adhesion).apply(args.set)
        t0, c0 = time.perf_counter(), time.process_time()
        res = mpisph.run(s, f"{args.out}/{s.raw['scene']['name']}", stop=stop.separated(hold=0.3), overwrite=True,
                         quiet=True)
        d = res.summary["diagnostics"]
        if root:
            e = d["coefficient_of_restitution"]
            print(f"{radius * 1e3:g} {args.speed:g} {args.per_radius} {args.work:g} "
                  f"{'-' if e is None else f'{e:.4f}'} {d['restitution_status']} {d['max_rebound_velocity_m_s']:.4g} "
                  f"{res.summary['steps']} {time.perf_counter() - t0:.1f} {time.process_time() - c0:.1f}", flush=True)
            led = res.summary.get("energy_ledger")  # with --set diagnostics.energy_ledger=true
            if led is not None:
                parts = ", ".join(f"{k[:-2]} {v:+.4f}" for k, v in led["residual_parts_fraction"].items())
                print(f"  energy ledger (of the initial kinetic energy): residual {led['residual_fraction']:+.4f} "
                      f"({parts}); kinetic {led['kinetic_J'] / led['initial_kinetic_J']:.4f}, dissipated: compaction "
                      f"{led['dissipated_compaction_J'] / led['initial_kinetic_J']:.4f}, shear flow "
                      f"{led['dissipated_shear_flow_J'] / led['initial_kinetic_J']:.4f}, viscous "
                      f"{led['dissipated_viscous_J'] / led['initial_kinetic_J']:.4f}", flush=True)


if __name__ == "__main__":
    main()
