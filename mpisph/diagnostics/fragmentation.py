"""Fragmentation on a target (seed 5.1.2): stuck mass fraction, fragment masses, ejection angles."""
from __future__ import annotations

import math

import numpy as np

from .. import kernels, neighbours
from .bodies import Body


class Fragmentation:
    def __init__(self, sim):
        cfg = sim.scene["diagnostics"]
        self.body = Body(sim, cfg["projectile"])
        self.sim = sim

    def update(self, sim):
        return None

    def result(self, sim) -> dict:
        g = sim.gather()
        if g is None:
            return sim.domain.bcast(None)
        sel = (g.gid >= self.body.first_gid) & (g.gid < self.body.stop_gid)
        x, m, h, v = g.x[sel], g.m[sel], g.h[sel], g.v[sel]
        off, idx = neighbours.build(x, h, g.gid[sel], len(x))
        labels = _components(len(x), off, idx)
        frags = np.bincount(labels, weights=m)
        up = g.dim - 1
        near = np.zeros(len(x), dtype=bool)
        if sim.scene["walls"]:
            w = sim.scene["walls"][0]
            a = "xyz".index(w["axis"])
            near = np.abs(x[:, a] - w["position"]) < kernels.SUPPORT * h
        else:
            other = ~sel
            if other.any():
                top = g.x[other, up].max()
                near = x[:, up] < top + kernels.SUPPORT * h
        stuck_labels = np.unique(labels[near])
        stuck = frags[stuck_labels].sum() / m.sum()
        fm = np.sort(frags)[::-1] / m.sum()
        angles = []
        for lab in range(len(frags)):
            if lab in stuck_labels:
                continue
            mm = m[labels == lab]
            vv = (mm[:, None] * v[labels == lab]).sum(0) / mm.sum()
            speed = np.linalg.norm(vv)
            if speed > 0:
                angles.append(math.degrees(math.asin(max(-1.0, min(1.0, vv[up] / speed)))))
        res = {"sticking_mass_fraction": float(stuck), "n_fragments": int(len(frags)),
               "largest_fragment_mass_fraction": float(fm[0]),
               "fragment_mass_fractions": [float(f) for f in fm[:50]],
               "ejection_angles_deg": [float(a) for a in angles[:200]]}
        return sim.domain.bcast(res)


def _components(n, off, idx):
    parent = np.arange(n)

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for i in range(n):
        for j in idx[off[i]:off[i + 1]]:
            ri, rj = find(i), find(int(j))
            if ri != rj:
                parent[max(ri, rj)] = min(ri, rj)
    roots = np.array([find(i) for i in range(n)])
    _, labels = np.unique(roots, return_inverse=True)
    return labels
