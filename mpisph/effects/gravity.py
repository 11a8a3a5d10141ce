"""Gravity: a uniform acceleration g (m/s^2) on every particle that is not a fixed boundary particle.

`[gravity] g` empty means 9.81 m/s^2 along -y (2D) or -z (3D).
"""
from __future__ import annotations

import math


from ..errors import ConfigError
from .base import PARAMS, Build, Effect
from .compose import term


class Gravity(Effect):
    def resolve(self, table, dim):
        g = table["g"] or [0.0] * (dim - 1) + [-9.81]
        if not isinstance(g, list) or len(g) != dim or not all(
                isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) for c in g):
            raise ConfigError(f"gravity.g = {g!r}: must be a list of {dim} finite numbers (m/s^2)")
        return {**table, "g": [float(c) for c in g]}

    def options(self, scene):
        return (True,)

    def values(self, scene):
        return tuple(float(g) for g in scene["gravity"]["g"])

    def finish(self, b: Build):
        DIM, P0 = b.dim, b.par["gravity"]

        @term
        def finish(i, st, sc, acc, out):
            g, dvdt = st[PARAMS], out[1]
            for a in range(DIM):
                dvdt[i, a] += g[P0 + a]
        return self.compiled(b, finish)


EFFECT = Gravity("gravity", __doc__.splitlines()[0], params={"g": []})
