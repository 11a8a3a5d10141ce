"""`python -m mpisph map JOB --vary KEY=... [--vary KEY=...]`: the collision-outcome map.

Runs the scene over the grid of one or two scene keys; each case runs until its outcome is decided
(`mpisph.diagnostics.outcome`: the same decided class, stuck fraction and restitution at `--persist` consecutive
checks, one check every `--check` crossing times tau = 2 R / v0), capped at `--cap` crossing times (or `--t-max`
seconds, or `--max-steps`); a case that reaches the cap undecided is recorded as `undecided` with the class it
leans to (`provisional`: the class of its last check). The job's own scene.t_end is not used.

Values: `KEY=v1,v2,...` (as `study`), `KEY=log:LO:HI:N` (N values, log-spaced) or `KEY=lin:LO:HI:N`. Besides any
scene key (`materials.dust.phi0`, `bodies.aggregate.spacing`, ...) the derived keys `DERIVED` are understood
(`expand`; with `--set` they apply to every case): against a wall `impact_speed` (m/s, along the projectile's
velocity in the job), `projectile_radius` (m, the sphere's radius with its centre moved so that the gap to the
wall stays the job's) and `phi` / `projectile_phi`; against a body target the two-body geometry (`_two_bodies`):
`size_ratio` or `target_radius` (`flat`: the flat target), `impact_parameter` b / (R1 + R2), `relative_speed`
(the target at rest), `projectile_radius`, `target_truncation` (the target built only within that many projectile
radii of the first contact, its cut held fixed; `none`: whole) with `target_sponge` (a damping layer of that many
projectile radii inside the cut), and the filling factors `phi` (both bodies),
`projectile_phi`, `target_phi`, each checked against its material's compressive strength curve (`_phi_settings`).

Under `mpirun -n N` the cases run side by side on split communicators (as `study`): min(N, cases left) groups.
Every finished case writes `OUT/case_NNN/outcome.json` (atomically); a map started again on the same OUT keeps
the finished cases and runs only the others. At the end: `OUT/map.csv`, `OUT/map.json` (with the seed's and the
lab's statements compared with the map, where the axes are impact speed and filling factor) and `OUT/map.png`.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from ..scene import shapes
from ..errors import ConfigError
from ..solver.stop import Stop
from .study import cases, parse_vary

#: the map's derived keys (expanded into scene keys by `expand`): the projectile's, and the two-body geometry's
DERIVED = ("impact_speed", "relative_speed", "projectile_radius", "target_radius", "size_ratio",
           "impact_parameter", "phi", "projectile_phi", "target_phi", "target_truncation", "target_sponge")
TWO_BODY_KEYS = ("relative_speed", "target_radius", "size_ratio", "impact_parameter", "target_phi",
                 "target_truncation", "target_sponge")
#: `target_truncation=none`: the whole target
NO_TRUNCATION = "none"
PHI_KEYS = ("phi", "projectile_phi", "target_phi")
#: the flat target (`target_radius=flat` or `size_ratio=flat`): a box of the target's dust, FLAT_WIDTH projectile
#: diameters wide across the velocity and FLAT_DEPTH deep along it (the issue's 4 x 4 x 2 mm for the 1 mm aggregate)
FLAT = "flat"
FLAT_WIDTH = 4.0
FLAT_DEPTH = 2.0
CSV_COLUMNS = ("case", "outcome", "provisional", "outcome_type", "restitution", "normal_restitution",
               "stuck_mass_fraction", "transferred_mass_fraction", "eroded_mass_fraction", "sliding_mass_fraction",
               "unsettled_mass_fraction", "n_fragments", "largest_fragment_mass_fraction",
               "largest_receding_mass_fraction", "decided", "time_s", "cap_s", "crossing_time_s", "steps",
               "particles", "ranks", "cpu_time_s", "wall_time_s", "first_step_s", "failed")

# The seed's and the lab's statements (Guettler et al. 2009): where they sit in (impact speed, filling factor) and
# what they say. "projectile": the dust aggregate of the map, or another projectile (then only placed, not compared).
STATEMENTS = (
    {"label": "seed 5.1.1 + lab: bounces, e ~ 0.2", "speed": (0.2, 0.2), "phi": (0.15, 0.15),
     "outcome": ("bouncing", "mass_transfer"), "restitution": (0.15, 0.25), "projectile": "aggregate, 1 mm"},
    {"label": "lab (seed 5.1.2): fragments, ~10 % sticks", "speed": (1.0, math.inf), "phi": (0.35, 0.35),
     "outcome": ("fragmentation",), "stuck": (0.02, 0.3), "projectile": "aggregate, 1 mm, glass plate"},
    {"label": "glass bead intrudes (seed 4, lab)", "speed": (0.1, 1.0), "phi": (0.15, 0.15),
     "outcome": ("sticking",), "projectile": "glass bead, 1 mm, into a dust target"},
)


def parse_grid(items: list[str]) -> list[tuple[str, list[str]]]:
    """--vary items -> [(key, [values as text])]; ranges `log:LO:HI:N` and `lin:LO:HI:N` expanded."""
    out = []
    for it in items:
        if "=" not in it:
            raise ConfigError(f"--vary {it!r}: expected KEY=v1,v2,... or KEY=log:LO:HI:N or KEY=lin:LO:HI:N")
        key, vals = (s.strip() for s in it.split("=", 1))
        if "," in key:
            raise ConfigError(f"--vary {it!r}: the map varies one key per --vary (keys varied together: `study`)")
        if vals.startswith(("log:", "lin:")):
            parts = vals.split(":")
            try:
                lo, hi, n = float(parts[1]), float(parts[2]), int(parts[3])
                if len(parts) != 4:
                    raise ValueError
            except (ValueError, IndexError):
                raise ConfigError(f"--vary {key}={vals}: a range is {parts[0]}:LO:HI:N "
                                  f"(numbers, N an integer)") from None
            if n < 1 or (n > 1 and not hi > lo) or (parts[0] == "log" and not lo > 0):
                raise ConfigError(f"--vary {key}={vals}: allowed N >= 1, HI > LO"
                                  + (", LO > 0" if parts[0] == "log" else ""))
            grid = np.geomspace(lo, hi, n) if parts[0] == "log" else np.linspace(lo, hi, n)
            out.append((key, [f"{v:.6g}" for v in grid]))
        else:
            out.extend(parse_vary([f"{key}={vals}"]))
    if not 1 <= len(out) <= 2:
        raise ConfigError(f"--vary given {len(out)} times: a map takes one or two keys")
    if len(out) == 2 and out[0][0] == out[1][0]:
        raise ConfigError(f"--vary {out[0][0]}: the same key twice")
    for key, values in out:
        if key in DERIVED:
            for v in values:
                check_value(key, v, "--vary ")
    return out


def projectile_index(raw_scene: dict) -> int:
    names = [b["name"] for b in raw_scene["bodies"]]
    proj = raw_scene["diagnostics"].get("projectile") or ""
    return names.index(proj) if proj in names else 0


def check_value(key: str, val: str, where: str = "") -> float | str:
    """A derived key's value, checked: a number > 0 (`flat` too for the target's size; 0 <= b < 1 for the
    impact parameter; 0 < phi < 1 for a filling factor, the material's curve checked in `expand`); one line
    naming key, value and what is allowed otherwise."""
    if key in ("target_radius", "size_ratio") and val.strip() == FLAT:
        return FLAT
    if key == "target_truncation" and val.strip() == NO_TRUNCATION:
        return NO_TRUNCATION
    try:
        x = float(val)
    except ValueError:
        x = math.nan
    if key == "impact_parameter":
        if not 0.0 <= x < 1.0:
            raise ConfigError(f"{where}{key}={val}: allowed 0 <= b / (R1 + R2) < 1 (0: head-on)")
    elif key in PHI_KEYS:
        if not 0.0 < x < 1.0:
            raise ConfigError(f"{where}{key}={val}: a filling factor, allowed 0 < phi < 1 (and on the material's "
                              f"compressive strength curve)")
    elif not (x > 0 and math.isfinite(x)):
        allowed = (" or flat (the flat target)" if key in ("target_radius", "size_ratio") else
                   f" or {NO_TRUNCATION} (the whole target)" if key == "target_truncation" else "")
        raise ConfigError(f"{where}{key}={val}: {key} must be a number > 0{allowed}")
    return x


def _vec(v) -> str:
    return "[" + ",".join(f"{c:.12g}" for c in v) + "]"


def expand(base: dict, settings: list[str]) -> list[str]:
    """A case's settings as --set overrides: the derived keys (`DERIVED`) become scene keys, computed together
    from the resolved job `base`; other keys pass as they are. Against a wall: `impact_speed` (along the job's
    velocity) and `projectile_radius` (the gap to the wall kept). Against a body target: `_two_bodies`."""
    derived, out = {}, []
    for kv in settings:
        key, val = kv.split("=", 1)
        if key in DERIVED:
            if key in derived:
                raise ConfigError(f"{key}: given twice ({derived[key]!r} and {val!r}); allowed once per case")
            derived[key] = check_value(key, val)
        else:
            out.append(kv)
    if not derived:
        return out
    pi = projectile_index(base)
    b = base["bodies"][pi]
    name = b["name"]
    from ..diagnostics.fragments import choose_target
    wall, ti = choose_target(base, pi)
    body_keys = [k for k in derived if k in TWO_BODY_KEYS]
    if wall is not None and body_keys:
        raise ConfigError(f"{body_keys[0]}={derived[body_keys[0]]}: needs a body target (the scene's target is "
                          f"its first wall); allowed against a wall: impact_speed, projectile_radius, phi, "
                          f"projectile_phi")
    phis = _phi_settings(base, derived, pi, ti)
    if wall is None:
        geometry = [k for k in derived if k not in PHI_KEYS]
        return out + (_two_bodies(base, derived, pi, ti) if geometry else []) + phis
    for key in ("impact_speed", "projectile_radius"):
        if key not in derived:
            continue
        val = derived[key]
        if key == "impact_speed":
            v = np.asarray(b["velocity"], dtype=float)
            if not np.linalg.norm(v) > 0:
                raise ConfigError(f"--vary impact_speed: bodies.{name}.velocity is zero in the job (no direction)")
            vel = v / np.linalg.norm(v) * float(val)
            out.append(f"bodies.{name}.velocity=[{','.join(f'{c:.9g}' for c in vel)}]")
        else:
            if shapes.of(b).kind != "ball" or not base["walls"]:
                raise ConfigError(f"--vary projectile_radius: needs a sphere or circle projectile and a wall "
                                  f"(bodies.{name}.shape = {b['shape']!r}, {len(base['walls'])} walls)")
            w = base["walls"][0]
            a, s = "xyz".index(w["axis"]), 1.0 if w["side"] == "below" else -1.0
            gap = shapes.plane_gap(b, a, w["position"], w["side"])
            c = list(b["center"])
            c[a] = w["position"] + s * (gap + float(val))
            out += [f"bodies.{name}.radius={float(val):.9g}",
                    f"bodies.{name}.center=[{','.join(f'{x:.9g}' for x in c)}]"]
    return out + phis


def _phi_settings(base: dict, d: dict, pi: int, ti) -> list[str]:
    """`phi` (both bodies), `projectile_phi`, `target_phi` as the bodies' materials' phi0, each checked against
    its material's compressive strength curve: allowed phi1 <= phi < phi2 (Sigma is flat below phi1, the
    particles' phi is clipped there; from phi2 on Sigma = inf and the dust cannot compact)."""
    want = {}
    if "phi" in d and ("projectile_phi" in d or "target_phi" in d):
        raise ConfigError(f"phi={d['phi']}: sets both bodies; allowed either phi or projectile_phi / target_phi")
    for key, idx in (("projectile_phi", pi), ("target_phi", ti)):
        val = d.get(key, d.get("phi"))
        if val is None or idx is None:
            continue
        body = base["bodies"][idx]
        mat_name = body["material"]
        mat = base["materials"][mat_name]
        k = key if key in d else "phi"
        if mat["eos"] != "sirono":
            raise ConfigError(f"{k}={val}: bodies.{body['name']} is of materials.{mat_name} (eos {mat['eos']!r}); "
                              f"allowed only for a porous (sirono) material")
        if not mat["phi1"] <= val < mat["phi2"]:
            raise ConfigError(f"{k}={val}: outside the compressive strength curve of materials.{mat_name} "
                              f"({mat['sigma_curve']}); allowed {mat['phi1']:g} <= phi < {mat['phi2']:g} (Sigma "
                              f"flat below phi1, infinite from phi2 on: no compaction)")
        if mat_name in want and want[mat_name][0] != val:
            raise ConfigError(f"{key}={val}: the projectile and the target share materials.{mat_name} (phi0 = "
                              f"{want[mat_name][0]}); allowed the same value, or give each body its own material")
        want[mat_name] = (val, k)
    return [f"materials.{m}.phi0={v:.12g}" for m, (v, _) in want.items()]


