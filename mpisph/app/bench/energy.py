"""Energies of the integrator benchmark, in J.

Elastic energy of a linear-EOS solid (p = K0 (rho/rho0 - 1), S = 2 mu dev(eps)): `mpisph.physics.elastic_energy`,
    E_el = sum_i (m_i/rho_i) [K0 ((1 + x_i) ln(1 + x_i) - x_i) + S_i:S_i / (4 mu)],   x_i = p_i / K0,
which is sum_i m_i (K0/rho0) (ln(rho_i/rho0) + rho0/rho_i - 1) + ...: the integral of p/rho^2 drho (leapfrog's rho
and S lead its x and v by half a step, so its total is time-centred, see `EnergyLog`).
"""
from __future__ import annotations

import time

import numpy as np

from ... import materials as M
from ...physics.elastic_energy import particle_energies


def kinetic_energy(sim) -> float:
    """sum m v^2 / 2 (J) of the owned rows."""
    p = sim.p
    n = p.n_local
    return float(0.5 * np.sum(p.m[:n] * np.einsum("ij,ij->i", p.v[:n], p.v[:n])))


def elastic_energy(sim) -> float:
    """Elastic energy (J) of linear-EOS solids (this module's docstring): volumetric + deviatoric."""
    p = sim.p
    n = p.n_local
    row = sim.pl.table[p.mat[:n]]
    rho, k0 = p.rho[:n], np.ascontiguousarray(row[:, M.K0])
    pressure = k0 * (rho / row[:, M.RHO0] - 1.0)
    S = p.S[:n] if "S" in p else np.zeros((0, p.dim, p.dim))
    return float(np.sum(particle_energies(p.m[:n], rho, pressure, k0, S, p.mat[:n], sim.pl.table)))


class EnergyLog:
    """Per-step energies; `centred` also gives leapfrog's time-centred total (its rho and S lead by dt/2):
    E_n = KE_n + (E_el after step n-1 + E_el after step n) / 2, from the second step on."""

    def __init__(self, sim):
        self.t = [sim.t]
        self.ke = [kinetic_energy(sim)]
        self.el = [elastic_energy(sim)]
        self.cpu = 0.0
        self.wall = 0.0

    def __call__(self, sim) -> None:
        t0, c0 = time.perf_counter(), time.process_time()
        self.t.append(sim.t)
        self.ke.append(kinetic_energy(sim))
        self.el.append(elastic_energy(sim))
        self.wall += time.perf_counter() - t0
        self.cpu += time.process_time() - c0

    def totals(self, centred: bool) -> np.ndarray:
        ke, el = np.array(self.ke), np.array(self.el)
        e = ke + el
        if centred and len(e) > 2:
            e[2:] = ke[2:] + 0.5 * (el[1:-1] + el[2:])
        return e
