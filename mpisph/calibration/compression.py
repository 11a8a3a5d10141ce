"""Quasi-static compression of a porous box under an imposed affine velocity field (docs/PHYSICS.md, check 2).

Two load paths, both imposed on *every* particle after each step (and before the first), so that positions
follow from the integrator and the constitutive response is read from the committed state:
- isotropic:      v = -edot (x - x_c), x_c the initial box centre; volumetric strain rate -3 edot (1/s);
- uniaxial strain: v_z = -edot (z - z0), v_x = v_y = 0 (laterally confined), z0 the initial bottom layer;
  z is the last axis (y in 2D).
Read-out over *interior* particles (whose kernel support 2h lies inside the current outermost particle layer,
so their sums are complete): volume-weighted mean pressure p (Pa, compression positive) from the committed
Sirono state (`eos.pressure`), filling factor phi = <rho>/rho_s with <rho> = sum m / sum V (bulk density),
and for the uniaxial path the axial stress p - S_zz (Pa, compression positive) and its deviatoric part -S_zz.
The Sirono model is rate independent: edot only sets the step count and the strain increment per step; it is
kept quasi-static in the sense that the box faces move at a small Mach number edot L/2 / c_P(phi0).
The reference is seed Table 1 (eq. 9, the Fermi fit phi(p), and its inverse eq. 10 Sigma(phi)), read from
the CSV of the lab data at run time.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

from .. import REFERENCE_DATA
from ..physics import kernels
from ..errors import ConfigError
from ..materials import RHO0
from ..physics.eos import p_wave_speed, pressure
from ..physics.strength import compressive_strength, shear_strength
from ..solver.simulation import Simulation
from ..solver.stop import When

MODES = ("isotropic", "uniaxial")
#: default location of the seed Table 1 parameters (curve, phi1, phi2, pm_kPa, Delta_dex)
REFERENCE_CURVES = REFERENCE_DATA / "compression_curves.csv"


# ---- seed Table 1 ------------------------------------------------------------------------------------------
def read_table1(path: str | Path = REFERENCE_CURVES) -> dict[str, tuple[float, float, float, float]]:
    """Curves of seed Table 1 from the reference CSV: name -> (phi1, phi2, pm in Pa, Delta in dex)."""
    path = Path(path)
    try:
        lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    except FileNotFoundError:
        raise ConfigError(f"--reference {str(path)!r}: file not found (the seed Table 1 CSV)") from None
    curves = {}
    for row in csv.DictReader(lines):
        try:
            curves[row["curve"]] = (float(row["phi1"]), float(row["phi2"]), 1.0e3 * float(row["pm_kPa"]),
                                    float(row["Delta_dex"]))
        except (KeyError, TypeError, ValueError):
            raise ConfigError(f"{path}: expected columns curve,phi1,phi2,pm_kPa,Delta_dex, got row {row}") from None
    if not curves:
        raise ConfigError(f"{path}: no curve rows")
    return curves


def fermi_phi(p, phi1: float, phi2: float, pm: float, delta: float):
    """Seed eq. 9: phi(p) = phi2 - (phi2 - phi1) / (exp((lg p - lg pm)/Delta) + 1); p in Pa."""
    p = np.asarray(p, dtype=float)
    return phi2 - (phi2 - phi1) / (np.exp((np.log10(p) - math.log10(pm)) / delta) + 1.0)


def fermi_sigma(phi, phi1: float, phi2: float, pm: float, delta: float):
    """Seed eq. 10 (inverse of eq. 9): Sigma(phi) = pm ((phi2 - phi1)/(phi2 - phi) - 1)^(Delta ln 10), Pa."""
    phi = np.asarray(phi, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = (phi2 - phi1) / (phi2 - phi) - 1.0
        return np.where((phi > phi1) & (phi < phi2), pm * np.abs(x) ** (delta * math.log(10.0)), np.nan)


def max_phi_deviation(phi_sim, p_sim, curve: tuple[float, float, float, float], p_lo: float = 1.0e2,
                      p_hi: float = 1.0e5) -> tuple[float, float]:
    """Largest |phi_sim - phi_fit(p_sim)| over p_lo <= p_sim <= p_hi, and the p (Pa) where it occurs."""
    phi_sim = np.asarray(phi_sim, dtype=float)
    p_sim = np.asarray(p_sim, dtype=float)
    sel = (p_sim >= p_lo) & (p_sim <= p_hi)
    if not sel.any():
        raise ValueError(f"no simulated point with {p_lo:g} <= p <= {p_hi:g} Pa (largest p {p_sim.max():.3g} Pa)")
    dev = np.abs(phi_sim[sel] - fermi_phi(p_sim[sel], *curve))
    k = int(np.argmax(dev))
    return float(dev[k]), float(p_sim[sel][k])


# ---- per-particle state of the committed step -----------------------------------------------------------
@njit  # not cached on its own file: it inlines eos/strength functions
def particle_state(n, mat, rho, rho0p, K, S, table, dim):
    """Per particle (rows 0..n-1): p (Pa), Sigma(phi) (Pa), Y(phi) (Pa), sqrt(3 J2) (Pa), c_P (m/s)."""
    p = np.empty(n)
    sig = np.empty(n)
    y = np.empty(n)
    vm = np.empty(n)
    c = np.empty(n)
    for i in range(n):
        row = table[mat[i]]
        phi = rho[i] / row[RHO0]
        p[i] = pressure(rho[i], rho0p[i], K[i], row)
        sig[i] = compressive_strength(phi, row)
        y[i] = shear_strength(phi, row)
        s = 0.0
        for a in range(dim):
            for b in range(dim):
                s += S[i, a, b] * S[i, a, b]
        vm[i] = math.sqrt(1.5 * s)  # sqrt(3 J2), J2 = S:S/2
        c[i] = p_wave_speed(rho[i], K[i], row, dim, True)
    return p, sig, y, vm, c


def interior_mask(x: np.ndarray, h: np.ndarray, factor: float = 1.0) -> np.ndarray:
    """Particles farther than factor * 2h from every face of the current bounding box of all particles."""
    lo = x.min(axis=0)
    hi = x.max(axis=0)
    margin = (factor * kernels.SUPPORT * h)[:, None]
    return np.all((x - lo > margin) & (hi - x > margin), axis=1)


def check_box_scene(scene: dict) -> tuple[str, dict]:
    """The single box body of a calibration scene and its Sirono material (ConfigError otherwise)."""
    bodies = scene["bodies"]
    if len(bodies) != 1 or bodies[0]["shape"] not in ("box", "rectangle"):
        raise ConfigError(f"bodies = {[b['name'] for b in bodies]}: a calibration scene needs exactly one body "
                          "of shape box (3D) or rectangle (2D)")
    name = bodies[0]["material"]
    mat = scene["materials"][name]
    if mat["eos"] != "sirono":
        raise ConfigError(f"materials.{name}.eos = {mat['eos']!r}: calibration needs eos = 'sirono'")
    if scene["walls"]:
        raise ConfigError("walls: a calibration scene imposes all velocities itself; remove the [[walls]]")
    if scene["effects"]["gravity"]:
        raise ConfigError("effects.gravity = true: calibration scenes run without gravity")
    return name, mat


# ---- the runs ---------------------------------------------------------------------------------------------
@dataclass
class CompressionResult:
    """Time series of one compression run (interior means, SI units); `steps` is the step count recorded."""

    mode: str
    strain_rate: float  # edot, 1/s
    n_particles: int
    columns: dict[str, list] = field(default_factory=dict)
    safeguards: dict | None = None  # event counts by name (Simulation.count)
    steps: int = 0

    def add(self, **values) -> None:
        for k, v in values.items():
            self.columns.setdefault(k, []).append(v)

    def array(self, name: str) -> np.ndarray:
        return np.asarray(self.columns[name], dtype=float)


def default_strain_rate(sim: Simulation, mode: str, mach: float) -> float:
    """edot (1/s) at which the fastest face moves at `mach` times the initial P-wave speed."""
    p = sim.p
    ext = p.x.max(axis=0) - p.x.min(axis=0)
    *_, c = particle_state(len(p), p.mat, p.rho, p.rho0p, p.K, p.S, sim.pl.table, p.dim)
    reach = 0.5 * ext.max() if mode == "isotropic" else ext[-1]  # largest |x - x_c| or z - z0
    return mach * float(c.min()) / reach


def run_compression(scene: dict, mode: str = "isotropic", strain_rate: float | None = None, mach: float = 0.05,
                    phi_end: float = 0.57, p_end: float = math.inf, max_steps: int = 100_000,
                    record_every: int = 1, interior_factor: float = 1.0) -> CompressionResult:
    """Compress the scene's porous box along `mode` until the interior filling factor reaches `phi_end` or the
    interior mean pressure reaches `p_end` (Pa), or after `max_steps` steps.

    strain_rate: edot (1/s); None takes `default_strain_rate(sim, mode, mach)`. Recorded every `record_every`
    steps: t (s), phi, phi_kinematic (from the deformation of the initially interior particles), p_mean,
    p_min, p_max (Pa), sigma_of_mean_phi (Pa, the material's Sigma at the mean phi), axial, deviatoric,
    szz_max (largest interior S_zz), y_of_mean_phi (Pa), vm_over_y_max (largest sqrt(3 J2)/Y of all particles),
    vm_over_y_interior_min, n_interior.
    """
    if mode not in MODES:
        raise ConfigError(f"mode = {mode!r}: allowed {', '.join(MODES)}")
    _, mat = check_box_scene(scene)
    if not scene["effects"]["solid_stress"]:
        raise ConfigError("effects.solid_stress = false: the compression runs read the deviator S; set it true")
    if record_every < 1:
        raise ValueError(f"record_every = {record_every!r}: must be >= 1")
    sim = Simulation(scene)
    p = sim.p
    dim = p.dim
    table = sim.pl.table
    rho_s = mat["rho_s"]
    edot = default_strain_rate(sim, mode, mach) if strain_rate is None else float(strain_rate)
    if not edot > 0:
        raise ConfigError(f"strain_rate = {edot!r}: must be > 0 (1/s)")
    x_c = 0.5 * (p.x.min(axis=0) + p.x.max(axis=0))
    z0 = float(p.x[:, -1].min())
    core_gid = p.gid[interior_mask(p.x, p.h, interior_factor)]
    core_ext0 = np.ptp(p.x[np.isin(p.gid, core_gid)], axis=0)
    phi0 = float(np.sum(p.m) / np.sum(p.m / p.rho)) / rho_s
    res = CompressionResult(mode, edot, len(p), safeguards=sirono_counts(sim))

    def impose():
        q = sim.p
        if mode == "isotropic":
            q.v[:] = -edot * (q.x - x_c)
        else:
            q.v[:] = 0.0
            q.v[:, -1] = -edot * (q.x[:, -1] - z0)

    def record() -> tuple[float, float]:
        q = sim.p
        n = q.n_local
        pr, sig, y, vm, _ = particle_state(n, q.mat, q.rho, q.rho0p, q.K, q.S, table, dim)
        inner = interior_mask(q.x[:n], q.h[:n], interior_factor)
        if not inner.any():
            raise ValueError(f"step {sim.step}: no interior particle left (box too small for its smoothing length)")
        vol = q.m[:n][inner] / q.rho[:n][inner]
        phi = float(np.sum(q.m[:n][inner]) / np.sum(vol)) / rho_s
        pm = float(np.sum(vol * pr[inner]) / np.sum(vol))
        szz = q.S[:n, -1, -1][inner]
        ext = np.ptp(q.x[np.isin(q.gid[:n], core_gid)], axis=0)
        phi_kin = phi0 / float(np.prod(ext / core_ext0))
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(np.isfinite(y), vm / y, 0.0)
        res.add(t=sim.t, step=sim.step, phi=phi, phi_kinematic=phi_kin, p_mean=pm, p_min=float(pr[inner].min()),
                p_max=float(pr[inner].max()),
                sigma_of_mean_phi=float(compressive_strength(phi, table[q.mat[0]])),
                axial=float(np.sum(vol * (pr[inner] - szz)) / np.sum(vol)),
                deviatoric=float(np.sum(vol * -szz) / np.sum(vol)), szz_max=float(szz.max()),
                y_of_mean_phi=float(shear_strength(phi, table[q.mat[0]])),
                vm_over_y_max=float(ratio.max()), vm_over_y_interior_min=float(ratio[inner].min()),
                n_interior=int(inner.sum()))
        return phi, pm

    impose()
    last = {"phi_p": record()}

    def step(s):
        impose()
        if s.step % record_every == 0:
            last["phi_p"] = record()

    def compressed(s):
        phi, pm = last["phi_p"]
        return phi >= phi_end or pm >= p_end

    if not compressed(sim):
        sim.run(t_end=math.inf, max_steps=max_steps, callback=step, stop=When(compressed, name="compressed"))
    if sim.step % record_every:
        record()
    res.steps = sim.step
    return res


def sirono_counts(sim) -> dict:
    """The Sirono safeguard counts of this (serial) run, by name."""
    return {k: sim.count(k) for k in ("sirono_compressive_flow", "sirono_tensile_flow", "density_floor_clamps",
                                      "at_phi2")}