def _two_bodies(base: dict, d: dict, pi: int, ti: int) -> list[str]:
    """The projectile (body `pi`) and the target (body `ti`) for the derived keys `d`: the target at rest where the
    job has its centre; the projectile of radius R1 (`projectile_radius`, else the job's) moving at the relative
    speed (`relative_speed` or `impact_speed`, else the job's |v_p - v_t|) along the job's relative velocity
    (unit vector u); the target a sphere of radius R2 (`target_radius`, or `size_ratio` R2 / R1, else the job's),
    or the flat target. The projectile's centre is put so that it travels the job's surface gap g before it
    touches: head-on at distance R1 + R2 + g from the target's centre along -u; with b = `impact_parameter`
    (R1 + R2) offset along the unit vector e normal to u (the axis least aligned with u, made normal to it):
    c_p = c_t - u (sqrt((R1 + R2)^2 - b^2) + g) + e b. The flat target (a box FLAT_WIDTH x FLAT_WIDTH x
    FLAT_DEPTH projectile diameters, its face normal to u) is the limit R2 -> inf at fixed b / (R1 + R2) =
    sin(theta): the contact normal is the face's, so the velocity turns instead, v_p = v (cos(theta) u +
    sin(theta) e), with c_p = c_t - u (D / 2 + g + R1), D the box's material depth.

    `target_truncation` k (or `none`): the target is built only within L = k R1 of the point the projectile first
    touches (c_t + R2 (c_p + u g - c_t) / (R1 + R2) on a sphere, the face's point c_t - u D / 2 on the flat
    target), its particles within one kernel support (2 h) of the cut held fixed: they stand for the rest of the
    target (`bodies.<target>.keep_radius`, `keep_center`, `keep_rim`). `target_sponge` w (in R1) lines the rim
    with a layer of that width that damps the motion (`keep_sponge`)."""
    p, t = base["bodies"][pi], base["bodies"][ti]
    pn, tn = p["name"], t["name"]
    if shapes.of(p).kind != "ball":
        raise ConfigError(f"bodies.{pn}.shape = {p['shape']!r}: the two-body keys need a sphere or circle "
                          f"projectile")
    if "target_radius" in d and "size_ratio" in d:
        raise ConfigError(f"target_radius={d['target_radius']} with size_ratio={d['size_ratio']}: allowed one of "
                          f"the two (both set the target's radius)")
    if "relative_speed" in d and "impact_speed" in d:
        raise ConfigError(f"relative_speed={d['relative_speed']} with impact_speed={d['impact_speed']}: allowed "
                          f"one of the two (against a body target both are the speed in its rest frame)")
    vrel = np.asarray(p["velocity"], dtype=float) - np.asarray(t["velocity"], dtype=float)
    if not np.linalg.norm(vrel) > 0:
        raise ConfigError(f"bodies.{pn}.velocity = bodies.{tn}.velocity in the job: the bodies do not approach "
                          f"(no direction for the two-body keys)")
    u = vrel / np.linalg.norm(vrel)
    dim = len(u)
    speed = float(d.get("relative_speed", d.get("impact_speed", np.linalg.norm(vrel))))
    r1 = float(d.get("projectile_radius", p["radius"]))
    if "size_ratio" in d:
        r2 = d["size_ratio"] if d["size_ratio"] == FLAT else d["size_ratio"] * r1
    elif "target_radius" in d:
        r2 = d["target_radius"]
    elif shapes.of(t).kind == "ball":
        r2 = float(t["radius"])
    else:
        r2 = FLAT
    beta = float(d.get("impact_parameter", 0.0))
    axis = int(np.argmin(np.abs(u)))
    e = np.eye(dim)[axis] - u[axis] * u
    e /= np.linalg.norm(e)
    g = shapes.body_gap(p, t)
    if not g >= 0:
        raise ConfigError(f"bodies.{pn} and bodies.{tn} overlap in the job (gap {g:.3g} m): the two-body keys keep "
                          f"the job's gap, allowed >= 0")
    ct = np.asarray(t["center"], dtype=float)
    out = [f"bodies.{pn}.radius={r1:.12g}", f"bodies.{tn}.velocity={_vec(np.zeros(dim))}"]
    if r2 == FLAT:
        a = int(np.argmax(np.abs(u)))
        if abs(abs(u[a]) - 1.0) > 1e-12:
            raise ConfigError(f"bodies.{pn}.velocity - bodies.{tn}.velocity = {list(vrel)}: a flat target needs "
                              f"the relative velocity along an axis (its face is normal to it)")
        size = np.full(dim, FLAT_WIDTH * 2 * r1)
        size[a] = FLAT_DEPTH * 2 * r1
        box = {**t, "shape": "box" if dim == 3 else "rectangle", "size": [float(c) for c in size]}
        half = shapes.of(box).material_half(box)[a]
        cp = ct - u * (half + g + r1)
        vp = speed * (math.sqrt(1.0 - beta * beta) * u + beta * e)
        out += [f"bodies.{tn}.shape={box['shape']}", f"bodies.{tn}.size={_vec(size)}"]
        touch = ct - u * half
    else:
        b = beta * (r1 + r2)
        cp = ct - u * (math.sqrt((r1 + r2) ** 2 - b * b) + g) + e * b
        vp = speed * u
        out += [f"bodies.{tn}.shape={p['shape']}", f"bodies.{tn}.radius={float(r2):.12g}"]
        touch = ct + r2 * (cp + u * g - ct) / (r1 + r2)
    k = d.get("target_truncation", NO_TRUNCATION)
    sponge = float(d.get("target_sponge", 0.0)) * r1
    if k == NO_TRUNCATION and sponge > 0:
        raise ConfigError(f"target_sponge={d['target_sponge']}: needs target_truncation (the sponge lines the cut)")
    if k != NO_TRUNCATION:
        rim = 2.0 * base["numerics"]["h_over_dx"] * float(t["spacing"])
        if not k * r1 > rim + sponge:
            raise ConfigError(f"target_truncation={k}: keeps {k * r1:.3g} m of the target, not more than the held "
                              f"rim of one kernel support and the sponge ({rim + sponge:.3g} m); allowed k > "
                              f"{(rim + sponge) / r1:.3g}")
        out += [f"bodies.{tn}.keep_radius={k * r1:.12g}", f"bodies.{tn}.keep_center={_vec(touch)}",
                f"bodies.{tn}.keep_rim={rim:.12g}", f"bodies.{tn}.keep_sponge={sponge:.12g}"]
    return out + [f"bodies.{pn}.center={_vec(cp)}", f"bodies.{pn}.velocity={_vec(vp)}"]


