"""The sticking speed against size: two equal aggregates (jobs/studies/bond_size.py's scene: the 1 mm scene's dust,
phi 0.15, head-on, the same particles per radius at every radius) with the surface attraction of work of separation
W (docs/PHYSICS.md: the surface attraction). Per radius the speed below which the two stick is bracketed by
bisection in log speed. A run has bounced once the bodies separate (no interface pair left); it has stuck once
the attraction turns the rebound back (the relative velocity, positive after the rebound, falls to zero again in
contact), or if it is still in contact at the end: 12 Hertz times plus the time to cross three kernel supports
(3 x 2h) at the impact speed, which the pull of a bounce that escapes needs at low speed. Prints each run and,
per radius, the bracket [stuck below, bounced above].

    mpirun -n 2 python jobs/studies/sticking_speed.py --work 5e-5 --radius 0.125e-3 0.5e-3 2e-3 8e-3 \
        [--per-radius 10] [--steps 4] [--set effects.tensorial_correction=false]

The first bracket is [v_ref / 4, v_ref] scaled as 1/R from --v-ref at 0.125 mm (the scaling docs/PHYSICS.md
derives for a plastic contact); it is widened until it brackets.
"""
import argparse
import math
import time

import mpisph
from mpisph import stop

import bond_size


def collide(radius: float, speed: float, per_radius: int, work: float, out: str,
            sets=()) -> tuple[bool, dict, float, float]:
    """(stuck, diagnostics, wall s, CPU s) of one collision; `sets`: KEY=VALUE scene settings on top."""
    s = bond_size.scene(radius, speed, per_radius, work, 12.0, "potential").apply(list(sets))
    reach = 2.0 * s.raw["numerics"]["h_over_dx"] * radius / per_radius  # 2h (m)
    s.set("scene.t_end", s.raw["scene"]["t_end"] + 3.0 * reach / speed)
    t0, c0 = time.perf_counter(), time.process_time()
    res = mpisph.run(s, f"{out}/{s.raw['scene']['name']}", stop=stop.separated(hold=0.3) | stop.recaptured(),
                     overwrite=True, quiet=True)
    d = res.summary["diagnostics"]
    return d["restitution_status"] != "separated", d, time.perf_counter() - t0, time.process_time() - c0


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--radius", type=float, nargs="+", default=[0.125e-3, 0.5e-3, 2e-3, 8e-3], help="m")
    ap.add_argument("--per-radius", type=int, default=6)
    ap.add_argument("--work", type=float, default=5e-5, help="W, J/m^2")
    ap.add_argument("--v-ref", type=float, default=0.02, help="upper end of the first bracket at 0.125 mm, m/s")
    ap.add_argument("--steps", type=int, default=4, help="bisections per radius")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a scene setting on top (e.g. effects.tensorial_correction=false)")
    ap.add_argument("--out", default="runs/sticking_speed")
    args = ap.parse_args(argv)
    w = mpisph.world()
    root = w is None or w.rank == 0
    say = (lambda *a: print(*a, flush=True)) if root else (lambda *a: None)
    say("radius_mm per_radius W_J_m2 speed_m_s outcome e max_rebound_m_s wall_s cpu_s_rank0")
    result = []
    for radius in args.radius:
        hi = args.v_ref * 0.125e-3 / radius
        lo = hi / 4.0
        seen = {}

        def outcome(v):
            if v not in seen:
                stuck, d, wall, cpu = collide(radius, v, args.per_radius, args.work, args.out, args.set)
                e = d["coefficient_of_restitution"]
                say(f"{radius * 1e3:g} {args.per_radius} {args.work:g} {v:.4g} {'stuck' if stuck else 'bounced'} "
                    f"{'-' if e is None else f'{e:.4f}'} {d['max_rebound_velocity_m_s']:.4g} {wall:.1f} {cpu:.1f}")
                seen[v] = stuck
            return seen[v]

        for _ in range(6):  # widen until [lo, hi] brackets: lo sticks, hi bounces
            if not outcome(hi):
                break
            lo, hi = hi, hi * 4.0
        for _ in range(6):
            if outcome(lo):
                break
            lo, hi = lo / 4.0, lo
        for _ in range(args.steps):
            mid = math.sqrt(lo * hi)
            if outcome(mid):
                lo = mid
            else:
                hi = mid
        result.append((radius, lo, hi))
    say("radius_mm per_radius W_J_m2 stuck_at_m_s bounced_at_m_s")
    for radius, lo, hi in result:
        say(f"{radius * 1e3:g} {args.per_radius} {args.work:g} {lo:.4g} {hi:.4g}")


if __name__ == "__main__":
    main()
