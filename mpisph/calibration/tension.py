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

`run_notched` pulls a double-edge V-notched strip (2D) or plate (3D) with tensile damage on until its ligament has
failed, and measures the energy dissipated per crack area against G_f (docs/ACCURACY.md: tensile damage); run it as
`python -m mpisph.calibration.tension JOB --n 5 10 20`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..physics import kernels
from ..physics.elastic_energy import particle_energies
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



# ---- the notched bar: dissipated energy per crack area against the fracture energy G_f ---------------------
@dataclass
class NotchedResult:
    """A notched bar pulled until its ligament has failed (SI units; in 2D energies per unit thickness, J/m)."""

    n_ligament: int  # particles across the ligament
    dx: float  # m
    h: float  # m
    ligament: float  # m (2D: its length; 3D: its area in m^2)
    g_f: float  # J/m^2, the material's fracture energy
    t_abs: float  # Pa, |T(phi0)|
    young: float  # Pa, E of the initial moduli
    l_ch: float  # m, E G_f / T^2
    n_particles: int = 0
    steps: int = 0
    failed: bool = False  # every ligament column holds a failed particle (D = 1)
    work: float = 0.0  # work done by the grips (J or J/m)
    kinetic0: float = 0.0  # kinetic energy at the start (the imposed velocity field)
    kinetic: float = 0.0  # at the end
    elastic: float = 0.0  # elastic energy at the end
    dissipated: float = 0.0  # work + kinetic0 - kinetic - elastic
    g_measured: float = 0.0  # dissipated / ligament (J/m^2)
    damage_energy: float = 0.0  # sum of V omega: the work the damage took (J or J/m)
    g_damage: float = 0.0  # damage_energy / ligament (J/m^2); the rest of g_measured is compaction and shear
    band_width: float = 0.0  # m: volume (area) of the particles with D >= 0.5 over the ligament
    n_failed: int = 0
    g_failed: float = 0.0  # J/m^2: sum of V omega over the failed particles (D = 1), over the ligament
    rows_damaged: int = 0  # lattice layers that hold a particle with D > 0
    rows_failed: int = 0  # lattice layers that hold a failed particle
    peak_stress: float = 0.0  # Pa, grip force over the ligament
    safeguards: dict | None = None
    columns: dict = field(default_factory=dict)


