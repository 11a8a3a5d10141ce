"""Intrusion of a projectile into a porous target (seed 4.1-4.3, eq. 11-13, 16): depth, stopping time,
deceleration curve against the sine law, filling-factor profile below the projectile, cumulated compressed volume.

Definitions (SI units; `up` is the last axis, gravity along -up):

- first contact t = 0: the projectile's geometric surface (centre of mass minus its scene radius) reaches the
  target's surface (its initial top particle row plus half a row spacing), as the lab's first touch;
- intrusion h(t) = z_c(t) - z_c(0) < 0 of the projectile's centre of mass; gravity-corrected as the lab data of
  Table 2 (seed 3.3.2): h_g(t) = h(t) + g t^2 / 2, i.e. the free-fall part of the motion is removed;
- depth D = -h_g at the first moment dh_g/dt = v_up + g t turns >= 0 (the bead stops), stopping time T that
  moment; the uncorrected D_raw, T_raw (first v_up >= 0) are reported too;
- normalised deceleration curve h'(t') = h_g(t' T) / D on 0 <= t' <= 1 against the sine law h' = -sin(pi t'/2)
  (eq. 11): rms deviation (dimensionless, and times D in m like Table 2's sigma_sine); for contrast also against
  the curve of a constant decelerating force, h' = -(2 t' - t'^2);
- at the end: the filling factor phi = rho / rho_s on the axis through the projectile's centre, by Shepard
  (normalised kernel) interpolation of the target particles, against depth below the initial surface (Fig. 12);
  the cumulated volume of target material with filling factor > phi in units of the projectile volume (Fig. 11,
  15). In 2D both are per unit length: area of target particles (m_j / rho_j, m^2) over the bead's area pi R^2,
  which is the compressed volume of an infinitely long cylinder in units of the cylinder's volume; a 3D-equivalent
  by revolving the half plane about the axis (pi sum |x_j| m_j/rho_j over 4/3 pi R^3) is reported beside it.
  Boundary particles (seed 4.1: acceleration zeroed) are left out of the volume.
- momentum per cross section m v0 / A (Fig. 17): in 2D m2D v0 / (2R) (m2D the projectile's mass per unit length),
  converted to 3D by eq. 16: (m v / A)_3D = 8/(3 pi) (m v / A)_2D.
"""
from __future__ import annotations

import csv
import math

import numpy as np

from ..scene import shapes
from ..materials import RHO0
from .bodies import Body
from .resumable import Resumable
from .lab_fits import eq12_depth_m, eq13_time_s

#: filling factors at which the cumulated compressed volume is reported in summary.json
PHI_LEVELS = tuple(round(0.16 + 0.02 * k, 2) for k in range(13))  # 0.16 ... 0.40
#: boundary between compressed and uncompressed dust (the minimum of the seed's Fig. 11 top, left of the peak)
PHI_COMPRESSED = 0.18


def cubic_shape(q: np.ndarray) -> np.ndarray:
    """Unnormalised cubic B-spline shape of the kernel (support q = r/h < 2); Shepard sums need no norm."""
    return np.where(q < 1.0, 1.0 - 1.5 * q ** 2 + 0.75 * q ** 3, np.where(q < 2.0, 0.25 * (2.0 - q) ** 3, 0.0))


def momentum_per_area_3d(m2d: float, v0: float, radius: float) -> float:
    """Seed eq. 16: (m v / A)_3D = 8/(3 pi) m2D v / A2D with A2D = 2 R (kg m^-1 s^-1)."""
    return 8.0 / (3.0 * math.pi) * m2d * v0 / (2.0 * radius)


def sine_law_rms(t_s: np.ndarray, h_m: np.ndarray, T_s: float, D_m: float) -> float:
    """rms of h(t)/D + sin(pi t / (2 T)) over the samples with 0 <= t <= T (eq. 11), dimensionless."""
    sel = (t_s >= 0) & (t_s <= T_s * (1 + 1e-12))
    if not sel.any() or D_m <= 0:
        return math.nan
    return float(np.sqrt(np.mean((h_m[sel] / D_m + np.sin(0.5 * math.pi * t_s[sel] / T_s)) ** 2)))


