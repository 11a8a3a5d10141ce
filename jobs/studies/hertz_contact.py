"""The elastic limit of the contact against Hertz (1882): a linear-elastic sphere
(E 10 MPa, nu 0.3, rho 1000 kg/m^3, R 1 cm) against its twin at 2.5 m/s relative, or against the frictionless
glass target at 1.25 m/s (the same Hertz contact by symmetry), with `contact.weld_pressure = inf` (no adhesion).
Prints the force pulse's duration (F > 2 % of its peak; F = m* d v_rel/dt from the bounce diagnostic's series)
(Hertz's own pulse measured so lasts 0.950 t_c) and its peak against Hertz's t_c = 2.87 (m*^2 / (R* E*^2 v))^(1/5)
and F_max = 4/3 E* sqrt(R*) delta_max^(3/2),
R* = R/2, m* = m/2, E* = E / (2 (1 - nu^2)) for the twins. One rank, or under mpirun (the root prints);
docs/VALIDATION.md has the table.

    python jobs/studies/hertz_contact.py --per-radius 8 [--target wall|twin] [--lattice shells] \
        [--set numerics.h_over_dx=2.0]
"""
import argparse
import math

import numpy as np

import mpisph
from mpisph.scene.reader import parse_override

E, NU, RHO, R, V = 10e6, 0.3, 1000.0, 0.01, 2.5


def hertz() -> tuple[float, float]:
    """(contact time s, peak force N) of the twins in Hertz's theory."""
    rs, es, ms = R / 2, E / (2 * (1 - NU ** 2)), 4 / 3 * math.pi * R ** 3 * RHO / 2
    dmax = hertz_indentation("twin")
    return 2.87 * (ms ** 2 / (rs * es ** 2 * V)) ** 0.2, 4 / 3 * es * math.sqrt(rs) * dmax ** 1.5


def scene(per_radius: int, target: str, lattice: str = "cubic") -> "mpisph.Scene":
    s = mpisph.Scene(f"hertz_{target}_{per_radius}", dim=3, t_end=2.2e-3)
    s.effects(solid_stress=True, contact=True, tensorial_correction=True)
    s.material("elastic", eos="linear", rho0=RHO, K0=E / (3 * (1 - 2 * NU)), mu=E / (2 * (1 + NU)))
    s.section("contact", weld_pressure=math.inf)
    dx = R / per_radius
    if target == "twin":
        for name, z, vz in (("upper", 1.1 * R, -V / 2), ("lower", -1.1 * R, V / 2)):
            s.body(name, "sphere", "elastic", radius=R, spacing=dx, center=[0, 0, z], velocity=[0, 0, vz],
                   lattice=lattice)
        return s.diagnostics("bounce", projectile="upper", target="lower")
    s.body("ball", "sphere", "elastic", radius=R, spacing=dx, center=[0, 0, 1.1 * R], velocity=[0, 0, -V / 2],
           lattice=lattice)
    s.wall(axis="z", position=0.0, side="below", adhesion=False, slip=True)
    return s.diagnostics("bounce")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-radius", type=int, default=8)
    ap.add_argument("--target", choices=("wall", "twin"), default="wall")
    ap.add_argument("--lattice", choices=("cubic", "shells"), default="cubic",
                    help="the spheres' particles: a carved cubic lattice, or concentric shells (a round surface)")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--out", default="runs/hertz")
    args = ap.parse_args(argv)
    s = scene(args.per_radius, args.target, args.lattice)
    for item in args.overrides:  # --set section.key=value, as the command line takes it
        path, value = parse_override(item)
        s.set(".".join(path), value)
    res = mpisph.run(s, f"{args.out}/{s.raw['scene']['name']}", overwrite=True, quiet=True)
    t, vn = res.series["t_s"], res.series["v_normal_m_s"]
    parts = res.particles()  # gathered on the root rank (None on the others)
    if parts is None:
        return
    m_body = parts["m"].sum() / (2 if args.target == "twin" else 1)
    force = (m_body / 2 if args.target == "twin" else m_body) * np.gradient(vn, t)
    on = t[force > 0.02 * force.max()]
    th, fh = hertz()
    d_peak, slope = indentation(t, vn, force)
    print(f"{args.target}, {args.per_radius} per radius, {args.lattice} {' '.join(args.overrides)}: "
          f"{res.summary['particles']} particles; contact {on[-1] - on[0]:.3e} s = {(on[-1] - on[0]) / th:.3f} of Hertz's {th:.3e} s; peak force "
          f"{force.max():.2f} N = {force.max() / fh:.3f} of Hertz's {fh:.2f} N; approach from the contact's start to "
          f"its peak {d_peak / hertz_indentation(args.target):.3f} of Hertz's delta_max; loading F ~ delta^{slope:.2f}")


def hertz_indentation(target: str) -> float:
    """Hertz's largest approach delta_max (m): of the twins (15 m* v^2 / (16 E* sqrt(R*)))^(2/5); against the
    wall, the symmetry plane, half of it (each twin's share)."""
    rs, es, ms = R / 2, E / (2 * (1 - NU ** 2)), 4 / 3 * math.pi * R ** 3 * RHO / 2
    twins = (15 * ms * V ** 2 / (16 * es * math.sqrt(rs))) ** 0.4
    return twins if target == "twin" else 0.5 * twins


def indentation(t, vn, force) -> tuple[float, float]:
    """(approach at the peak force in m, exponent a of F ~ delta^a over the loading from 10 % of the peak): the
    approach delta is the relative normal displacement since the contact's start delta_0, which is fitted with a:
    the kernels meet before the material surfaces do, so the geometric touch is not the start, and measured from
    where F first exceeds 2 % of its peak Hertz's own pulse would give a = 1.26. delta_0 is taken where
    log F against log(delta - delta_0) is straightest (least squares over a grid of delta_0)."""
    i_pk = int(np.argmax(force))
    delta = np.concatenate([[0.0], np.cumsum(-0.5 * (vn[1:] + vn[:-1]) * np.diff(t))])
    load = (np.arange(len(t)) <= i_pk) & (force > 0.1 * force.max())
    d_lo, d_pk = float(delta[load].min()), float(delta[i_pk])
    best = None
    for d0 in np.linspace(d_lo - 0.5 * (d_pk - d_lo), d_lo - 1e-3 * (d_pk - d_lo), 400):
        xs, ys = np.log(delta[load] - d0), np.log(force[load])
        fit = np.polyfit(xs, ys, 1, full=True)
        res = float(fit[1][0]) if len(fit[1]) else 0.0
        if best is None or res < best[0]:
            best = (res, d0, float(fit[0][0]))
    _, d0, slope = best
    return d_pk - d0, slope


if __name__ == "__main__":
    main()
