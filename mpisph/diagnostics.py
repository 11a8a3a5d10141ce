"""Scene diagnostics, sampled after every step on all ranks (collective sums in gid order) and summarised in
`summary.json` with units in the key names.

- `bounce` (seed 5.1.1): projectile centre-of-mass velocity along the wall normal; contact while any of its
  particles is within 2 h of the wall plane; coefficient of restitution e = -v_n(after) / v_n(before);
  contact time; largest filling factor reached.
- `penetration` (seed 4.1-4.3, eq. 11-13): the projectile's lowest point against the target's initial top surface;
  intrusion depth D = largest depth of the projectile centre of mass below its position at first contact,
  stopping time T = time from first contact to the first moment the centre-of-mass velocity turns upward (or
  the end of the run); the normalised deceleration curve h'(t') is recorded for comparison with -sin(t' pi/2).
- `fragmentation` (seed 5.1.2): at the end, the projectile mass within 2 h of the target (stuck) and the mass
  distribution of fragments (connected sets of projectile particles within kernel support of each other).
"""
from __future__ import annotations

import math

import numpy as np

from . import kernels, neighbours


class _Body:
    """Centre of mass (m) and velocity (m/s) of one body, summed in gid order over all ranks."""

    def __init__(self, sim, name: str):
        names = [b["name"] for b in sim.scene["bodies"]]
        if name and name not in names:
            from .materials import ConfigError
            raise ConfigError(f"diagnostics: body {name!r} not in the scene (have {', '.join(names)})")
        self.index = names.index(name) if name else 0
        self.first_gid, self.stop_gid = _gid_range(sim.scene, self.index)

    def mask(self, p):
        g = p.gid[: p.n_local]
        return (g >= self.first_gid) & (g < self.stop_gid)

    def state(self, sim):
        p = sim.p
        sel = self.mask(p)
        m = p.m[: p.n_local][sel]
        vals = np.column_stack([m, m[:, None] * p.x[: p.n_local][sel], m[:, None] * p.v[: p.n_local][sel]])
        tot = sim.domain.ordered_sum(p.gid[: p.n_local][sel], vals)
        d = p.dim
        return tot[1:1 + d] / tot[0], tot[1 + d:1 + 2 * d] / tot[0]


def _gid_range(scene: dict, index: int) -> tuple[int, int]:
    from .geometry import lattice_points
    start = 0
    for i, b in enumerate(scene["bodies"]):
        n = len(lattice_points(b, scene["scene"]["dim"])[0])
        if i == index:
            return start, start + n
        start += n
    raise IndexError(index)


class Bounce:
    def __init__(self, sim):
        cfg = sim.scene["diagnostics"]
        self.body = _Body(sim, cfg["projectile"])
        if not sim.scene["walls"]:
            from .materials import ConfigError
            raise ConfigError("diagnostics.kind = 'bounce': needs a [[walls]] target")
        w = sim.scene["walls"][0]
        self.axis = "xyz".index(w["axis"])
        self.plane = w["position"]
        self.sign = 1.0 if w["side"] == "below" else -1.0
        self.reach = kernels.SUPPORT * sim.h_max
        self.v0 = self.body.state(sim)[1][self.axis] * self.sign
        self.contact_start = self.contact_end = None
        self.t, self.vn = [], []
        self.phi_max = 0.0

    def update(self, sim):
        p = sim.p
        sel = self.body.mask(p)
        d = (p.x[: p.n_local][sel, self.axis] - self.plane) * self.sign
        touching = sim.domain.max(1.0 if (len(d) and d.min() < self.reach) else 0.0) > 0
        if touching and self.contact_start is None:
            self.contact_start = sim.t
        if not touching and self.contact_start is not None and self.contact_end is None:
            self.contact_end = sim.t
        if touching:
            self.contact_end = None
        _, v = self.body.state(sim)
        self.t.append(sim.t)
        self.vn.append(v[self.axis] * self.sign)
        rho_s = sim.pl.table[p.mat[: p.n_local][sel], 1]
        if len(rho_s):
            self.phi_max = max(self.phi_max, float((p.rho[: p.n_local][sel] / rho_s).max()))

    def result(self, sim) -> dict:
        phi_max = sim.domain.max(self.phi_max)
        vn_end = self.vn[-1] if self.vn else self.v0
        return {
            "impact_velocity_m_s": -self.v0,
            "rebound_velocity_m_s": vn_end,
            "coefficient_of_restitution": -vn_end / self.v0 if self.v0 != 0 else None,
            "contact_started_s": self.contact_start,
            "contact_time_s": (self.contact_end - self.contact_start) if self.contact_end is not None
            and self.contact_start is not None else None,
            "separated": self.contact_end is not None,
            "max_filling_factor": phi_max,
        }