def crossing_time(scene: dict) -> float:
    """tau = 2 R / v0 of the projectile (R: radius, or half the largest edge of a box), s."""
    b = scene["bodies"][projectile_index(scene)]
    r = shapes.half_width(b)
    v = float(np.linalg.norm(b["velocity"]))
    if not v > 0:
        raise ConfigError(f"map: bodies.{b['name']}.velocity = {b['velocity']}: the projectile must move")
    return 2.0 * r / v


class OutcomeDecided(Stop):
    """The map's stop rule: every `check` crossing times the outcome is classified (`Monitor.check`, collective)
    and the run stops once `StopRule` says it is decided. Every `log_every` wall seconds (at a check) the case's
    root prints where it is. Collective: every rank checks at the same simulated times."""

    collective = True
    name = "outcome decided"

    def __init__(self, monitor, rule, interval: float, t_cap: float, label: str = "", log_every: float = 60.0):
        self.monitor, self.rule, self.interval, self.t_cap = monitor, rule, interval, t_cap
        self.label, self.log_every = label, log_every
        self.next_check = interval
        self.last = None  # the last check's outcome
        self.wall0 = self.last_log = time.perf_counter()

    def __call__(self, sim) -> bool:
        if sim.t < self.next_check:
            return False
        self.next_check += self.interval
        self.last = self.monitor.check(sim)
        if self.rule.update(self.last):
            return True
        if time.perf_counter() - self.last_log > self.log_every and sim.domain.is_root:
            self.last_log = time.perf_counter()
            print(f"map: case {self.label}: t = {sim.t:.3g} s ({sim.t / self.t_cap:.0%} of the cap), step {sim.step}, "
                  f"{self.last['outcome']} (leans {self.last['provisional']}), {self.last_log - self.wall0:.0f} s",
                  flush=True)
        return False


