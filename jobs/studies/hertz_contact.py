"""The elastic limit of the contact against Hertz (1882): a linear-elastic sphere
(E 10 MPa, nu 0.3, rho 1000 kg/m^3, R 1 cm) against its twin at 2.5 m/s relative, or against the frictionless
glass target at 1.25 m/s (the same Hertz contact by symmetry), with `contact.weld_pressure = inf` (no adhesion).
Prints the force pulse's duration (F > 2 % of its peak; F = m* d v_rel/dt from the bounce diagnostic's series)
and its peak against Hertz's t_c = 2.87 (m*^2 / (R* E*^2 v))^(1/5) and F_max = 4/3 E* sqrt(R*) delta_max^(3/2),
R* = R/2, m* = m/2, E* = E / (2 (1 - nu^2)) for the twins. One rank, or under mpirun (the root prints);
docs/VALIDATION.md has the table.

    python jobs/studies/hertz_contact.py --per-radius 8 [--target wall|twin] [--set numerics.h_over_dx=2.0]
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
    dmax = (15 * ms * V ** 2 / (16 * es * math.sqrt(rs))) ** 0.4
    return 2.87 * (ms ** 2 / (rs * es ** 2 * V)) ** 0.2, 4 / 3 * es * math.sqrt(rs) * dmax ** 1.5


def scene(per_radius: int, target: str) -> "mpisph.Scene":
    s = mpisph.Scene(f"hertz_{target}_{per_radius}", dim=3, t_end=2.2e-3)
    s.effects(solid_stress=True, contact=True, tensorial_correction=True)
    s.material("elastic", eos="linear", rho0=RHO, K0=E / (3 * (1 - 2 * NU)), mu=E / (2 * (1 + NU)))
    s.section("contact", weld_pressure=math.inf)
    dx = R / per_radius
    if target == "twin":
        for name, z, vz in (("upper", 1.1 * R, -V / 2), ("lower", -1.1 * R, V / 2)):
            s.body(name, "sphere", "elastic", radius=R, spacing=dx, center=[0, 0, z], velocity=[0, 0, vz])
        return s.diagnostics("bounce", projectile="upper", target="lower")
    s.body("ball", "sphere", "elastic", radius=R, spacing=dx, center=[0, 0, 1.1 * R], velocity=[0, 0, -V / 2])
    s.wall(axis="z", position=0.0, side="below", adhesion=False, slip=True)
    return s.diagnostics("bounce")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-radius", type=int, default=8)
    ap.add_argument("--target", choices=("wall", "twin"), default="wall")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--out", default="runs/hertz")
    args = ap.parse_args(argv)
    s = scene(args.per_radius, args.target)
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
    print(f"{args.target}, {args.per_radius} per radius {' '.join(args.overrides)}: {res.summary['particles']} "
          f"particles; contact {on[-1] - on[0]:.3e} s = {(on[-1] - on[0]) / th:.3f} of Hertz's {th:.3e} s; peak force "
          f"{force.max():.2f} N = {force.max() / fh:.3f} of Hertz's {fh:.2f} N")


if __name__ == "__main__":
    main()
