"""Energies of the integrator benchmark, in J.

Elastic energy of a linear-EOS solid (p = K0 (rho/rho0 - 1), S = 2 mu dev(eps)):
    E_el = sum_i m_i (K0/rho0) (ln(rho_i/rho0) + rho0/rho_i - 1)  +  sum_i (m_i/rho_i) S_i:S_i / (4 mu)
(the first term is the integral of p/rho^2 drho; leapfrog's rho and S lead its x and v by half a step, so its
total is time-centred, see `EnergyLog`).
"""
from __future__ import annotations

import time

import numpy as np

from ... import materials as M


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
    m, rho = p.m[:n], p.rho[:n]
    rho0, k0, mu = row[:, M.RHO0], row[:, M.K0], row[:, M.MU]
    e = float(np.sum(m * k0 / rho0 * (np.log(rho / rho0) + rho0 / rho - 1.0)))
    if "S" in p:
        ss = np.einsum("iab,iab->i", p.S[:n], p.S[:n])
        e += float(np.sum(np.where(mu > 0, m / rho * ss / (4.0 * np.where(mu > 0, mu, 1.0)), 0.0)))
    return e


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