def run_case(scene: dict, comm=None, check: float = 0.025, cap: float = 12.0, t_max: float | None = None,
             max_steps: int | None = None, persist: int = 3, target: str | None = None, label: str = "",
             log_every: float = 60.0) -> dict:
    """Run one case until its outcome is decided (`OutcomeDecided`) or the cap; returns the last outcome with the
    cost (collective)."""
    from ..diagnostics.outcome import Monitor, StopRule
    from .run import make_domain
    from ..solver.simulation import NonFiniteError, Simulation
    from ..solver.timestep import StepCollapse
    tau = crossing_time(scene)
    t_cap = cap * tau if t_max is None else min(t_max, cap * tau)
    max_steps = scene["scene"]["max_steps"] if max_steps is None else max_steps
    wall0, cpu0 = time.perf_counter(), time.process_time()
    domain = make_domain(scene, comm)
    sim = Simulation(scene, domain)
    mon = Monitor(sim, target)
    decide = OutcomeDecided(mon, StopRule(persist), check * tau, t_cap, label, log_every)
    first = {}
    failed, decided = "", False

    def first_step(s):
        first.setdefault("s", time.perf_counter() - wall0)

    try:
        decided = sim.run(t_end=t_cap, max_steps=max_steps, callback=first_step, stop=decide) == decide.name
    except (NonFiniteError, StepCollapse) as e:  # every rank together
        failed = str(e).splitlines()[0]
    res = decide.last if decided and decide.last is not None else mon.check(sim)
    if not decided:  # the cap came first: what the last check found is only what the case leans to
        res = {**res, "outcome": "undecided",
               "provisional": res["outcome"] if res["outcome"] != "undecided" else res["provisional"]}
    cpu = time.process_time() - cpu0
    return {**res, "decided": decided, "time_s": sim.t, "cap_s": t_cap, "crossing_time_s": tau, "steps": sim.step,
            "particles": int(domain.sum(float(sim.p.n_local))), "ranks": domain.size,
            "cpu_time_s": domain.sum(cpu), "wall_time_s": time.perf_counter() - wall0,
            "first_step_s": first.get("s", 0.0), "failed": failed}


