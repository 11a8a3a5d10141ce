"""A porous bar pulled apart at its ends: failure stress against the tensile strength T(phi) of seed eq. 8.

The scene's single box body is the bar, long along its last axis z. The `grip_layers` lattice layers at each
end are grips: after each step (and before the first) their axial velocity is set to +-edot L0/2 (L0 the
initial grip-to-grip length, edot the nominal strain rate in 1/s); their lateral velocities and all other
particles are free. At t = 0 the whole bar gets the homogeneous elastic uniaxial-stress velocity field
v = edot (-nu (x - x_c), -nu (y - y_c), z - z_c), nu = (3K - 2mu)/(2(3K + mu)) the Poisson ratio of the
initial moduli, so the bar starts in uniform extension and no loading wave runs through it.

Measured per step: the bar tension from the grips, F = (sum_bottom m a_z - sum_top m a_z)/2 with a the SPH
acceleration of the step's final stage (N; the force the bar exerts on each grip), the engineering stress
F / A0 (Pa, tension positive, A0 = initial cross-section), the smallest filling factor and whether the bar has
separated (some plane normal to z with no particle pair across it within the kernel support 2h).

Prediction for a free bar (uniaxial stress sigma, p = -sigma/3, sqrt(3 J2) = sigma): it fails at
sigma_f = min(Y(phi), 3 |T(phi)|) — in shear (von Mises) when Y < 3|T|, otherwise when p reaches T (the
Sirono tensile branch). With Y = |T| (shear_model 'tensile') sigma_f = |T(phi)|; with the calibrated
Y = sqrt(Sigma |T|) a free bar fails at Y, well below |T|.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..physics import kernels
from ..errors import ConfigError
from ..physics.strength import shear_strength, tensile_strength
from ..solver.simulation import Simulation
from ..solver.stop import When
from .compression import check_box_scene, particle_state, sirono_counts


def bar_prediction(row: np.ndarray, phi: float) -> dict[str, float]:
    """|T(phi)|, Y(phi) and the failure stress min(Y, 3|T|) (Pa) of a free bar of material table row `row`."""
    t_abs = -float(tensile_strength(phi, row))
    y = float(shear_strength(phi, row))
    return {"T_abs": t_abs, "Y": y, "sigma_f": min(y, 3.0 * t_abs)}


def poisson_ratio(K: float, mu: float) -> float:
    """nu = (3K - 2mu) / (2 (3K + mu)) of an isotropic elastic solid (3D)."""
    return (3.0 * K - 2.0 * mu) / (2.0 * (3.0 * K + mu))


@dataclass
class TensionResult:
    """Time series of the pull test and its summary (SI units)."""

    strain_rate: float  # nominal edot, 1/s
    n_particles: int
    area0: float  # m^2, initial lattice cross-section n_cross dx^2
    phi0: float
    prediction: dict[str, float]
    columns: dict[str, list] = field(default_factory=dict)
    peak_stress: float = 0.0  # Pa
    strain_at_peak: float = 0.0
    separated: bool = False
    strain_at_separation: float = math.nan
    steps: int = 0
    safeguards: dict | None = None  # event counts by name (Simulation.count)

    def add(self, **values) -> None:
        for k, v in values.items():
            self.columns.setdefault(k, []).append(v)

    def array(self, name: str) -> np.ndarray:
        return np.asarray(self.columns[name], dtype=float)


def _layers(z: np.ndarray, spacing: float) -> np.ndarray:
    """Lattice layer index along z of each particle (0 = bottom)."""
    return np.rint((z - z.min()) / spacing).astype(np.int64)


def separated(z: np.ndarray, reach: float) -> bool:
    """True when consecutive sorted z values are more than `reach` apart somewhere (no pair across)."""
    zs = np.sort(z)
    return bool(np.any(np.diff(zs) > reach))


def run_tension(scene: dict, strain_rate: float = 100.0, grip_layers: int = 2, strain_end: float = 0.5,
                stop_drop: float | None = None, max_steps: int = 1_000_000, record_every: int = 1) -> TensionResult:
    """Pull the scene's bar until it separates, or the engineering strain reaches `strain_end`, or (when
    `stop_drop` is given) the stress has fallen below stop_drop x its peak, or after `max_steps` steps.

    Recorded every `record_every` steps: t (s), strain (engineering, grip to grip), stress (Pa, from the
    grips), stress_top, stress_bottom (Pa), stress_mid (Pa, volume mean of -p + S_zz over the middle layer),
    phi_min, phi_mid (filling factors), necking (narrowest lateral extent / initial).
    """
    _, mat = check_box_scene(scene)
    if scene["scene"]["dim"] != 3:
        raise ConfigError(f"scene.dim = {scene['scene']['dim']!r}: the tension bar is 3D (its failure prediction "
                          "min(Y, 3|T|) is the 3D uniaxial-stress one)")
    if not scene["effects"]["solid_stress"]:
        raise ConfigError("effects.solid_stress = false: a tension bar needs solid stress")
    if not isinstance(grip_layers, int) or grip_layers < 1:
        raise ValueError(f"grip_layers = {grip_layers!r}: must be an integer >= 1")
    if not strain_rate > 0:
        raise ConfigError(f"strain_rate = {strain_rate!r}: must be > 0 (1/s)")
    body = scene["bodies"][0]
    dx = body["spacing"]
    sim = Simulation(scene)
    p = sim.p
    dim = p.dim
    table = sim.pl.table
    row = table[p.mat[0]]
    rho_s = mat["rho_s"]
    layer = _layers(p.x[:, -1], dx)
    n_layers = int(layer.max()) + 1
    if n_layers < 2 * grip_layers + 3:
        raise ConfigError(f"bodies.{body['name']}.size = {body['size']}: {n_layers} layers along z, need at least "
                          f"{2 * grip_layers + 3} for {grip_layers} grip layers at each end")
    by_gid = dict(zip(p.gid.tolist(), layer.tolist()))
    length0 = float(np.mean(p.x[layer >= n_layers - grip_layers, -1]) - np.mean(p.x[layer < grip_layers, -1]))
    v_grip = 0.5 * strain_rate * length0
    n_cross = int(np.sum(layer == 0))
    area0 = n_cross * dx ** (dim - 1)
    x_c = 0.5 * (p.x.min(axis=0) + p.x.max(axis=0))
    width0 = np.ptp(p.x[:, :-1], axis=0)
    K0 = float(p.K[0])
    mu0 = K0 * mat["mu_ratio"]
    nu = poisson_ratio(K0, mu0)
    phi0 = float(p.rho[0]) / rho_s
    res = TensionResult(strain_rate, len(p), area0, phi0, bar_prediction(row, phi0), safeguards=sirono_counts(sim))
    p.v[:, :-1] = -nu * strain_rate * (p.x[:, :-1] - x_c[:-1])
    p.v[:, -1] = strain_rate * (p.x[:, -1] - x_c[-1])
    reach = kernels.SUPPORT * float(p.h.max())

    def masks(q):
        lay = np.fromiter((by_gid[g] for g in q.gid[:q.n_local].tolist()), dtype=np.int64, count=q.n_local)
        return lay < grip_layers, lay >= n_layers - grip_layers, lay == n_layers // 2, lay

    def impose(q):
        bottom, top, _, _ = masks(q)
        q.v[bottom, -1] = -v_grip
        q.v[top, -1] = v_grip

    impose(p)

    def record() -> tuple[float, float, bool]:
        q = sim.p
        n = q.n_local
        bottom, top, mid, lay = masks(q)
        zb = float(np.mean(q.x[:n][bottom, -1]))
        zt = float(np.mean(q.x[:n][top, -1]))
        strain = (zt - zb) / length0 - 1.0
        if sim.last_rates is not None and sim.step:
            a = sim.last_rates.dvdt[:, -1]
            f_top = -float(np.sum(q.m[:n][top] * a[top]))
            f_bot = float(np.sum(q.m[:n][bottom] * a[bottom]))
        else:
            f_top = f_bot = 0.0
        pr, _, _, _, _ = particle_state(n, q.mat, q.rho, q.rho0p, q.K, q.S, table, dim)
        vol = q.m[:n] / q.rho[:n]
        s_zz = -pr + q.S[:n, -1, -1]
        stress_mid = float(np.sum(vol[mid] * s_zz[mid]) / np.sum(vol[mid]))
        widths = [np.ptp(q.x[:n][lay == k, :-1], axis=0) / width0 for k in range(grip_layers, n_layers - grip_layers)]
        necking = float(min(np.prod(w) ** (1.0 / len(w)) for w in widths))
        sep = separated(q.x[:n, -1], reach)
        stress = 0.5 * (f_top + f_bot) / area0
        res.add(t=sim.t, step=sim.step, strain=strain, stress=stress, stress_top=f_top / area0,
                stress_bottom=f_bot / area0, stress_mid=stress_mid, phi_min=float(q.rho[:n].min()) / rho_s,
                phi_mid=float(np.sum(q.m[:n][mid]) / np.sum(vol[mid])) / rho_s, necking=necking)
        return strain, stress, sep

    record()

    def step(s):
        impose(s.p)

    def ended(s) -> bool:
        """After a record: the bar has separated, reached strain_end, or (stop_drop) lost its load."""
        strain, stress, sep = record()
        if stress > res.peak_stress:
            res.peak_stress, res.strain_at_peak = stress, strain
        if sep:
            res.separated, res.strain_at_separation = True, strain
            return True
        return strain >= strain_end or (stop_drop is not None and res.peak_stress > 0
                                         and stress < stop_drop * res.peak_stress)

    sim.run(t_end=math.inf, max_steps=max_steps, callback=step, stop=When(ended, every=record_every, name="ended"))
    res.steps = sim.step
    return res

