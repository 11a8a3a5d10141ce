"""Intrusion of a projectile into a target (seed 4.1-4.3, eq. 11-13): depth, stopping time, deceleration curve."""
from __future__ import annotations

import math

import numpy as np

from .bodies import Body


class Penetration:
    def __init__(self, sim):
        cfg = sim.scene["diagnostics"]
        self.body = Body(sim, cfg["projectile"])
        self.target = Body(sim, cfg["target"] or sim.scene["bodies"][0]["name"])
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