class Penetration:
    def __init__(self, sim):
        cfg = sim.scene["diagnostics"]
        self.body = _Body(sim, cfg["projectile"])
        self.target = _Body(sim, cfg["target"] or sim.scene["bodies"][0]["name"])
        self.up = sim.p.dim - 1
        p = sim.p
        tsel = self.target.mask(p)
        top = p.x[: p.n_local][tsel, self.up].max() if tsel.any() else -math.inf
        self.surface = sim.domain.max(float(top))
        self.t_contact = self.z_contact = self.t_stop = None
        self.depth = 0.0
        self.curve = []
        self.v0 = -self.body.state(sim)[1][self.up]

    def update(self, sim):
        p = sim.p
        sel = self.body.mask(p)
        low = p.x[: p.n_local][sel, self.up].min() if sel.any() else math.inf
        lowest = sim.domain.min(float(low))
        c, v = self.body.state(sim)
        if self.t_contact is None and lowest <= self.surface + 0.5 * sim.h_max:
            self.t_contact, self.z_contact = sim.t, c[self.up]
        if self.t_contact is not None and self.t_stop is None:
            self.depth = max(self.depth, self.z_contact - c[self.up])
            self.curve.append((sim.t - self.t_contact, self.z_contact - c[self.up]))
            if v[self.up] >= 0.0:
                self.t_stop = sim.t

    def result(self, sim) -> dict:
        T = (self.t_stop - self.t_contact) if self.t_stop is not None and self.t_contact is not None else None
        out = {"impact_velocity_m_s": self.v0, "penetration_depth_m": self.depth if self.t_contact is not None else None,
               "stopping_time_s": T, "stopped": self.t_stop is not None}
        if T and self.depth > 0:
            tt = np.array([c[0] for c in self.curve]) / T
            hh = -np.array([c[1] for c in self.curve]) / self.depth
            out["deceleration_rms_vs_sine_law"] = float(np.sqrt(np.mean((hh + np.sin(tt * math.pi / 2)) ** 2)))
        return out


class Fragmentation:
    def __init__(self, sim):
        cfg = sim.scene["diagnostics"]
        self.body = _Body(sim, cfg["projectile"])
        self.sim = sim

    def update(self, sim):
        return None

    def result(self, sim) -> dict:
        g = sim.gather()
        if g is None:
            return sim.domain.bcast(None)
        sel = (g.gid >= self.body.first_gid) & (g.gid < self.body.stop_gid)
        x, m, h, v = g.x[sel], g.m[sel], g.h[sel], g.v[sel]
        off, idx = neighbours.build(x, h, g.gid[sel], len(x))
        labels = _components(len(x), off, idx)
        frags = np.bincount(labels, weights=m)
        up = g.dim - 1
        near = np.zeros(len(x), dtype=bool)
        if sim.scene["walls"]:
            w = sim.scene["walls"][0]
            a = "xyz".index(w["axis"])
            near = np.abs(x[:, a] - w["position"]) < kernels.SUPPORT * h
        else:
            other = ~sel
            if other.any():
                top = g.x[other, up].max()
                near = x[:, up] < top + kernels.SUPPORT * h
        stuck_labels = np.unique(labels[near])
        stuck = frags[stuck_labels].sum() / m.sum()
        fm = np.sort(frags)[::-1] / m.sum()
        angles = []
        for lab in range(len(frags)):
            if lab in stuck_labels:
                continue
            mm = m[labels == lab]
            vv = (mm[:, None] * v[labels == lab]).sum(0) / mm.sum()
            speed = np.linalg.norm(vv)
            if speed > 0:
                angles.append(math.degrees(math.asin(max(-1.0, min(1.0, vv[up] / speed)))))
        res = {"sticking_mass_fraction": float(stuck), "n_fragments": int(len(frags)),
               "largest_fragment_mass_fraction": float(fm[0]),
               "fragment_mass_fractions": [float(f) for f in fm[:50]],
               "ejection_angles_deg": [float(a) for a in angles[:200]]}
        return sim.domain.bcast(res)


def _components(n, off, idx):
    parent = np.arange(n)

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for i in range(n):
        for j in idx[off[i]:off[i + 1]]:
            ri, rj = find(i), find(int(j))
            if ri != rj:
                parent[max(ri, rj)] = min(ri, rj)
    roots = np.array([find(i) for i in range(n)])
    _, labels = np.unique(roots, return_inverse=True)
    return labels


KINDS = {"bounce": Bounce, "penetration": Penetration, "fragmentation": Fragmentation}


def for_scene(scene: dict):
    """The diagnostics factory of the scene's [diagnostics] kind, or None."""
    return KINDS.get(scene["diagnostics"]["kind"])
