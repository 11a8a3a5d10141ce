"""Scenes the benchmarks build in code (no file is read, so they run from any directory): an elastic block and two
approaching spheres."""
from __future__ import annotations

import math

from ...scene import reader as scene_mod
from ...scene import shapes


def block_scene(n: int, integrator: str = "predictor_corrector") -> dict:
    """A cube of about `n` particles (odd lattice side) of a linear elastic solid, slightly rotating."""
    side = max(3, 2 * round((n ** (1 / 3) - 1) / 2) + 1)
    dx = 1.0e-3
    raw = {"scene": {"name": "bench_solver", "dim": 3, "t_end": 1.0},
           "numerics": {"h_over_dx": 1.3, "integrator": integrator},
           "effects": {"solid_stress": True},
           "materials": {"block": {"eos": "linear", "rho0": 1000.0, "K0": 1.0e6, "mu": 5.0e5}},
           "bodies": [{"name": "block", "shape": "box", "material": "block", "size": [(side - 1) * dx] * 3,
                       "spacing": dx, "velocity": [0.1, 0.0, 0.0], "angular_velocity": [0.0, 0.0, 10.0]}]}
    return scene_mod.resolve(raw)


def two_spheres(n: int, material: dict, effects: dict, name: str, speed: float, dx: float,
                numerics: dict | None = None, t_end: float = 1.0, surface_gap: float = 1.0) -> dict:
    """Two equal spheres of about n/2 particles each along x, approaching at +-speed (m/s), their facing
    surface particles `surface_gap` lattice spacings apart (below 2 h/dx = 2.6 they interact from the start)."""
    radius = dx * max(2.0, (3 * n / 2 / (4 * math.pi)) ** (1 / 3))
    gap = (shapes.steps(radius, dx) + 0.5 * surface_gap) * dx  # centre offset: outermost lattice index + gap
    raw = {"scene": {"name": name, "dim": 3, "t_end": t_end},
           "numerics": {"h_over_dx": 1.3, **(numerics or {})},
           "effects": effects,
           "materials": {"mat": material},
           "bodies": [{"name": "a", "shape": "sphere", "material": "mat", "radius": radius, "spacing": dx,
                       "center": [-gap, 0.0, 0.0], "velocity": [speed, 0.0, 0.0]},
                      {"name": "b", "shape": "sphere", "material": "mat", "radius": radius, "spacing": dx,
                       "center": [gap, 0.0, 0.0], "velocity": [-speed, 0.0, 0.0]}]}
    return scene_mod.resolve(raw)
