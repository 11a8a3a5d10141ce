"""Gravity: a uniform acceleration g (m/s^2) on every particle that is not a fixed boundary particle.

`[gravity] g` empty means 9.81 m/s^2 along -y (2D) or -z (3D).
"""
from __future__ import annotations


from .base import PARAMS, Build, Effect
from .compose import stable, term


class Gravity(Effect):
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
        return stable(finish, "gravity.finish|" + b.key("gravity"))


EFFECT = Gravity("gravity", __doc__.splitlines()[0], params={"g": []})
