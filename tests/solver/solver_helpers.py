"""Shared builders and diagnostics for the physics tests of the local solver (SI units throughout)."""
from __future__ import annotations

import numpy as np

from mpisph.physics import kernels
from mpisph.scene import reader as scene_mod
from mpisph.physics.correction import safeguarded_inverse_transpose
from mpisph.solver.simulation import Simulation

RHO0 = 1000.0  # kg/m^3
K0 = 1.0e6  # Pa
MU = 5.0e5  # Pa


def elastic(rho0: float = RHO0, K: float = K0, mu: float = MU, **extra) -> dict:
    """A linear elastic material table of a raw scene."""
    return {"eos": "linear", "rho0": rho0, "K0": K, "mu": mu, **extra}


def p_wave_speed(dim: int, rho0: float = RHO0, K: float = K0, mu: float = MU) -> float:
    """c_P = sqrt((K + 2 mu (1 - 1/d)) / rho) in m/s (docs/PHYSICS.md: time step)."""
    return float(np.sqrt((K + 2.0 * mu * (1.0 - 1.0 / dim)) / rho0))


def make_sim(dim: int, bodies: list[dict], materials: dict | None = None, effects: dict | None = None,
             numerics: dict | None = None, walls: list[dict] | None = None, **sections) -> Simulation:
    """A serial Simulation of the raw scene assembled from the arguments."""
    raw = {"scene": {"name": "test", "dim": dim},
           "effects": {"solid_stress": True, **(effects or {})},
           "materials": materials or {"el": elastic()},
           "bodies": bodies, **sections}
    if numerics:
        raw["numerics"] = numerics
    if walls:
        raw["walls"] = walls
    return Simulation(scene_mod.resolve(raw))


def rates_now(sim: Simulation):
    """(particles with ghosts, Derivatives) at the current state, without stepping."""
    q = sim.halo()
    return q, sim.evaluate(q)


def angular_momentum(p) -> np.ndarray:
    """sum m x cross v about the origin (kg m^2/s, per metre in 2D), owned rows."""
    n = p.n_local
    x, v, m = p.x[:n], p.v[:n], p.m[:n]
    if p.dim == 2:
        return np.array([np.sum(m * (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]))])
    return np.sum(m[:, None] * np.cross(x, v), axis=0)


def momentum(p) -> np.ndarray:
    n = p.n_local
    return np.sum(p.m[:n, None] * p.v[:n], axis=0)


def energies(sim: Simulation, K: float = K0, mu: float = MU) -> tuple[float, float]:
    """(kinetic, elastic) energy in J (J/m in 2D) of linear elastic bodies.

    Elastic energy density p^2/(2K) + S:S/(4 mu): the volumetric and deviatoric parts of the small-strain
    energy (p = -K tr eps, S = 2 mu dev eps), times the particle volume m/rho.
    """
    p = sim.p
    n = p.n_local
    vol = p.m[:n] / p.rho[:n]
    pr = K * (p.rho[:n] / RHO0 - 1.0)
    ss = np.einsum("iab,iab->i", p.S[:n], p.S[:n]) if "S" in p else 0.0
    kin = 0.5 * np.sum(p.m[:n] * np.einsum("ij,ij->i", p.v[:n], p.v[:n]))
    return float(kin), float(np.sum(vol * (pr * pr / (2.0 * K) + ss / (4.0 * mu))))


def corrected_rows(q, nb, dim: int) -> np.ndarray:
    """Boolean mask of owned rows whose correction matrix passes the safeguard (not reset to I).

    Recomputes M_i = sum_j V_j (x_j - x_i) (x) grad W_ij from the solver's neighbour lists and asks the
    solver's own safeguard, so the test checks exactness exactly where the correction is applied.
    """
    offsets, index = nb[:2]  # the full lists (the half lists follow)
    ok = np.zeros(q.n_local, dtype=bool)
    out = np.zeros((dim, dim))
    for i in range(q.n_local):
        j = index[offsets[i]:offsets[i + 1]]
        r = q.x[i] - q.x[j]
        rn = np.sqrt(np.einsum("ij,ij->i", r, r))
        hij = 0.5 * (q.h[i] + q.h[j])
        f = np.array([kernels.dw_dr(rr, hh, dim, 0) for rr, hh in zip(rn, hij)]) / rn
        vol = q.m[j] / q.rho[j]
        M = np.einsum("k,ka,kb->ab", vol, -r, f[:, None] * r)
        ok[i] = not safeguarded_inverse_transpose(M, dim, out)
    return ok


def min_pair_distance(x: np.ndarray) -> float:
    """Smallest distance between two rows of x (m), brute force (fine for ~1000 points)."""
    d2 = np.einsum("ijk,ijk->ij", x[:, None, :] - x[None, :, :], x[:, None, :] - x[None, :, :])
    np.fill_diagonal(d2, np.inf)
    return float(np.sqrt(d2.min()))


def rotation_matrix(theta) -> np.ndarray:
    """Rotation by the angle theta about z (2D: a number) or by the rotation vector theta (3D), Rodrigues."""
    if np.ndim(theta) == 0:
        c, s = np.cos(theta), np.sin(theta)
        return np.array([[c, -s], [s, c]])
    th = np.asarray(theta, dtype=float)
    a = np.linalg.norm(th)
    k = th / a
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(a) * kx + (1.0 - np.cos(a)) * kx @ kx


def sliding_block_scene(wall: dict, weld_pressure: float = float("inf")) -> dict:
    """A raw 2D scene: an elastic block 8 x 2 mm (85 particles, spacing 0.5 mm) sliding at 0.5 m/s along the wall
    y = 0 (`wall`: its extra keys, e.g. friction or cohesion) under gravity and the contact effect, with the energy
    ledger; artificial viscosity (alpha 1 on all of it) settles its ringing after it lands."""
    return {"scene": {"name": "slide", "dim": 2},
            "effects": {"solid_stress": True, "contact": True, "gravity": True, "viscosity": "all"},
            "materials": {"el": elastic(alpha=1.0)},
            "bodies": [{"name": "block", "shape": "rectangle", "material": "el", "size": [8e-3, 2e-3],
                        "spacing": 5e-4, "center": [0.0, 1.25e-3], "velocity": [0.5, 0.0]}],
            "walls": [{"axis": "y", "position": 0.0, "side": "below", "slip": True, **wall}],
            "contact": {"weld_pressure": weld_pressure}, "diagnostics": {"energy_ledger": True}}
