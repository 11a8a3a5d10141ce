"""Fragmentation on a target (seed 5.1.2): stuck mass fraction, fragment masses, ejection angles."""
from __future__ import annotations

import math

import numpy as np

from . import fragments
from .bodies import Body
from .resumable import Resumable


class Fragmentation(Resumable):
    """At the end of the run: projectile particles are grouped into fragments and each is stuck or not on the
    target by the one finder and target rule of `fragments.py` (connected sets of particles within kernel support
    2 h_ij of each other; stuck: a particle within 2 h of the target (the wall plane, or a particle of the target
    body: `fragments.choose_target`) and the centre of mass slower than `RECEDE_FRACTION` of the impact speed in
    every direction relative to the target (|v_cm| < 0.05 v0: a piece sliding along the target is not stuck));
    the rest are ejecta, with their ejection angle above the target plane (the normal: the wall's, or against the
    initial relative velocity of a body target). The cumulative mass distribution of the ejected fragments of two
    or more particles is fitted by a power law N(> m) ~ m^-k (least squares in log-log; the lab reports a power
    law, Blum & Muench 1993).
    """

    RECEDE_FRACTION = fragments.STUCK_SPEED
    #: the observable a study plots by default (its summary key)
    PRIMARY = "sticking_mass_fraction"
    RESUMED = ("v0", "normal")  # the impact speed and direction of t = 0 (the rest is measured at the end)

    def __init__(self, sim):
        cfg = sim.scene["diagnostics"]
        self.body = Body(sim, cfg["projectile"])
        self.wall, ti = fragments.choose_target(sim.scene, self.body.index)
        v = self.body.state(sim)[1]
        if self.wall is not None:
            self.target = None
            self.normal = self.wall.normal(sim.p.dim)
            self.v0 = abs(float(v[self.wall.axis]))
        else:
            self.target = Body(sim, sim.scene["bodies"][ti]["name"])
            vrel = v - self.target.state(sim)[1]
            speed = float(np.linalg.norm(vrel))
            self.normal = -vrel / speed if speed > 0 else vrel
            self.v0 = speed
        self.fragments = np.zeros(0)
        self.angles = []
        self.power_law = None  # (k, log-intercept) of N(> m) ~ m^-k, set by `result`

    def restore(self, state: dict) -> None:
        if "normal" not in state and self.wall is not None:  # a snapshot of before the normal was kept
            state = {**state, "normal": self.normal}
        super().restore(state)
        self.normal = np.asarray(self.normal, dtype=float)

    def update(self, sim):
        return None

    def result(self, sim) -> dict:
        g = sim.gather()
        if g is None:
            return {**sim.domain.bcast(None), "outcome": self._outcome(sim)}
        sel = (g.gid >= self.body.first_gid) & (g.gid < self.body.stop_gid)
        if self.wall is not None:
            target = self.wall
        else:
            t = (g.gid >= self.target.first_gid) & (g.gid < self.target.stop_gid)
            target = fragments.BodyTarget(g.x[t], g.h[t], g.v[t], g.m[t])
        pc = fragments.pieces(g.x[sel], g.v[sel], g.m[sel], g.h[sel], target, self.v0)
        frags, vcm, touching, stuck = pc.mass, pc.vcm, pc.touching, pc.stuck
        if self.wall is not None:
            receding = vcm[:, self.wall.axis] * self.wall.sign
        else:
            receding = vcm @ self.normal
        total = g.m[sel].sum()
        ejecta = np.flatnonzero(~stuck)
        angles = []
        for lab in ejecta:
            speed = float(np.linalg.norm(vcm[lab]))
            if speed > 0:
                angles.append(math.degrees(math.asin(max(-1.0, min(1.0, receding[lab] / speed)))))
        fm = np.sort(frags)[::-1] / total
        self.fragments = np.sort(frags[ejecta])[::-1] / total
        self.angles = angles
        counts = pc.count
        multi = np.sort(frags[ejecta][counts[ejecta] > 1])[::-1] / total
        self.power_law = None
        if len(multi) >= 3 and multi[0] > multi[-1]:
            slope, icpt = np.polyfit(np.log(multi), np.log(np.arange(1, len(multi) + 1)), 1)
            self.power_law = (float(-slope), float(icpt))
        res = {"impact_velocity_m_s": self.v0,
               "sticking_mass_fraction": float(frags[stuck].sum() / total), "n_fragments": int(len(frags)),
               "n_ejected_fragments": int(len(ejecta)),
               "ejected_single_particles": int(np.sum(counts[ejecta] == 1)),
               "largest_fragment_mass_fraction": float(fm[0]),
               "largest_ejected_mass_fraction": float(self.fragments[0]) if len(ejecta) else 0.0,
               "fragment_mass_fractions": [float(f) for f in fm[:50]],
               "median_ejection_angle_deg": float(np.median(angles)) if angles else None,
               "sliding_mass_fraction": float(frags[touching & ~stuck].sum() / total),
               "power_law_exponent": self.power_law[0] if self.power_law else None,
               "ejection_angles_deg": [float(a) for a in angles[:200]]}
        return {**sim.domain.bcast(res), "outcome": self._outcome(sim)}

    def _outcome(self, sim) -> dict:
        """The collision-outcome classifier's result at the end (`outcome.classify_run`, collective)."""
        from .outcome import classify_run
        if not self.v0 > 0:  # the projectile did not move toward the target: no collision to classify
            return None
        target = None if self.wall is not None else (self.target.first_gid, self.target.stop_gid)
        return classify_run(sim, (self.body.first_gid, self.body.stop_gid), self.wall, target, self.normal, self.v0)

    @staticmethod
    def headline(res: dict) -> str:
        """The run's result in one line (printed at the end of a run)."""
        if res is None:
            return "no fragmentation result"
        k = res["power_law_exponent"]
        return (f"stuck {res['sticking_mass_fraction']:.3f} of the mass, sliding {res['sliding_mass_fraction']:.3f}, "
                f"{res['n_fragments']} fragments (largest {res['largest_fragment_mass_fraction']:.3f})"
                + (f", power law N(>m) ~ m^-{k:.2f}" if k is not None else "")
                + (f"; outcome {res['outcome']['outcome']} ({res['outcome']['outcome_type']} "
                   f"{res['outcome']['outcome_type_name']})" if res.get("outcome") else ""))

    def write_outputs(self, sim, out, res: dict) -> None:
        """fragments.csv (ejected fragment mass fractions) and fragmentation.png: cumulative number of ejected
        fragments above a mass against the mass (the lab reports a power law, Blum & Muench 1993) and the
        histogram of ejection angles, with the stuck fraction against the lab ~10 % (seed 5.1.2)."""
        from ..csv_table import write_csv
        from ..plotting import pyplot
        write_csv(out / "fragments.csv", {"ejected_mass_fraction": self.fragments},
                  [f"scene {sim.scene['scene']['name']}: ejected fragments, largest first, in units of the "
                   f"projectile mass; stuck fraction {res['sticking_mass_fraction']:.4f}"])
        plt = pyplot()
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(9.0, 3.8))
        if len(self.fragments):
            a1.loglog(self.fragments, np.arange(1, len(self.fragments) + 1), "o-", ms=3, label="SPH")
        if self.power_law:
            k, c = self.power_law
            mm = np.array([self.fragments.min(), self.fragments.max()])
            a1.loglog(mm, np.exp(c) * mm ** -k, "k--", label=f"power law, k = {k:.2f}")
            a1.legend(fontsize=8)
        a1.set_xlabel("fragment mass / projectile mass")
        a1.set_ylabel("N(> m)")
        a1.set_title(f"stuck {res['sticking_mass_fraction']:.2f} (lab ~0.10)")
        a2.hist(self.angles, bins=18, range=(-90, 90))
        a2.set_xlabel("ejection angle above the target [deg]")
        a2.set_ylabel("fragments")
        fig.suptitle(f"{sim.scene['scene']['name']}: v0 = {self.v0:.2f} m/s")
        fig.tight_layout()
        fig.savefig(out / "fragmentation.png", dpi=110)
        plt.close(fig)