def constant_deceleration_rms(t_s: np.ndarray, h_m: np.ndarray, T_s: float, D_m: float) -> float:
    """rms of h(t)/D + (2 t' - t'^2), t' = t/T, over 0 <= t <= T: the curve of a constant decelerating force."""
    sel = (t_s >= 0) & (t_s <= T_s * (1 + 1e-12))
    if not sel.any() or D_m <= 0:
        return math.nan
    tt = t_s[sel] / T_s
    return float(np.sqrt(np.mean((h_m[sel] / D_m + 2 * tt - tt ** 2) ** 2)))


class Penetration(Resumable):
    #: the observable a study plots by default (its summary key)
    PRIMARY = "penetration_depth_m"
    RESUMED = ("top_row", "surface", "offset", "v_start", "mass", "t_contact", "z_contact", "v_contact", "t_stop",
               "t_stop_raw", "t", "h", "vz", "rec")

    def __init__(self, sim):
        cfg = sim.scene["diagnostics"]
        scene = sim.scene
        self.body = Body(sim, cfg["projectile"])
        self.target = Body(sim, cfg["target"] or scene["bodies"][0]["name"])
        pb, tb = scene["bodies"][self.body.index], scene["bodies"][self.target.index]
        self.up = sim.p.dim - 1
        self.dim = sim.p.dim
        p = sim.p
        n = p.n_local
        tsel = self.target.mask(p)
        top = p.x[:n][tsel, self.up].max() if tsel.any() else -math.inf
        row = shapes.row_pitch(tb)
        self.top_row = sim.domain.max(float(top))
        self.surface = self.top_row + 0.5 * row  # m: the target's geometric top surface
        sel = self.body.mask(p)
        lowest = sim.domain.min(float(p.x[:n][sel, self.up].min()) if sel.any() else math.inf)
        self.radius = shapes.ball_radius(pb)
        self.mass = float(sim.domain.exact_sum(p.m[:n][sel])[0])  # kg (kg/m in 2D)
        c, v = self.body.state(sim)
        # m: height of the centre of mass above the projectile's lowest surface point
        self.offset = self.radius if self.radius else c[self.up] - (lowest - 0.5 * pb["spacing"])
        g = scene["gravity"]["g"] if scene["effects"]["gravity"] else [0.0] * self.dim
        self.g = -float(g[self.up])  # m/s^2, > 0 when gravity pulls down
        self.v_start = -float(v[self.up])
        self.t_contact = self.z_contact = self.v_contact = None
        self.t_stop = self.t_stop_raw = None
        self.t, self.h, self.vz = [], [], []  # since contact: s, m (centre-of-mass intrusion, < 0), m/s
        self.rec = [(sim.t, float(c[self.up]), float(v[self.up]))]  # every step: t s, centre height m, v_up m/s

    def update(self, sim):
        c, v = self.body.state(sim)
        self.rec.append((sim.t, float(c[self.up]), float(v[self.up])))
        if self.t_contact is None:
            if c[self.up] - self.offset > self.surface:
                return
            self.t_contact, self.z_contact, self.v_contact = sim.t, c[self.up], -float(v[self.up])
        t = sim.t - self.t_contact
        self.t.append(t)
        self.h.append(c[self.up] - self.z_contact)
        self.vz.append(float(v[self.up]))
        if self.t_stop is None and v[self.up] + self.g * t >= 0.0:
            self.t_stop = sim.t
        if self.t_stop_raw is None and v[self.up] >= 0.0:
            self.t_stop_raw = sim.t

    # ---- end-of-run quantities ----------------------------------------------------------------------------
    def series(self):
        """(t since contact s, raw intrusion m, gravity-corrected intrusion m, velocity along up m/s)."""
        t = np.array(self.t)
        h = np.array(self.h)
        return t, h, h + 0.5 * self.g * t ** 2, np.array(self.vz)

    def _final_fields(self, sim):
        """Filling-factor profile on the axis and cumulated volumes (root computes, all ranks get the result)."""
        q = sim.gather()
        res = None
        if q is not None:
            res = self._profile_and_volume(sim, q)
        return sim.domain.bcast(res)

    def _profile_and_volume(self, sim, q):
        n = q.n_local
        g = q.gid[:n]
        tsel = (g >= self.target.first_gid) & (g < self.target.stop_gid)
        bsel = (g >= self.body.first_gid) & (g < self.body.stop_gid)
        x = q.x[:n]
        xc = x[bsel].mean(axis=0) if bsel.any() else np.zeros(self.dim)
        rho_s = sim.pl.table[q.mat[:n], RHO0]
        phi = q.rho[:n] / rho_s
        vol = q.m[:n] / q.rho[:n]
        xt, pt, vt, ht = x[tsel], phi[tsel], vol[tsel], q.h[:n][tsel]
        # profile on the axis from the projectile's lowest point down to the target's bottom, spacing h/2
        bottom = xt[:, self.up].min() if len(xt) else self.surface
        start = x[bsel, self.up].min() if bsel.any() else self.surface
        hmax = float(ht.max()) if len(ht) else 1.0
        zs = np.arange(start, bottom, -0.5 * hmax)
        pts = np.tile(xc, (len(zs), 1))
        pts[:, self.up] = zs
        prof = []
        for z, pnt in zip(zs, pts):
            r = np.sqrt(((xt - pnt) ** 2).sum(axis=1))
            w = vt * cubic_shape(r / ht)
            s = w.sum()
            prof.append((self.surface - z, float((w * pt).sum() / s) if s > 0 else math.nan))
        bnd = q.boundary[:n][tsel] > 0 if "boundary" in q else np.zeros(len(xt), bool)
        free = ~bnd
        lateral = np.sqrt(((xt[:, : self.up] - xc[: self.up]) ** 2).sum(axis=1))
        R = self.radius or 0.5 * float(x[bsel, 0].max() - x[bsel, 0].min())
        v_bead_2d = shapes.ball_volume(R, self.dim)  # m^2 (2D) or m^3
        levels = sorted(set(PHI_LEVELS) | {PHI_COMPRESSED})
        cum = [float(vt[free & (pt > lv)].sum() / v_bead_2d) for lv in levels]
        cum_rev = ([float(math.pi * (lateral * vt)[free & (pt > lv)].sum() / shapes.ball_volume(R, 3))
                    for lv in levels] if self.dim == 2 else cum)
        # mode of the compressed material's filling factors (Fig. 11 top: peak near 0.23), bins of 0.01
        comp = free & (pt > PHI_COMPRESSED)
        mode = None
        if comp.sum() > 0:
            edges = np.arange(PHI_COMPRESSED, max(float(pt[comp].max()), PHI_COMPRESSED) + 0.011, 0.01)
            hist, _ = np.histogram(pt[comp], bins=edges, weights=vt[comp])
            k = int(np.argmax(hist))
            mode = float(0.5 * (edges[k] + edges[k + 1]))
        order = np.argsort(pt[free])[::-1]
        phis = pt[free][order]
        cum_curve = np.cumsum(vt[free][order]) / v_bead_2d
        return {"profile": prof, "levels": levels, "cum": cum, "cum_rev": cum_rev, "mode": mode,
                "phi_max": float(pt.max()) if len(pt) else None, "bead_radius": R,
                "curve": (phis.tolist(), cum_curve.tolist())}

    def result(self, sim) -> dict:
        t, h, hg, vz = self.series()
        R = self.radius
        out = {"impact_velocity_m_s": self.v_start, "contact_velocity_m_s": self.v_contact,
               "contact_time_s": self.t_contact, "gravity_m_s2": self.g,
               "projectile_mass_kg" + ("_per_m" if self.dim == 2 else ""): self.mass,
               "penetration_depth_m": None, "stopping_time_s": None, "stopped": self.t_stop is not None,
               "penetration_depth_raw_m": None, "stopping_time_raw_s": None}
        if R:
            out["projectile_radius_m"] = R
            if self.dim == 2:
                out["momentum_per_area_2d_kg_m_s"] = self.mass * self.v_start / (2 * R)
                out["momentum_per_area_3d_eq16_kg_m_s"] = momentum_per_area_3d(self.mass, self.v_start, R)
                # the 3D bead of the same radius with that m v / A (eq. 16): m3D = (m v/A)_3D pi R^2 / v = 4/3 m2D R
                m3 = 4.0 / 3.0 * self.mass * R
                out["equivalent_3d_mass_kg"] = m3
                out["eq12_depth_m"] = float(eq12_depth_m(m3, self.v_start))
                out["eq13_stopping_time_s"] = float(eq13_time_s(m3, self.v_start))
            else:
                out["momentum_per_area_3d_eq16_kg_m_s"] = self.mass * self.v_start / (math.pi * R ** 2)
        if len(t):
            if self.t_stop is not None:
                T = self.t_stop - self.t_contact
                k = int(np.searchsorted(t, T * (1 - 1e-12)))
                D = float(-hg[: k + 1].min())
                out.update(penetration_depth_m=D, stopping_time_s=T)
                rms = sine_law_rms(t, hg, T, D)
                out["deceleration_rms_vs_sine_law"] = rms
                out["deceleration_rms_vs_sine_law_m"] = rms * D
                out["deceleration_rms_vs_constant_deceleration"] = constant_deceleration_rms(t, hg, T, D)
            else:
                out["penetration_depth_m"] = float(-hg.min())  # lower bound: the bead had not stopped
            if self.t_stop_raw is not None:
                Tr = self.t_stop_raw - self.t_contact
                out["stopping_time_raw_s"] = Tr
                out["penetration_depth_raw_m"] = float(-h[: int(np.searchsorted(t, Tr * (1 - 1e-12))) + 1].min())
            else:
                out["penetration_depth_raw_m"] = float(-h.min())
            out["final_velocity_m_s"] = -float(vz[-1])
        f = self._final_fields(sim)
        self._fields = f
        if f is not None:
            out["max_filling_factor"] = f["phi_max"]
            out["filling_factor_mode_compressed"] = f["mode"]
            k = f["levels"].index(PHI_COMPRESSED)
            out["compressed_volume_bead_volumes"] = f["cum"][k]
            if self.dim == 2:
                out["compressed_volume_revolved_bead_volumes"] = f["cum_rev"][k]
            out["cumulated_volume_bead_volumes"] = {"phi": f["levels"], "volume_2d": f["cum"],
                                                    "volume_revolved": f["cum_rev"]}
            out["axis_profile"] = {"depth_m": [d for d, _ in f["profile"]], "phi": [p for _, p in f["profile"]]}
        return out

    @staticmethod
    def headline(res: dict) -> str:
        """The run's result in one line (printed at the end of a run)."""
        D, T = res["penetration_depth_m"], res["stopping_time_s"]
        if res["contact_time_s"] is None:
            return "not touched yet: the run ended before contact"
        if T is None:
            return f"still moving: depth so far {D * 1e3:.4g} mm (the run ended before the projectile stopped)"
        line = f"depth D = {D * 1e3:.4g} mm, stopping time T = {T * 1e3:.4g} ms"
        if res.get("eq12_depth_m"):
            line += (f" ({D / res['eq12_depth_m']:.3f} of eq. 12, {T / res['eq13_stopping_time_s']:.3f} of "
                     f"eq. 13)")
        return line

    def write_outputs(self, sim, out_dir, summary: dict) -> None:
        """penetration.csv (t, intrusion), cumulated_volume.csv, axis_profile.csv and the PNGs (rank 0 only)."""
        from .penetration_plots import plot_run
        t, h, hg, vz = self.series()
        with open(out_dir / "penetration.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["t_since_contact_s", "depth_m", "depth_gravity_corrected_m", "velocity_up_m_s"])
            w.writerows(zip(t.tolist(), (-h).tolist(), (-hg).tolist(), vz.tolist()))
        with open(out_dir / "trajectory.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["t_s", "centre_height_m", "velocity_up_m_s"])
            w.writerows(self.rec)
        f = getattr(self, "_fields", None)
        if f is not None:
            with open(out_dir / "axis_profile.csv", "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(["depth_below_surface_m", "filling_factor"])
                w.writerows(f["profile"])
            with open(out_dir / "cumulated_volume.csv", "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(["filling_factor", "volume_above_phi_bead_volumes"])
                phis, cum = f["curve"]
                step = max(1, len(phis) // 2000)
                w.writerows(zip(phis[::step], cum[::step]))
        plot_run(out_dir, summary)
