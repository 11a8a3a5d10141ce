"""Bounce of a projectile off a wall or off another body (seed 5.1.1): restitution, contact time, compaction.

Against a wall, v_n(t) is the projectile's centre-of-mass velocity along the wall normal (positive away from the
wall, m/s), from exact sums rounded once (rank independent). Contact: some particle within h of the plane (it then
feels its mirror image, pair distance < 2 h).
Two bodies (`[diagnostics] target` names a body; needs effects.contact): v_n(t) is the relative centre-of-mass
velocity (v_projectile - v_target) along the axis on which their centres lie farthest apart at t = 0, positive
when they separate. Contact: some pair of particles of the two bodies within the kernel support 2 h (the exported
quantity `interface_pairs`, counted in the step's last evaluation); separated once no such pair is left.
Coefficient of restitution e = v_n(t_end) / |v_n(0)|: the lab's definition once `separated` (contact ended before
t_end); an aggregate that sticks oscillates about v_n = 0, and `max_rebound_velocity_m_s` (largest v_n) says how
far it came from bouncing. Compaction: largest filling factor reached, mass-mean and minimum filling factor at the
end, mass fraction compacted by more than 5 % (phi > 1.05 phi0); the PNG map is a central cut.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..physics import kernels
from ..effects import exports
from ..materials import EOS, EOS_KINDS
from ..physics import elastic_energy
from ..physics.strength import shear_modulus
from .bodies import Body
from .resumable import Resumable


#: the exported quantity (`mpisph.effects.exports`) that says when two bodies touch: a row's interface pairs
CONTACT = "interface_pairs"
FLUSH_STEPS = 32  # steps whose sums travel in one reduction (`Domain.exact_totals`); the results are the same


class Bounce(Resumable):
    """The bounce of seed 5.1.1, sampled every step. A step's sums are made on each rank at once and reduced with
    those of the next steps, FLUSH_STEPS at a time (and before `result` or a snapshot): one collective per
    FLUSH_STEPS steps, the same exact sums, so the same bits as a reduction per step."""

    #: the observable a study plots by default (its summary key)
    PRIMARY = "coefficient_of_restitution"
    RESUMED = ("axis", "sign", "v0", "e_kin0", "phi_start", "contact_start", "contact_end", "t", "vn", "phi_max",
               "e_el_max", "e_kin_end")

    def __init__(self, sim):
        cfg = sim.scene["diagnostics"]
        from ..errors import ConfigError
        self.body = Body(sim, cfg["projectile"])
        self.partner = None
        self.plane = 0.0
        self.reach = 0.5 * kernels.SUPPORT * sim.h_max  # a particle feels its mirror image once 2 d < 2 h
        if cfg["target"]:
            self.partner = Body(sim, cfg["target"])
            if self.partner.index == self.body.index:
                raise ConfigError(f"diagnostics.target = {cfg['target']!r}: the projectile itself; allowed another "
                                  f"body of the scene")
            if CONTACT not in exports.available(sim.pl):  # the count of interface pairs
                raise ConfigError(f"diagnostics.target = {cfg['target']!r}: a two-body bounce needs "
                                  f"effects.{exports.provider(CONTACT)} = true (its {CONTACT} say when the bodies "
                                  f"touch)")
            sep = self.body.state(sim)[0] - self.partner.state(sim)[0]
            self.axis = int(np.argmax(np.abs(sep)))
            self.sign = 1.0 if sep[self.axis] >= 0.0 else -1.0
        else:
            if not sim.scene["walls"]:
                raise ConfigError("diagnostics.kind = 'bounce': needs a [[walls]] target or diagnostics.target "
                                  "naming the other body")
            w = sim.scene["walls"][0]
            self.axis = "xyz".index(w["axis"])
            self.plane = w["position"]
            self.sign = 1.0 if w["side"] == "below" else -1.0
        self.contact_start = self.contact_end = None
        self.t, self.vn = [], []
        self.phi_max = 0.0
        p = sim.p
        sel = self.body.mask(p)
        if self.partner is not None:
            sel = sel | self.partner.mask(p)
        phi = p.rho[: p.n_local][sel] / sim.pl.table[p.mat[: p.n_local][sel], 1]
        self.phi_start = sim.domain.min(float(phi.min()) if len(phi) else 1.0)  # initial filling factor
        self.final = (np.zeros((0, p.dim)), np.zeros(0), np.zeros(0))
        # the elastic-energy bound needs the Sirono state (porosity) of every projectile particle
        mats = np.unique(p.mat[: p.n_local][sel])
        ok = {"rho0p", "K"} <= set(sim.pl.fields) and all(sim.pl.table[int(k), EOS] == EOS_KINDS["sirono"] for k in mats)
        self.track_energy = sim.domain.min(1.0 if ok else 0.0) > 0  # same decision on every rank
        self.e_el_max, self.e_kin_end, self.e_kin0 = 0.0, None, None
        self._pending = []  # (t, this rank's accumulators) of the steps not yet reduced
        partial, _ = self._partial(sim)
        v, energies, _ = self._state(sim.p.dim, sim.domain.exact_totals([partial])[0])
        self.v0 = v[self.axis] * self.sign
        if energies is not None:
            self.e_kin0 = energies[1]

    def update(self, sim):
        partial, phi_max = self._partial(sim)
        self.phi_max = max(self.phi_max, phi_max)
        self._pending.append((sim.t, partial))
        if len(self._pending) >= FLUSH_STEPS:
            self._flush(sim)

    def before_state(self, sim) -> None:
        self._flush(sim)
        self.phi_max = sim.domain.max(self.phi_max)  # the global maximum: a resume may use another rank count

    def _flush(self, sim) -> None:
        """Reduce the pending steps' sums (one collective) and take them in step order."""
        if not self._pending:
            return
        totals = sim.domain.exact_totals([a for _, a in self._pending])
        for (t, _), tot in zip(self._pending, totals):
            v, energies, touching = self._state(sim.p.dim, tot)
            if touching and self.contact_start is None:
                self.contact_start = t
            if not touching and self.contact_start is not None and self.contact_end is None:
                self.contact_end = t
            if touching:
                self.contact_end = None
            self.t.append(t)
            self.vn.append(v[self.axis] * self.sign)
            if energies is not None:
                self.e_el_max = max(self.e_el_max, energies[0])
                self.e_kin_end = energies[1]
        self._pending = []

    def _state(self, d: int, tot: np.ndarray):
        """(centre-of-mass velocity, (elastic, kinetic) energy in J or None, touching) from the sums `tot` of
        `_partial`. touching: some projectile particle is within `reach` of the wall plane (the count of such
        particles is a column of the same sum, exact)."""
        k = 2 + d + (2 if self.track_energy else 0)
        v = tot[1:1 + d] / tot[0]
        energies = tot[2 + d:k] if self.track_energy else None
        if self.partner is not None:  # the target's columns follow: relative velocity, energies of both
            v = v - tot[k + 1:k + 1 + d] / tot[k]
            if energies is not None:
                energies = energies + tot[k + 2 + d:2 * k]
        return v, energies, bool(tot[1 + d] > 0)

    def _partial(self, sim):
        """(this rank's exact accumulators of the projectile's columns (`_sample`), its largest filling factor)."""
        p, table = sim.p, sim.pl.table
        n = p.n_local
        empty = np.zeros(0)
        energy = self.track_energy
        touch = empty
        if self.partner is not None:
            touch = exports.values(CONTACT, sim.pl, sim.solver.last, n)
            touch = np.zeros(n) if touch is None else touch
        args = (p.x[:n], p.v[:n], p.m[:n], p.rho[:n], p.mat[:n], table[:, 1], self.axis, self.plane, self.sign,
                self.reach, touch, energy, p.K[:n] if energy else empty, p.rho0p[:n] if energy else empty,
                table, p.S[:n] if "S" in p else np.zeros((0, p.dim, p.dim)))
        cols, phi_max = _sample(p.gid[:n], self.body.first_gid, self.body.stop_gid, *args)
        if self.partner is not None:  # one block of columns per body, zeros elsewhere: still one exact sum
            cols_b, phi_b = _sample(p.gid[:n], self.partner.first_gid, self.partner.stop_gid, *args)
            k = cols.shape[1]
            both = np.zeros((len(cols) + len(cols_b), 2 * k))
            both[:len(cols), :k] = cols
            both[len(cols):, k:] = cols_b
            cols, phi_max = both, max(phi_max, phi_b)
        return sim.domain.exact_partial(cols), phi_max

    def contact_times(self, sim) -> tuple[float | None, float | None]:
        """(first contact, end of the last contact) in s, None where not yet; collective (reduces the pending
        steps' sums)."""
        self._flush(sim)
        return self.contact_start, self.contact_end

    def series(self) -> dict:
        """The time series sampled so far (bounce.csv's columns): t_s and v_normal_m_s, the projectile's
        centre-of-mass velocity along the normal (relative to the target body's, for two bodies; positive when
        they separate). The steps not yet reduced are not in it (`contact_times` or `result` reduces them)."""
        return {"t_s": np.array(self.t), "v_normal_m_s": np.array(self.vn)}

    def result(self, sim) -> dict:
        self._flush(sim)
        phi_max = sim.domain.max(self.phi_max)
        vn_end = self.vn[-1] if self.vn else self.v0
        g = sim.gather()  # collective; the root keeps the final state for the compaction map
        out = None
        if g is not None:
            sel = (g.gid >= self.body.first_gid) & (g.gid < self.body.stop_gid)
            if self.partner is not None:
                sel |= (g.gid >= self.partner.first_gid) & (g.gid < self.partner.stop_gid)
            phi = g.rho[sel] / sim.pl.table[g.mat[sel], 1]
            self.final = (g.x[sel], phi, g.h[sel])
            out = {"mean_filling_factor_end": float(np.sum(g.m[sel] * phi) / np.sum(g.m[sel])),
                   "compacted_mass_fraction": float(np.sum(g.m[sel][phi > 1.05 * self.phi_start])
                                                    / np.sum(g.m[sel])),
                   "min_filling_factor_end": float(phi.min()) if len(phi) else 0.0}
        out = sim.domain.bcast(out)
        status = "separated" if self.contact_end is not None else (
            "in contact" if self.contact_start is not None else "not touched yet")
        return {
            "impact_velocity_m_s": -self.v0,
            "rebound_velocity_m_s": vn_end,
            # e only once the bodies have separated (None before: a run cut short has no e yet)
            "coefficient_of_restitution": -vn_end / self.v0 if self.v0 != 0 and status == "separated" else None,
            "normal_velocity_ratio_end": -vn_end / self.v0 if self.v0 != 0 else None,  # -v_n / v0 at the end
            "restitution_status": status,
            "contact_started_s": self.contact_start,
            "contact_time_s": (self.contact_end - self.contact_start) if self.contact_end is not None
            and self.contact_start is not None else None,
            "separated": self.contact_end is not None,
            "max_rebound_velocity_m_s": max(self.vn) if self.vn else 0.0,  # largest centre-of-mass speed away
            "max_elastic_energy_fraction": self.e_el_max / self.e_kin0 if self.e_kin0 else None,
            "restitution_bound_from_elastic_energy": (self.e_el_max / self.e_kin0) ** 0.5 if self.e_kin0 else None,
            "kinetic_energy_fraction_end": self.e_kin_end / self.e_kin0 if self.e_kin0 and self.e_kin_end is not None
            else None,
            "initial_filling_factor": self.phi_start,
            "max_filling_factor": phi_max,
            **out,
        }

    @staticmethod
    def headline(res: dict) -> str:
        """The run's result in one line (printed at the end of a run)."""
        e, status = res["normal_velocity_ratio_end"], res["restitution_status"]
        if e is None:
            return "no approach: the projectile's initial normal velocity is 0"
        phi = f"max filling factor {res['max_filling_factor']:.3f}"
        if status == "separated":
            return f"bounced: e = {e:.3f}, contact time {res['contact_time_s'] * 1e3:.3g} ms, {phi}"
        if status == "in contact":
            return (f"not separated yet: still in contact since t = {res['contact_started_s']:.4g} s "
                    f"(v_n / v0 = {e:+.3f} now; e needs the run to go on until they separate), {phi}")
        return f"not touched yet (v_n / v0 = {e:+.3f}): the run ended before contact"

    def write_outputs(self, sim, out, res: dict) -> None:
        """bounce.csv (t, normal velocity of the centre of mass) and two PNGs: v_n(t)/v0 against the lab
        restitution ~0.2 (Blum & Muench 1993, seed 5.1.1), and the compaction map (filling factor on a cut
        through the centre, normal to the first horizontal axis)."""
        from ..csv_table import write_csv
        from ..plotting import pyplot
        write_csv(out / "bounce.csv", self.series(),
                  [f"scene {sim.scene['scene']['name']}: " + (
                      "centre-of-mass velocity along the wall normal (positive away from the wall)"
                      if self.partner is None else
                      f"relative centre-of-mass velocity of {self.body.name} and {self.partner.name} along "
                      f"{'xyz'[self.axis]} (positive when they separate)")])
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(6.0, 4.0))
        ax.plot(np.array(self.t) * 1e3, np.array(self.vn) / -self.v0, "-", label="SPH")
        ax.axhline(0.2, color="k", ls="--", lw=1, label="lab restitution ~0.2 (seed 5.1.1)")
        if self.contact_start is not None:
            ax.axvline(self.contact_start * 1e3, color="0.6", lw=0.8)
        if self.contact_end is not None:
            ax.axvline(self.contact_end * 1e3, color="0.6", lw=0.8)
        ax.set_xlabel("t [ms]")
        ax.set_ylabel("v_n / v0 (centre of mass)")
        e = res.get("coefficient_of_restitution")
        ax.set_title(f"{sim.scene['scene']['name']}: e = {e:.3f}" if e is not None else
                     f"{sim.scene['scene']['name']}: {res['restitution_status']}, no e yet")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "bounce_velocity.png", dpi=110)
        plt.close(fig)
        x, phi, h = self.final
        if len(x) and x.shape[1] == 3:
            cut = 0 if self.axis != 0 else 1
            dx = h.min() / sim.numerics["h_over_dx"]  # lattice spacing
            sel = np.abs(x[:, cut] - np.median(x[:, cut])) < 0.5 * dx + 1e-12
            other = [a for a in range(3) if a not in (cut, self.axis)][0]
            xs, zs, ph = x[sel, other], x[sel, self.axis], phi[sel]
        else:
            other = 0 if self.axis != 0 else 1
            xs, zs, ph = x[:, other], x[:, self.axis], phi
        fig, ax = plt.subplots(figsize=(5.2, 4.4))
        sc = ax.scatter(xs * 1e3, zs * 1e3, c=ph, s=8, cmap="viridis", vmin=self.phi_start,
                        vmax=max(self.phi_start * 1.01, float(ph.max()) if len(ph) else 1.0))
        fig.colorbar(sc, ax=ax, label="filling factor")
        ax.set_aspect("equal")
        ax.set_xlabel(f"{'xyz'[other]} [mm]")
        ax.set_ylabel(f"{'xyz'[self.axis]} [mm]")
        ax.set_title(f"compaction at t = {sim.t * 1e3:.2f} ms (central cut)")
        fig.tight_layout()
        fig.savefig(out / "bounce_compaction.png", dpi=110)
        plt.close(fig)


