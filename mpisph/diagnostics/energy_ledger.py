"""The energy ledger (`[diagnostics] energy_ledger = true`, beside any diagnostics kind): where the energy of a
run goes, step by step, in summary.json ("energy_ledger") and energy.csv. docs/PHYSICS.md, "The energy ledger".

State energies, summed over the particles after each step (J; J/m in 2D):
- kinetic K = sum m v^2 / 2;
- elastic E_el = sum V w(p, K, S, mu), the energy the elastic branch gives back on unloading
  (`mpisph.physics.elastic_energy`; its bulk part E_bulk and shear part E_shear apart);
- gravity E_grav = -sum m g . x (with effects.gravity).
Work, integrated over the steps from the power meter of the pair loop (`mpisph.solver.power_meter`): dt times
the power of the step's second evaluation, the one the predictor-corrector step advances with; with the leapfrog,
dt times the power at the step's mean velocity (v_n + v_(n+1))/2 (the forces of its one evaluation, the work on
the material the mean of that evaluation's (v_n) and the strain pass's (v_(n+1))), which makes the kinetic
energy's change the forces' work exactly, so that its time-integration error shows in the dissipation entries
(what the material received against its elastic energy) instead:
- W_bulk, W_shear: the work done on the material by the pressure and by the deviatoric stress;
- the work of each momentum term: pressure, solid_stress, viscosity, the interface term, ...;
- W_forces: the work of all accelerations.
The ledger's entries then are
- dissipated in compaction and tensile flow D_bulk = W_bulk - (E_bulk - E_bulk(0)): the work the pressure did
  that the elastic branch does not give back (the Sirono flow; a damaged particle's share is in it);
- dissipated in shear flow D_shear = W_shear - (E_shear - E_shear(0)) (von Mises);
- with the damage effect, the damage's share of D_bulk + D_shear apart: dissipated in tension by the crack bands
  D_damage = sum of the particles' damage_energy and by the interface bands D_bond = sum of bond_energy (what
  the damage effect tallies at each commit, V times the tensile work of the step: `damage.tally_tensile_energy`),
  and the rest, compaction and shear flow, D_bulk + D_shear - D_damage - D_bond;
- dissipated by artificial viscosity D_visc = -W_viscosity;
- dissipated by wall friction D_fric: what the Coulomb friction of `mpisph.solver.walls` takes from the kinetic
  energy after each step (its own channel, "friction");
- interface energy U = -W_interface (the surface attraction is conservative: its force is the gradient of U;
  U is counted from its value at the start, 0 where the bodies start apart);
- residual R = K + E_el + E_grav + U + D_bulk + D_shear + D_visc + D_fric - (K + E_el + E_grav)(0), which a closed ledger
  keeps near 0. Since E_el drops out of R, R does not depend on the elastic energy's definition; it is the sum of
  four parts, each reported:
  - integration: (K - K(0)) - W_forces + D_fric, the time integration's share (second order in dt);
  - stress mismatch: W_pressure + W_solid_stress + W_bulk + W_shear, the work of the stress forces that the
    material did not receive (0 to round-off for the energy-conjugate pair form; a correction of the gradient
    alone, a contact gate that lets a pair compress without pushing, and wall images put energy here);
  - other forces: the work of the remaining pair terms (artificial stress);
  - body forces: W_forces minus the pair terms' work, plus E_grav - E_grav(0) (gravity's work against its
    potential: ~0).
The fractions divide by the initial kinetic plus elastic energy. All sums are exact and rounded once per step
(`Domain.exact_totals`): the same bits on any rank count. Not metered (the scene checks refuse them): rigid
bodies, whose motion is projected after the rates. The leapfrog's first half step of rho and S
(its staggered start, before any contact in a collision scene) is not counted.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .. import materials as MT
from ..effects.damage import TALLY_FIELDS
from ..physics import elastic_energy
from ..physics.eos import bulk_stiffness
from ..physics.strength import shear_modulus
from .resumable import Resumable

FLUSH_STEPS = 32  # steps whose sums travel in one reduction (as `mpisph.diagnostics.bounce`): the same results
STRESS = ("pressure", "solid_stress")  # the channels of the stress forces (`mpisph.solver.power_meter`)
STATE = ("kinetic", "bulk", "shear", "gravity")  # state columns (`state_columns`)


@njit(cache=True)
def state_columns(m, v, x, rho, mat, table, K, rho0p, S, g):
    """Per row (n, 4): kinetic m v^2/2, bulk and shear elastic energy V w_bulk, V w_shear, and gravity's potential
    -m g . x (J). K, rho0p: the Sirono state (empty arrays without porosity); S (0, d, d) without solid stress."""
    n, dim = x.shape
    out = np.zeros((n, 4))
    for i in range(n):
        row = table[mat[i]]
        kind = row[MT.EOS]
        v2 = 0.0
        gx = 0.0
        for a in range(dim):
            v2 += v[i, a] * v[i, a]
            gx += g[a] * x[i, a]
        out[i, 0] = 0.5 * m[i] * v2
        out[i, 3] = -m[i] * gx
        vol = m[i] / rho[i]
        if kind == 2.0:  # Sirono: the elastic branch of the particle's state (seed eq. 7)
            k_i = K[i]
            wb = elastic_energy.bulk_density(k_i * (rho[i] / rho0p[i] - 1.0), k_i)
        elif kind == 1.0 and row[MT.N_MURN] != 1.0:
            k_i = 0.0
            wb = elastic_energy.murnaghan_bulk_density(rho[i], row[MT.RHO0], row[MT.K0], row[MT.N_MURN])
        else:  # linear (or Murnaghan with n = 1, which is linear)
            k_i = 0.0
            wb = elastic_energy.bulk_density(row[MT.K0] * (rho[i] / row[MT.RHO0] - 1.0), row[MT.K0])
        out[i, 1] = vol * wb
        if S.shape[0] > 0:
            mu = shear_modulus(bulk_stiffness(rho[i], k_i, row), row)
            out[i, 2] = vol * elastic_energy.shear_density(S[i], mu)
    return out


class EnergyLedger(Resumable):
    """The ledger of the module docstring, sampled after every step; reduced FLUSH_STEPS steps at a time."""

    RESUMED = ("initial", "work", "rows")

    def __init__(self, sim):
        # the friction at walls changes velocities after the step: its energy per row is a channel of its own
        self.friction = bool(sim.ledger_friction)
        self.channels = tuple(sim.solver.loops.channels) + (("friction",) if self.friction else ())
        dim = sim.scene["scene"]["dim"]
        self.g = np.asarray(sim.scene["gravity"]["g"], dtype=float) if sim.scene["effects"]["gravity"] else \
            np.zeros(dim)
        # the damage effect's per-particle energies dissipated in tension (J, option "ledger"), summed as state
        # columns where the particles carry them
        self.tallies = tuple(f for f in TALLY_FIELDS if f in sim.p)
        self.ns = len(STATE) + len(self.tallies)  # state columns of a row, after t
        self.work = [0.0] * len(self.channels)  # J, per channel
        self.rows = []  # per step: t, then the state columns, then the work per channel
        self._pending = []
        self.initial = [float(x) for x in sim.domain.exact_totals([self._state_partial(sim)])[0]]

    def _state(self, sim) -> np.ndarray:
        p = sim.p
        n = p.n_local
        empty = np.zeros(0)
        K = p.K[:n] if "K" in p else empty
        rho0p = p.rho0p[:n] if "rho0p" in p else empty
        S = p.S[:n] if "S" in p else np.zeros((0, p.dim, p.dim))
        cols = state_columns(p.m[:n], p.v[:n], p.x[:n], p.rho[:n], p.mat[:n], sim.pl.table, K, rho0p, S, self.g)
        if not self.tallies:
            return cols
        return np.concatenate([cols] + [p.arrays[f][:n, None] for f in self.tallies], axis=1)

    def _state_partial(self, sim):
        return sim.domain.exact_partial(self._state(sim))

    def update(self, sim):
        power = self._power(sim)
        if self.friction:
            n = sim.p.n_local
            fr = sim.friction_energy if sim.friction_energy is not None else np.zeros(n)
            power = np.concatenate([power, (fr / sim.dt)[:, None]], axis=1)  # times dt in the flush: the energy
        cols = np.concatenate([self._state(sim), power], axis=1)
        self._pending.append((sim.t, sim.dt, sim.domain.exact_partial(cols)))
        if len(self._pending) >= FLUSH_STEPS:
            self._flush(sim)

    def _power(self, sim) -> np.ndarray:
        """The step's power per row and channel (W): the predictor-corrector's second evaluation as the meter
        took it; for the leapfrog, at the step's mean velocity v = (v_n + v_(n+1))/2 (module docstring)."""
        k = sim.last_rates
        if sim.scene["numerics"]["integrator"] != "leapfrog":
            return k.power
        p, dt = sim.p, sim.dt
        n = p.n_local
        m = p.m[:n]
        vbar = p.v[:n] - 0.5 * dt * k.dvdt  # v_(n+1) - dt/2 a = (v_n + v_(n+1))/2
        power = np.empty_like(k.power)
        power[:, 3:] = m[:, None] * np.einsum("ica,ia->ic", k.channel_acc[:, 3:], vbar)
        power[:, 0] = m * np.einsum("ia,ia->i", k.dvdt, vbar)
        bulk, shear = sim.solver.last.strain_material  # with v_(n+1); the evaluation's with v_n
        power[:, 1] = 0.5 * (k.power[:, 1] + bulk)
        power[:, 2] = 0.5 * (k.power[:, 2] + shear)
        return power

    def before_state(self, sim) -> None:
        self._flush(sim)

    def _flush(self, sim) -> None:
        if not self._pending:
            return
        totals = sim.domain.exact_totals([a for _, _, a in self._pending])
        ns = self.ns
        for (t, dt, _), tot in zip(self._pending, totals):
            self.work = [w + dt * float(pw) for w, pw in zip(self.work, tot[ns:])]
            self.rows.append([t, *(float(x) for x in tot[:ns]), *self.work])
        self._pending = []

    def entries(self, row) -> dict:
        """The ledger's entries (J) from one stored row (t, state, work): the module docstring's names."""
        ns = self.ns
        k, eb, es, eg = row[1:1 + len(STATE)]
        tally = dict(zip(self.tallies, row[1 + len(STATE):1 + ns]))
        w = dict(zip(self.channels, row[1 + ns:]))
        k0, eb0, es0, eg0 = self.initial[:len(STATE)]
        tally0 = dict(zip(self.tallies, self.initial[len(STATE):]))
        visc = w.get("viscosity", 0.0)
        inter = sum((v for c, v in w.items() if c.endswith(".interface")), 0.0)
        stress = sum((w.get(c, 0.0) for c in STRESS), 0.0)
        fric = w.get("friction", 0.0)
        pairs = [c for c in self.channels if c not in ("forces", "bulk", "shear", "friction")]
        other = sum((w[c] for c in pairs if c not in STRESS and c != "viscosity" and not c.endswith(".interface")),
                    0.0)
        parts = {
            "integration_J": (k - k0) - w["forces"] - fric,
            "stress_mismatch_J": stress + w["bulk"] + w["shear"],
            "other_forces_J": other,
            "body_forces_J": w["forces"] - sum(w[c] for c in pairs) + (eg - eg0),
        }
        out = {
            "kinetic_J": k, "elastic_J": eb + es, "elastic_bulk_J": eb, "elastic_shear_J": es, "gravity_J": eg,
            "interface_J": -inter,
            "dissipated_compaction_J": w["bulk"] - (eb - eb0),
            "dissipated_shear_flow_J": w["shear"] - (es - es0),
            "dissipated_viscous_J": -visc,
            "dissipated_friction_J": -fric,
        }
        out["residual_J"] = (k + eb + es + eg - inter + out["dissipated_compaction_J"] + out["dissipated_shear_flow_J"]
                             + out["dissipated_viscous_J"] + out["dissipated_friction_J"] - (k0 + eb0 + es0 + eg0))
        if self.tallies:  # the damage's share of the two plastic entries, apart
            out["dissipated_damage_J"] = tally["damage_energy"] - tally0["damage_energy"]
            if "bond_energy" in tally:
                out["dissipated_bond_J"] = tally["bond_energy"] - tally0["bond_energy"]
            plastic = out["dissipated_compaction_J"] + out["dissipated_shear_flow_J"]
            out["dissipated_compaction_shear_flow_J"] = (plastic - out["dissipated_damage_J"]
                                                         - out.get("dissipated_bond_J", 0.0))
        return {**out, "residual_parts": parts}

    def scale(self) -> float:
        """The energy the fractions divide by: the initial kinetic plus elastic energy (J)."""
        k0, eb0, es0 = self.initial[:3]
        return k0 + eb0 + es0

    def result(self, sim) -> dict:
        self._flush(sim)
        row = self.rows[-1] if self.rows else [0.0, *self.initial, *self.work]
        e = self.entries(row)
        s = self.scale()
        frac = (lambda x: x / s) if s > 0 else (lambda x: None)
        return {
            "initial_kinetic_J": self.initial[0],
            "initial_elastic_J": self.initial[1] + self.initial[2],
            **{k: v for k, v in e.items() if k != "residual_parts"},
            "residual_fraction": frac(e["residual_J"]),
            "residual_parts_J": e["residual_parts"],
            "residual_parts_fraction": {k: frac(v) for k, v in e["residual_parts"].items()},
            "work_by_channel_J": dict(zip(self.channels, row[1 + self.ns:])),
        }

    def series(self) -> dict:
        """energy.csv's columns: t_s and the entries (J) after each step."""
        if not self.rows:
            return {}
        cols = {"t_s": np.array([r[0] for r in self.rows])}
        for r in self.rows:
            for k, v in self.entries(r).items():
                if k == "residual_parts":
                    for kk, vv in v.items():
                        cols.setdefault(kk, []).append(vv)
                else:
                    cols.setdefault(k, []).append(v)
        return {k: np.asarray(v) for k, v in cols.items()}

    def write_outputs(self, out) -> None:
        """energy.csv beside summary.json, and energy.png: the entries stacked over time as fractions of the
        initial kinetic plus elastic energy, with the residual apart (rank 0)."""
        from ..csv_table import write_csv
        cols = self.series()
        write_csv(out / "energy.csv", cols,
                  comments=("energy ledger (J; J/m in 2D) after each step: docs/PHYSICS.md, 'The energy ledger'",))
        if cols and self.scale() > 0:
            plot(cols, self.scale(), out / "energy.png")


