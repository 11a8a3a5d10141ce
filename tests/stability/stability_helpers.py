"""Shared builders for the stability tests (2D porous dust scenes, SI units); reuses tests/solver/solver_helpers."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "solver"))
from solver_helpers import angular_momentum, min_pair_distance, momentum  # noqa: E402,F401

from mpisph.scene import reader as scene_mod  # noqa: E402
from mpisph.solver.simulation import Simulation  # noqa: E402

DX = 5.0e-5  # m: lattice spacing of every stability scene (h = 1.3 DX)
RHO_S = 2000.0  # kg/m^3: solid density of the dust (materials.DEFAULTS["sirono"])
DUST_EFFECTS = {"solid_stress": True, "porosity": True, "plasticity": True, "tensorial_correction": True}


def dust_sim(bodies: list[dict], dust: dict | None = None, effects: dict | None = None, walls=None,
             numerics: dict | None = None, extra_materials: dict | None = None) -> Simulation:
    """A serial 2D Simulation of dust bodies (material 'dust', modified Sirono) with the calibrated defaults."""
    raw = {"scene": {"name": "stability", "dim": 2},
           "effects": {**DUST_EFFECTS, **(effects or {})},
           "materials": {"dust": {"eos": "sirono", **(dust or {})}, **(extra_materials or {})},
           "bodies": [{"material": "dust", "spacing": DX, **b} for b in bodies]}
    if walls:
        raw["walls"] = walls
    if numerics:
        raw["numerics"] = numerics
    return Simulation(scene_mod.resolve(raw))


def kinetic(p) -> float:
    """sum m v^2 / 2 of the owned rows (J/m in 2D)."""
    n = p.n_local
    return float(0.5 * np.sum(p.m[:n] * np.einsum("ij,ij->i", p.v[:n], p.v[:n])))


def all_finite(p) -> bool:
    return all(np.isfinite(p.arrays[k]).all() for k in ("x", "v", "rho", "S", "rho0p", "K") if k in p)