def compare_runs(run_dirs, png, labels=None) -> None:
    """One PNG of v_n(t)/v0 from the bounce.csv of several runs (e.g. a resolution study), with the lab ~0.2."""
    from pathlib import Path

    from ..plotting import pyplot
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for k, d in enumerate(run_dirs):
        d = Path(d)
        t, vn = np.loadtxt(d / "bounce.csv", delimiter=",", comments="#", skiprows=2, unpack=True)
        n = ""
        summary = d / "summary.json"
        if summary.is_file():
            import json
            n = f" ({json.loads(summary.read_text())['particles']} particles)"
        ax.plot(t * 1e3, vn / -vn[0], lw=1.2, label=(labels[k] if labels else d.name) + n)
    ax.axhline(0.2, color="k", ls="--", lw=1, label="lab restitution ~0.2 (seed 5.1.1)")
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.set_xlabel("t [ms]")
    ax.set_ylabel("v_n / v0 (centre of mass, + away from the wall)")
    ax.set_ylim(-1.05, 0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


@njit(cache=True)
def _sample(gid, first, stop, x, v, m, rho, mat, rho_s, axis, plane, sign, reach, touch, energy, K, rho0p, table,
            S):
    """The projectile's rows (first <= gid < stop) for one exact sum: m, m v (kg, kg m/s), touching
    (1 within `reach` of the plane; with a `touch` array, 1 where touch > 0: the row's interface pairs), then with
    `energy` the recoverable elastic energy V_i w(p_i, K_i, S_i, mu_i) of `mpisph.physics.elastic_energy`, with
    p_i = K_i (rho_i / rho0'_i - 1) the elastic pressure of the Sirono state (seed eq. 7) and mu_i the material's
    shear modulus, and the kinetic energy m v^2 / 2 (J); and the largest filling factor rho / rho_s of these rows
    (0 for none). The bound e^2 <= max E_el / E_kin(0) follows from the energy sums."""
    n, dim = x.shape
    k = 2 + dim + (2 if energy else 0)
    count = 0
    for i in range(n):
        if first <= gid[i] < stop:
            count += 1
    out = np.zeros((count, k))
    no_stress = np.zeros((0, 0))
    phi_max = 0.0
    r = 0
    for i in range(n):
        if not (first <= gid[i] < stop):
            continue
        mi = m[i]
        out[r, 0] = mi
        v2 = 0.0
        for a in range(dim):
            out[r, 1 + a] = mi * v[i, a]
            v2 += v[i, a] * v[i, a]
        if touch.shape[0] > 0:
            out[r, 1 + dim] = 1.0 if touch[i] > 0.0 else 0.0
        else:
            out[r, 1 + dim] = 1.0 if (x[i, axis] - plane) * sign < reach else 0.0
        phi_max = max(phi_max, rho[i] / rho_s[mat[i]])
        if energy:
            pel = K[i] * (rho[i] / rho0p[i] - 1.0)
            mu = shear_modulus(K[i], table[mat[i]])
            e = elastic_energy.density(pel, K[i], S[i] if S.shape[0] > 0 else no_stress, mu)
            out[r, 2 + dim] = mi / rho[i] * e
            out[r, 3 + dim] = 0.5 * mi * v2
        r += 1
    return out, phi_max