def notched_particles(scene: dict, pl, n_ligament: int, ligament: float, notch_depth: float = 0.2,
                      notch_height: float = 0.6, length: float = 3.0):
    """The particles of a double-edge V-notched strip (2D) or plate (3D) on a square lattice: `length` ligaments
    long along the last axis, n + 2 m columns wide along x (m = round(notch_depth n) notch columns on each side),
    in 3D round(n / 2) deep along y. The layer count is odd: the middle layer is the symmetry plane. A particle e
    columns from an edge (e < m) is removed where its distance from the middle layer is at most (notch_height n / 2)
    (1 - e / m) layers: a V notch notch_height ligaments tall at the edge whose tip, the middle layer and one layer on
    each side at the last notch column, points at the middle layer. The scene's body gives the material; its spacing and size are
    replaced (dx = ligament / n). Built by removing particles from a lattice (the body shapes have no notch).
    Returns (particles, dx, layer, column, ligament measure: m in 2D, m^2 in 3D)."""
    from ..solver.simulation import initial_particles
    dim = scene["scene"]["dim"]
    dx = ligament / n_ligament
    m_notch = int(round(notch_depth * n_ligament))
    nx = n_ligament + 2 * m_notch
    nz = int(round(length * n_ligament))
    nz += 1 - nz % 2  # odd: the middle plane is a lattice layer, the notches' tips point at it
    half = 0.5 * notch_height * n_ligament  # the notch's half-height at the edge, in layers
    ny = max(int(round(n_ligament / 2)), 1) if dim == 3 else 1
    grid = np.meshgrid(*([np.arange(nx)] + ([np.arange(ny)] if dim == 3 else []) + [np.arange(nz)]),
                       indexing="ij")
    idx = np.column_stack([g.ravel() for g in grid])
    col, lay = idx[:, 0], idx[:, -1]
    edge = np.minimum(col, nx - 1 - col)  # columns from the nearer edge
    notch = (edge < m_notch) & (np.abs(lay - (nz - 1) // 2) <= half * (1.0 - edge / max(m_notch, 1)))
    idx, col, lay = idx[~notch], col[~notch], lay[~notch]
    x = (idx - 0.5 * (np.array([nx] + ([ny] if dim == 3 else []) + [nz]) - 1)) * dx
    body = scene["bodies"][0]
    body["spacing"] = dx
    body["size"] = [float(v) for v in (np.array([nx] + ([ny] if dim == 3 else []) + [nz]) + 2) * dx]
    body["center"] = [0.0] * dim
    body["velocity"] = [0.0] * dim
    tmpl = initial_particles(scene, pl)
    if len(tmpl) < len(x):
        raise ValueError(f"template of {len(tmpl)} particles < {len(x)}")
    p = tmpl.take(np.arange(len(x)))
    p.x[:] = x
    p.v[:] = 0.0
    p.gid[:] = np.arange(len(x), dtype=np.int64)
    measure = n_ligament * dx * (ny * dx if dim == 3 else 1.0)
    return p, dx, lay, col, measure


def run_notched(scene: dict, n_ligament: int, ligament: float = 4.0e-4, strain_rate: float = 20.0,
                grip_layers: int = 2, strain_end: float = 0.2, max_steps: int = 200_000, notch_depth: float = 0.5,
                notch_height: float = 0.6, length: float = 3.0, strong_grips: bool = True,
                interface: bool = False) -> NotchedResult:
    """Pull a double-edge-notched bar (`notched_particles`) at its grips (the `grip_layers` end layers, axial
    velocity +-edot L0/2, from the homogeneous velocity field v_z = edot (z - z_c) at t = 0) until every column of
    the ligament holds a failed particle (D = 1), or the grip strain reaches `strain_end`. Energy balance: the
    grips' work W is what resetting their axial velocity after each step adds to the kinetic energy; the
    dissipated energy is W + KE_0 - KE - E_el at the end, over the ligament (m in 2D, m^2 in 3D): G_measured.
    With `strong_grips` the grip layers are of a copy of the material 100 times stronger in tension (T_a + 2), so
    that the rig's ends, where the imposed velocity meets the free end surface, neither flow nor damage: only the
    strip dissipates.

    With `interface` the strip is two bodies (pieces) that meet between the middle layer and the next, bonded by
    the contact effect's interface bond (docs/PHYSICS.md: the interface bond; use notch_depth = 0): it has failed
    when every column holds a particle whose bond has failed or has a failed partner (bond_damage = 1 or
    bond_open = 1: the interface is open there), and g_damage counts the bond's work
    (the energy per area to hold against the material's work of separation W)."""
    import copy

    from ..effects.damage import EFFECT as DAMAGE
    from ..physics.damage import characteristic_length, young_modulus
    from ..solver.simulation import compile_scene

    _, mat = check_box_scene(scene)
    if not DAMAGE.enabled(scene):
        raise ConfigError("effects.damage = false: the notched bar measures the fracture energy; set "
                          "effects.damage = true")
    if not isinstance(n_ligament, int) or n_ligament < 2:
        raise ValueError(f"n_ligament = {n_ligament!r}: must be an integer >= 2")
    scene = copy.deepcopy(scene)
    dim = scene["scene"]["dim"]
    if strong_grips:
        grip_mat = dict(scene["materials"][scene["bodies"][0]["material"]])
        grip_mat["T_a"] += 2.0
        scene["materials"]["_grip"] = grip_mat
    pl = compile_scene(scene)
    p, dx, lay, col, measure = notched_particles(scene, pl, n_ligament, ligament, notch_depth, notch_height, length)
    n_layers = int(lay.max()) + 1
    if strong_grips:
        p.mat[(lay < grip_layers) | (lay >= n_layers - grip_layers)] = list(scene["materials"]).index("_grip")
    sim = Simulation(scene, particles=p, pl=pl)
    p = sim.p
    table = sim.pl.table
    row = table[list(scene["materials"]).index(scene["bodies"][0]["material"])]  # the strip's (not the grips')
    phi0 = float(p.rho[0]) / mat["rho_s"]
    t_abs = -float(tensile_strength(phi0, row))
    K0 = float(p.K[0])
    young = young_modulus(K0, mat["mu_ratio"] * K0)
    g_f = float(mat["work_of_separation"] if interface else mat["fracture_energy"])
    res = NotchedResult(n_ligament, dx, float(p.h[0]), measure, g_f, t_abs, young,
                        characteristic_length(young, g_f, t_abs), n_particles=len(p))
    lay_of = dict(zip(p.gid.tolist(), lay.tolist()))
    lig_cols = sorted(set(col[lay == n_layers // 2].tolist()))  # the ligament's columns (the notch's layer)
    col_of = dict(zip(p.gid.tolist(), col.tolist()))
    length0 = float(np.mean(p.x[lay >= n_layers - grip_layers, -1]) - np.mean(p.x[lay < grip_layers, -1]))
    v_grip = 0.5 * strain_rate * length0
    x_c = 0.5 * (p.x.min(axis=0) + p.x.max(axis=0))
    p.v[:, -1] = strain_rate * (p.x[:, -1] - x_c[-1])
    if interface:
        if "bond_damage" not in p:
            raise ConfigError("interface = True: the scene's interfaces must bond (effects.contact and effects.damage "
                              "true, and the material's work_of_separation)")
        p.piece[:] = (lay > n_layers // 2).astype(p.piece.dtype)
    dmg_name, work_name = ("bond_damage", "bond_work") if interface else ("damage", "damage_work")

    def grips(q):
        lay_q = np.fromiter((lay_of[g] for g in q.gid[:q.n_local].tolist()), dtype=np.int64, count=q.n_local)
        return lay_q < grip_layers, lay_q >= n_layers - grip_layers

    def impose(q) -> float:
        """Set the grips' axial velocity; returns the kinetic energy that added (the grips' work)."""
        bottom, top = grips(q)
        before = float(np.sum(q.m[:q.n_local][bottom | top] * q.v[:q.n_local][bottom | top, -1] ** 2))
        q.v[:q.n_local][bottom, -1] = -v_grip
        q.v[:q.n_local][top, -1] = v_grip
        after = float(np.sum(q.m[:q.n_local][bottom | top]) * v_grip ** 2)
        return 0.5 * (after - before)

    impose(p)
    res.kinetic0 = 0.5 * float(np.sum(p.m * np.sum(p.v * p.v, axis=1)))

    def failed(q) -> bool:
        n = q.n_local
        opened = q.arrays[dmg_name][:n] >= 1.0
        if interface:  # a column where the bond has failed beside the particle is open too
            opened = opened | (q.bond_open[:n] > 0.0)
        broken = q.gid[:n][opened]
        cols = {col_of[g] for g in broken.tolist()}
        return all(c in cols for c in lig_cols)

    state = {"work": 0.0}

    def step(s):
        q = s.p
        n = q.n_local
        if s.last_rates is not None:
            bottom, top = grips(q)
            a = s.last_rates.dvdt[:n, -1]
            f = 0.5 * (float(np.sum(q.m[:n][bottom] * a[bottom])) - float(np.sum(q.m[:n][top] * a[top])))
            res.peak_stress = max(res.peak_stress, f / measure)
            res.columns.setdefault("t", []).append(s.t)
            res.columns.setdefault("stress", []).append(f / measure)
            res.columns.setdefault("work", []).append(state["work"])
        state["work"] += impose(q)

    def ended(s) -> bool:
        q = s.p
        zb = float(np.mean(q.x[:q.n_local][grips(q)[0], -1]))
        zt = float(np.mean(q.x[:q.n_local][grips(q)[1], -1]))
        return failed(q) or (zt - zb) / length0 - 1.0 >= strain_end

    sim.run(t_end=math.inf, max_steps=max_steps, callback=step, stop=When(ended, name="failed"))
    q = sim.p
    n = q.n_local
    res.steps = sim.step
    res.failed = failed(q)
    res.work = state["work"]
    res.kinetic = 0.5 * float(np.sum(q.m[:n] * np.sum(q.v[:n] * q.v[:n], axis=1)))
    p_el = q.K[:n] * (q.rho[:n] / q.rho0p[:n] - 1.0)  # the elastic-line pressure the unloading gives back
    res.elastic = float(np.sum(particle_energies(q.m[:n], q.rho[:n], p_el, q.K[:n], q.S[:n], q.mat[:n],
                                                 sim.pl.table)))
    res.dissipated = res.work + res.kinetic0 - res.kinetic - res.elastic
    res.g_measured = res.dissipated / measure
    vol = q.m[:n] / q.rho[:n]
    dmg, dwork = q.arrays[dmg_name][:n], q.arrays[work_name][:n]
    res.damage_energy = float(np.sum(vol * dwork))
    res.g_damage = res.damage_energy / measure
    res.band_width = float(np.sum(vol[dmg >= 0.5])) / measure
    res.n_failed = int(np.sum(dmg >= 1.0))
    res.g_failed = float(np.sum((vol * dwork)[dmg >= 1.0])) / measure
    lay_q = np.fromiter((lay_of[g] for g in q.gid[:n].tolist()), dtype=np.int64, count=n)
    res.rows_damaged = len(set(lay_q[dmg > 0.0].tolist()))
    res.rows_failed = len(set(lay_q[dmg >= 1.0].tolist()))
    res.columns["damage_energy_by_layer"] = (np.bincount(lay_q, weights=vol * dwork, minlength=n_layers)
                                             / measure).tolist()  # J/m^2 per lattice layer
    res.safeguards = {**sirono_counts(sim), "damage_failed": sim.count("damage_failed"),
                      "damage_snap_back_guarded": sim.count("damage_snap_back_guarded")}
    if interface:
        res.safeguards["interface_bonds_opened"] = sim.count("interface_bonds_opened")
    return res


def main(argv=None) -> int:
    """python -m mpisph.calibration.tension JOB [--n 5 10 20] [--set key=value ...]: the notched-bar table."""
    import argparse

    from ..scene import reader as scene_mod
    ap = argparse.ArgumentParser(prog="python -m mpisph.calibration.tension", description=main.__doc__)
    ap.add_argument("job")
    ap.add_argument("--n", type=int, nargs="+", default=[5, 10, 20])
    ap.add_argument("--strain-rate", type=float, default=20.0)
    ap.add_argument("--ligament", type=float, default=4.0e-4)
    ap.add_argument("--notch-depth", type=float, default=0.5, help="each notch's depth in ligaments (0.5)")
    ap.add_argument("--interface", action="store_true",
                    help="two bodies bonded across the middle: the interface's work of separation (no notch)")
    ap.add_argument("--set", action="append", default=[])
    a = ap.parse_args(argv)
    sc = scene_mod.load(a.job, a.set)
    print("n  dx_um  h_um  l_ch_mm  l_ch/h  G_f  G_meas  G_meas/G_f  G_damage/G_f  G_failed/G_f  band/h  failed  "
          "n_failed  rows_failed  rows_damaged  guarded  steps  W  KE0  KE  E_el  peak_Pa")
    for n in a.n:
        r = run_notched(sc, n, ligament=a.ligament, strain_rate=a.strain_rate,
                        notch_depth=0.0 if a.interface else a.notch_depth, interface=a.interface)
        print(f"{n} {r.dx * 1e6:.1f} {r.h * 1e6:.1f} {r.l_ch * 1e3:.3f} {r.l_ch / r.h:.1f} {r.g_f:.4g} "
              f"{r.g_measured:.4g} {r.g_measured / r.g_f:.3f} {r.g_damage / r.g_f:.3f} {r.g_failed / r.g_f:.3f} "
              f"{r.band_width / r.h:.2f} {r.failed} {r.n_failed} "
              f"{r.rows_failed} {r.rows_damaged} "
              f"{r.safeguards['damage_snap_back_guarded']} {r.steps} {r.work:.4g} {r.kinetic0:.4g} "
              f"{r.kinetic:.4g} {r.elastic:.4g} {r.peak_stress:.4g}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