def _work(scene: dict) -> float:
    """A case's expected cost, for the ETA: particles^(4/3) (the steps grow as the spacing shrinks). Not the
    crossing time: measured, a slow case is decided within a few contact times, a fast one takes smaller steps."""
    n = sum(shapes.count(b, scene["scene"]["dim"]) for b in scene["bodies"])
    return float(n) ** (4.0 / 3.0)


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def _done(out: Path, k: int, identity: dict) -> dict | None:
    """The finished case k in `out`, or None; a case of another map (job, --set, values or stop options) is an
    error rather than a result to keep."""
    f = out / f"case_{k:03d}" / "outcome.json"
    if not f.is_file():
        return None
    rec = json.loads(f.read_text())
    theirs = rec.get("identity", {"settings": rec.get("settings")})
    if theirs != identity:
        diff = ", ".join(f"{key} {theirs.get(key)!r} (this map: {identity[key]!r})" for key in identity
                         if theirs.get(key) != identity[key])
        raise ConfigError(f"map: {f} holds another case: {diff}; use another --out")
    return rec


def main(argv: list[str], comm=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mpisph map")
    ap.add_argument("job")
    ap.add_argument("--vary", action="append", default=[], required=True,
                    metavar="KEY=V1,V2,...|KEY=log:LO:HI:N|KEY=lin:LO:HI:N",
                    help="a scene key (or a derived key: " + ", ".join(DERIVED) + ") and its values; one or two --vary")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--out", default=None)
    ap.add_argument("--check", type=float, default=0.025, help="check interval, in crossing times 2R/v0")
    ap.add_argument("--persist", type=int, default=3, help="consecutive checks that must agree")
    ap.add_argument("--cap", type=float, default=12.0, help="cap, in crossing times 2R/v0")
    ap.add_argument("--t-max", type=float, default=None, help="cap in simulated seconds (the smaller cap wins)")
    ap.add_argument("--max-steps", type=int, default=None, help="cap in steps per case")
    ap.add_argument("--target", default=None, help="target body (default: the first wall, else the other body)")
    args = ap.parse_args(argv)
    for name, val, ok in (("--check", args.check, args.check > 0), ("--cap", args.cap, args.cap > 0),
                          ("--persist", args.persist, args.persist >= 1),
                          ("--t-max", args.t_max, args.t_max is None or args.t_max > 0),
                          ("--max-steps", args.max_steps, args.max_steps is None or args.max_steps >= 1)):
        if not ok:
            raise ConfigError(f"{name} = {val}: allowed " + (">= 1" if name in ("--persist", "--max-steps") else "> 0"))
    from ..scene import reader as scene_mod
    from ..jobs import scene_file
    from .run import default_out_dir
    path = scene_file(args.job)
    vary = parse_grid(args.vary)
    grid = cases(vary)
    fixed = [o for o in args.overrides if o.split("=", 1)[0].strip() in DERIVED]  # derived keys of every case
    for o in fixed:
        if "=" not in o:
            raise ConfigError(f"--set {o!r}: expected KEY=VALUE")
        check_value(o.split("=", 1)[0].strip(), o.split("=", 1)[1], "--set ")
    fixed = [o.split("=", 1)[0].strip() + "=" + o.split("=", 1)[1].strip() for o in fixed]
    plain = [o for o in args.overrides if o.split("=", 1)[0].strip() not in DERIVED]
    base = scene_mod.load(path, plain)
    scenes = []
    for c in grid:  # validate every case before running any; the error names the key and value
        try:
            scenes.append(scene_mod.load(path, plain + expand(base, fixed + c) + ["output.every_time=0",
                                                                                  "output.every_steps=0"]))
        except ConfigError as e:
            raise ConfigError(f"--vary {' '.join(c)}: {e}") from None
        crossing_time(scenes[-1])
    out = Path(args.out or default_out_dir(base).with_name(base["scene"]["name"] + "_map"))
    rank = comm.rank if comm is not None else 0
    size = comm.size if comm is not None else 1
    if rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    stop = {"check": args.check, "persist": args.persist, "cap": args.cap, "t_max": args.t_max,
            "max_steps": args.max_steps, "target": args.target}
    ident = [{"settings": c, "job": path.name, "set": args.overrides, "stop": stop} for c in grid]
    todo = [k for k in range(len(grid)) if _done(out, k, ident[k]) is None] if rank == 0 else None
    todo = comm.bcast(todo, root=0) if comm is not None else todo
    n_groups = max(1, min(size, len(todo)))
    color = rank * n_groups // size  # contiguous blocks of ranks: a case's ranks share a node where they can
    sub = comm.Split(color, rank) if comm is not None else None
    if rank == 0:
        _write_atomic(out / "map_spec.json", json.dumps({"job": str(path), "vary": vary, "set": args.overrides,
                                                          "cases": grid}, indent=1))
        print(f"map: {len(grid)} cases ({len(grid) - len(todo)} already done in {out}), {len(todo)} to run on "
              f"{n_groups} group(s) of {size // n_groups}+ rank(s)", flush=True)
    t0 = time.perf_counter()
    work = [_work(sc) for sc in scenes]
    todo0 = set(todo)
    for k in todo[color::n_groups]:
        rec = run_case(scenes[k], sub, check=args.check, cap=args.cap, t_max=args.t_max, max_steps=args.max_steps,
                       persist=args.persist, target=args.target, label=str(k))
        if sub is None or sub.rank == 0:
            rec = {"case": k, "settings": grid[k], **{kv.split("=", 1)[0]: kv.split("=", 1)[1] for kv in grid[k]},
                   **rec, "identity": ident[k]}
            d = out / f"case_{k:03d}"
            d.mkdir(parents=True, exist_ok=True)
            (d / "scene.toml").write_text(scene_mod.to_toml(scenes[k]))
            _write_atomic(d / "outcome.json", json.dumps(rec, indent=1, default=float))
            fin = [j for j in range(len(grid)) if (out / f"case_{j:03d}" / "outcome.json").is_file()]
            n_done = len(fin)
            w_new = sum(work[j] for j in fin if j in todo0)  # finished in this session, by every group
            w_left = sum(work[j] for j in range(len(grid)) if j not in fin)
            eta = (time.perf_counter() - t0) * w_left / w_new if w_new > 0 else float("nan")
            print(f"map: case {k} ({', '.join(grid[k])}): {_describe(rec)}; {rec['cpu_time_s']:.1f} CPU-s, "
                  f"{rec['steps']} steps to t = {rec['time_s']:.3g} s; {n_done}/{len(grid)} done, "
                  f"ETA {eta / 60:.1f} min", flush=True)
    if comm is not None:
        comm.Barrier()
    if rank != 0:
        return 0
    rows = [_done(out, k, ident[k]) for k in range(len(grid))]
    keys = [k for k, _ in vary]
    write_csv(out / "map.csv", rows, keys)
    checks = compare_statements(rows, keys)
    _write_atomic(out / "map.json", json.dumps({"job": str(path), "vary": vary, "set": args.overrides,
                                                "rows": rows, "statements": checks}, indent=1, default=float))
    plot(rows, vary, out / "map.png", title=f"{base['scene']['name']}: {base['bodies'][projectile_index(base)]['name']}"
         f" ({rows[0]['particles']} particles)")
    for c in checks:
        print(f"map: {c['label']}: {c['verdict']}" + (f" ({c['detail']})" if c["detail"] else ""))
    cpu = sum(r["cpu_time_s"] for r in rows)
    print(f"map: {len(grid)} cases, {cpu:.0f} CPU-s in all ({cpu / 3600:.3g} CPU-h); {out / 'map.csv'}, "
          f"{out / 'map.png'}")
    return 0


def _describe(r: dict) -> str:
    o = r["outcome"]
    if r.get("failed"):
        return f"failed ({r['failed']})"
    s = f"{o}" + ("" if o != "undecided" else f" (leans {r['provisional']})")
    if o in ("bouncing", "mass_transfer") or r["provisional"] in ("bouncing", "mass_transfer"):
        s += f", e = {r['restitution']:.3f}"
    return s + f", stuck {r['stuck_mass_fraction']:.2f}, {r['n_fragments']} fragments"


def write_csv(path: Path, rows: list[dict], keys: list[str]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["case", *keys, *CSV_COLUMNS[1:]], extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


def _axes(keys: list[str]):
    """(speed key, filling-factor key) of the map, or None where the axes are not these two."""
    speed = next((k for k in keys if k in ("impact_speed", "relative_speed")), None)
    phi = next((k for k in keys if k.endswith(".phi0") or k in ("phi", "projectile_phi")), None)
    return speed, phi


def compare_statements(rows: list[dict], keys: list[str]) -> list[dict]:
    """Each statement against the map's cases inside its (speed, phi) range: agrees / disagrees / not on the map."""
    speed, phi = _axes(keys)
    out = []
    for st in STATEMENTS:
        rec = {"label": st["label"], "projectile": st["projectile"], "verdict": "not on this map", "detail": "",
               "cases": []}
        if speed is None or phi is None:
            out.append(rec)
            continue
        inside = [r for r in rows if st["speed"][0] * 0.999 <= float(r[speed]) <= st["speed"][1] * 1.001
                  and st["phi"][0] - 1e-9 <= float(r[phi]) <= st["phi"][1] + 1e-9]
        rec["cases"] = [r["case"] for r in inside]
        if not inside:
            out.append(rec)
            continue
        if st["projectile"].startswith("glass bead"):
            rec["verdict"] = "placed only (another projectile)"
            rec["detail"] = "map: " + ", ".join(f"{float(r[speed]):.3g} m/s {_describe(r)}" for r in inside)
            out.append(rec)
            continue
        good = []
        for r in inside:
            ok = r["outcome"] in st["outcome"]
            if ok and "restitution" in st:
                ok = st["restitution"][0] <= r["restitution"] <= st["restitution"][1]
            if ok and "stuck" in st:
                ok = st["stuck"][0] <= r["stuck_mass_fraction"] <= st["stuck"][1]
            good.append(ok)
        rec["verdict"] = "agrees" if all(good) else ("disagrees" if not any(good) else "agrees in part")
        rec["detail"] = "; ".join(f"{float(r[speed]):.3g} m/s: {_describe(r)}" for r in inside)
        out.append(rec)
    return out


MARKERS = {"sticking": "o", "bouncing": "s", "mass_transfer": "D", "fragmentation": "*", "erosion": "v",
           "undecided": "X"}
COLOURS = {"sticking": "tab:blue", "bouncing": "tab:green", "mass_transfer": "tab:olive",
           "fragmentation": "tab:red", "erosion": "tab:purple", "undecided": "0.6"}


def _edges(vals: np.ndarray, log: bool) -> np.ndarray:
    v = np.log(vals) if log else vals
    if len(v) == 1:
        half = 0.5 if log else 0.5 * abs(v[0] or 1)
        e = np.array([v[0] - half, v[0] + half])
    else:
        mid = 0.5 * (v[1:] + v[:-1])
        e = np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])
    return np.exp(e) if log else e


