"""Bounce of a projectile off a wall (seed 5.1.1): restitution, contact time, largest filling factor."""
from __future__ import annotations

from .. import kernels
from .bodies import Body


class Bounce:
    def __init__(self, sim):
        cfg = sim.scene["diagnostics"]
        self.body = Body(sim, cfg["projectile"])
        if not sim.scene["walls"]:
            from ..materials import ConfigError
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
