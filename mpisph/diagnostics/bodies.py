"""Per-body collective quantities shared by the diagnostics (exact sums rounded once: rank independent)."""

from __future__ import annotations

import numpy as np


class Body:
    """Centre of mass (m) and velocity (m/s) of one body, exact sums over all ranks."""

    def __init__(self, sim, name: str):
        names = [b["name"] for b in sim.scene["bodies"]]
        if name and name not in names:
            from ..errors import ConfigError
            raise ConfigError(f"diagnostics: body {name!r} not in the scene (have {', '.join(names)})")
        self.index = names.index(name) if name else 0
        self.name = names[self.index]
        self.first_gid, self.stop_gid = gid_range(sim.scene, self.index)

    def mask(self, p):
        g = p.gid[: p.n_local]
        return (g >= self.first_gid) & (g < self.stop_gid)

    def state(self, sim):
        """(centre of mass, its velocity), in one collective sum."""
        p = sim.p
        sel = self.mask(p)
        m = p.m[: p.n_local][sel]
        tot = sim.domain.exact_sum(np.column_stack([m, m[:, None] * p.x[: p.n_local][sel],
                                                    m[:, None] * p.v[: p.n_local][sel]]))
        d = p.dim
        return tot[1:1 + d] / tot[0], tot[1 + d:1 + 2 * d] / tot[0]


def gid_range(scene: dict, index: int) -> tuple[int, int]:
    """[first, stop) of the global ids of body `index` (bodies are numbered in scene order, `scene.geometry`)."""
    from ..scene import shapes
    start = 0
    for i, b in enumerate(scene["bodies"]):
        n = shapes.count(b, scene["scene"]["dim"])
        if i == index:
            return start, start + n
        start += n
    raise IndexError(index)