def axis_positions(values: list[str]) -> tuple[np.ndarray, list[str] | None, bool]:
    """Where a map axis' values sit: (positions, tick labels or None, log scale). Numeric values sit at their value
    (log-scaled where all are positive and span a decade); an axis with a non-numeric value (`flat`) is drawn by
    index, each value its own tick."""
    try:
        xs = np.array([float(v) for v in values], dtype=float)
    except ValueError:
        return np.arange(len(values), dtype=float), list(values), False
    log = bool(np.all(xs > 0) and len(xs) > 1 and xs.max() / xs.min() >= 10)
    return xs, None, log


def colour_field(rows: list[dict]) -> tuple[str, str]:
    """The second panel's colour: against a body target the transferred mass fraction (the projectile's mass left
    on the target's piece, in projectile masses), against a wall or plate the stuck mass fraction."""
    if any(r.get("target_kind") == "body" for r in rows):
        return "transferred_mass_fraction", "transferred mass fraction (projectile mass on the target)"
    return "stuck_mass_fraction", "stuck mass fraction"


def _label(r: dict, o: str, what: str) -> str:
    """The text under a case's marker: outcome type, e of a rebound or the fragment count; the colour field's
    value and, for a body target, the eroded mass."""
    rebound = "bouncing" in (o, r.get("provisional")) or "mass_transfer" in (o, r.get("provisional"))
    head = r.get("outcome_type") or ""
    if what == "restitution":
        lab = (f"e={r['restitution']:.2f}" if rebound else "one piece" if o == "sticking" else
               f"{r['n_fragments']} fr")
    else:
        lab = f"{r.get(what, float('nan')):.2f}"
        if r.get("target_kind") == "body" and (r.get("eroded_mass_fraction") or 0.0) > 0.005:
            lab += f", er {r['eroded_mass_fraction']:.2f}"
    lab = (head + " " + lab).strip()
    if o == "undecided":
        lab += f"\n(leans {str(r.get('provisional', '?'))[:5]})"
    return lab