def plotted(cols: dict) -> tuple:
    """The stacked entries of energy.png present in `cols`: with the damage tallies, the damage's share apart
    from compaction and shear flow."""
    if "dissipated_damage_J" not in cols:
        return PLOTTED
    split = (("dissipated_compaction_shear_flow_J", "dissipated: compaction, shear flow"),
             ("dissipated_damage_J", "dissipated: tensile damage"),
             ("dissipated_bond_J", "dissipated: interface bonds"))
    out = []
    for key, lab in PLOTTED:
        if key == "dissipated_compaction_J":
            out += [e for e in split if e[0] in cols]
        elif key != "dissipated_shear_flow_J":
            out.append((key, lab))
    return tuple(out)


#: the stacked entries of energy.png (energy.csv's columns) and their labels
PLOTTED = (("kinetic_J", "kinetic"), ("elastic_J", "elastic"), ("interface_J", "interface"),
           ("dissipated_compaction_J", "dissipated: compaction, tensile flow"),
           ("dissipated_shear_flow_J", "dissipated: shear flow"), ("dissipated_viscous_J", "dissipated: viscosity"),
           ("dissipated_friction_J", "dissipated: wall friction"))


def plot(cols: dict, scale: float, png) -> None:
    """The ledger's entries over time, stacked, as fractions of `scale` (J); the residual as a line."""
    from ..plotting import pyplot
    plt = pyplot()
    t = cols["t_s"] * 1e3
    fig, ax = plt.subplots(figsize=(7, 4))
    shown = plotted(cols)
    ax.stackplot(t, *[cols[k] / scale for k, _ in shown], labels=[lab for _, lab in shown], alpha=0.8)
    ax.plot(t, cols["residual_J"] / scale, "k--", label="residual (of which: stress mismatch, integration, ...)")
    ax.set_xlabel("t (ms)")
    ax.set_ylabel("energy / initial kinetic + elastic")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)