def plot(rows: list[dict], vary, png: Path, title: str = "") -> None:
    """Two panels over the grid, each with the outcome regions (cells filled by class, the class also the marker's
    shape): left, the coefficient of restitution of the rebounds as the markers' colour (written in); right, the
    transferred mass fraction (a body target) or the stuck mass fraction (a wall, a plate) as colour (written in,
    with the eroded mass of a body target). The outcome type (Geretshauser et al. 2011, Table 3) heads each label.
    The statements are drawn where the axes allow."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap, Normalize
    from matplotlib.lines import Line2D
    from matplotlib.ticker import NullFormatter
    kx = vary[0][0]
    ky = vary[1][0] if len(vary) > 1 else None
    xs, xticks, logx = axis_positions(vary[0][1])
    ys, yticks, logy = axis_positions(vary[1][1]) if ky else (np.zeros(1), None, False)
    ny, nx = len(ys), len(xs)
    cls = np.full((ny, nx), np.nan)
    pts = []
    for r in rows:
        i = vary[0][1].index(r[kx])
        j = vary[1][1].index(r[ky]) if ky else 0
        o = "undecided" if r.get("failed") else r["outcome"]
        cls[j, i] = list(MARKERS).index(o)
        pts.append((xs[i], ys[j], o, r))
    field, field_label = colour_field(rows)
    cmap = ListedColormap([COLOURS[o] for o in MARKERS])
    fig, axes = plt.subplots(1, 2, figsize=(12.5, 5.2))
    ex, ey = _edges(xs, logx), _edges(ys, logy)
    panels = (("restitution", "viridis", (0.0, 0.5), "coefficient of restitution e (rebounds)"),
              (field, "magma_r", (0.0, 1.0), field_label))
    for ax, (what, cm, lim, clabel) in zip(axes, panels):
        ax.pcolormesh(ex, ey, cls, cmap=cmap, vmin=-0.5, vmax=len(MARKERS) - 0.5, alpha=0.3, shading="flat")
        cmap_bad = matplotlib.colormaps[cm].with_extremes(bad="0.8")  # a marker without the panel's quantity
        for o in MARKERS:
            sel = [p for p in pts if p[2] == o]
            if not sel:
                continue
            if what == "restitution":
                c = [p[3]["restitution"] if "bouncing" in (o, p[3].get("provisional")) or "mass_transfer" in
                     (o, p[3].get("provisional")) else np.nan for p in sel]
            else:
                c = [p[3].get(what, np.nan) for p in sel]
            ax.scatter([p[0] for p in sel], [p[1] for p in sel], c=c, marker=MARKERS[o], s=170, cmap=cmap_bad,
                       vmin=lim[0], vmax=lim[1], edgecolors="k", linewidths=0.8, plotnonfinite=True)
            for p in sel:
                ax.annotate(_label(p[3], p[2], what), (p[0], p[1]), textcoords="offset points", xytext=(0, -21),
                            ha="center", fontsize=7)
        fig.colorbar(matplotlib.cm.ScalarMappable(norm=Normalize(*lim), cmap=cm), ax=ax, label=clabel)
        _draw_statements(ax, kx, ky, ey)
        ax.set_xscale("log" if logx else "linear")
        ax.set_yscale("log" if logy else "linear")
        for axis, pos, vals, ticks, n in ((ax.xaxis, xs, vary[0][1], xticks, nx),
                                          (ax.yaxis, ys, vary[1][1] if ky else [], yticks, ny if ky else 99)):
            if ticks is not None or n <= 8:  # a tick at each value of a short axis
                axis.set_ticks(pos, [str(v) for v in vals])
                axis.set_minor_formatter(NullFormatter())
        ax.set_xlim(ex[0], ex[-1])
        ax.set_ylim(ey[0], ey[-1])
        ax.set_xlabel(kx + (" [m/s]" if kx in ("impact_speed", "relative_speed") else ""))
        ax.set_ylabel((ky or "") + (" [m/s]" if ky in ("impact_speed", "relative_speed") else ""))
        ax.set_title("outcome, e" if what == "restitution" else "outcome, " + clabel.split(" (")[0], fontsize=10)
    present = [o for o in MARKERS if any(p[2] == o for p in pts)]
    handles = [Line2D([], [], ls="none", marker=MARKERS[o], ms=10, mfc=COLOURS[o], mec="k",
                      label=o.replace("_", " ")) for o in present]
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.03), ncol=8, fontsize=8, frameon=False,
               title="region and marker shape: outcome class; marker colour: the panel's colour bar (grey: none); "
                     "label: outcome type (Geretshauser et al. 2011), the value"
                     + ("; er: eroded target mass in projectile masses" if field == "transferred_mass_fraction" else ""),
               title_fontsize=7)
    if all(_axes([kx, ky] if ky else [kx])):
        fig.text(0.01, 0.01, "red: " + ";  ".join(f"{k + 1}: {st['label']} ({st['projectile']})"
                                                   for k, st in enumerate(STATEMENTS)), fontsize=7, color="crimson")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    fig.savefig(png, dpi=110)
    plt.close(fig)


def _draw_statements(ax, kx, ky, ey):
    """Each statement as a red numbered segment over its speed range at its filling factor (drawn a little
    below it, one offset per statement, so that the map's markers stay visible)."""
    keys = [kx, ky] if ky else [kx]
    speed, phi = _axes(keys)
    if speed is None or phi is None:
        return
    span = (ey[-1] - ey[0]) if kx == speed else 0.0
    for k, st in enumerate(STATEMENTS):
        lo, hi = st["speed"]
        hi = hi if math.isfinite(hi) else 1e3
        p = st["phi"][0] - (0.0 if lo == hi else 0.03 + 0.02 * k) * span
        seg_x = [lo, hi] if lo != hi else [lo]
        seg_y = [p] * len(seg_x)
        if kx != speed:
            seg_x, seg_y = seg_y, seg_x
        if len(seg_x) == 2:
            ax.plot(seg_x, seg_y, "-", color="crimson", lw=2.0, alpha=0.7)
        else:
            ax.plot(seg_x, seg_y, "o", ms=20, mfc="none", mec="crimson", mew=2.0)
        ax.annotate(str(k + 1), (seg_x[0], seg_y[0]), textcoords="offset points", xytext=(-12, 2 if lo != hi else 8),
                    color="crimson", fontsize=9, fontweight="bold")

