"""The effect registry drives the run: an effect defined here alone (no edit elsewhere) is part of the schema,
allocates its field, runs its pair and finishing terms inside the compiled pair loop, and is absent when off;
every registered effect is "off = absent"."""
import math

import numpy as np
import pytest
from numba import njit

from mpisph import effects, kernels, pipeline, scene
from mpisph.effects import PARAMS, Build, Effect
from mpisph.effects.compose import stable
from mpisph.materials import ConfigError
from mpisph.particles import FieldSpec
from mpisph.simulation import Simulation

KIND = kernels.KERNELS["cubic"]


class PairCount(Effect):
    """Toy effect: counts each particle's neighbours within its support into the field `toy_count`, and
    damps every velocity, dv/dt += -gamma v (gamma = [toy].gamma, 1/s)."""

    def options(self, scene):
        return (True,)

    def values(self, scene):
        return (float(scene["toy"]["gamma"]),)

    def row(self, b: Build):
        S0 = b.sc["toy"]

        @njit(cache=True)
        def row(i, st, sc, counters):
            sc[S0] = 0.0
        return stable(row, "toy.row|" + b.key("toy"))

    def pair(self, b: Build):
        S0 = b.sc["toy"]

        @njit(cache=True)
        def pair(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sc, accs):
            sc[S0] += 1.0
        return stable(pair, "toy.pair|" + b.key("toy"))

    def finish(self, b: Build):
        DIM, S0, P0, CNT, V_ = b.dim, b.sc["toy"], b.par["toy"], b.at["toy_count"], effects.V

        @njit(cache=True)
        def finish(i, st, sc, acc, out):
            st[CNT][i] = sc[S0]
            for a in range(DIM):
                out[1][i, a] -= st[PARAMS][P0] * st[V_][i, a]
        return stable(finish, "toy.finish|" + b.key("toy"))


TOY = PairCount("toy", "toy pair counter and damping", params={"gamma": 100.0}, positive=("gamma",),
                fields=("toy_count",), reads=("toy_count",), scratch=1,
                field_specs=(FieldSpec("toy_count", "scalar", "float64", "1", "neighbours in the support"),))
V0 = 0.3  # m/s


def block(toy: bool | None):
    eff = {"solid_stress": False}
    if toy is not None:
        eff["toy"] = toy
    raw = {"scene": {"dim": 2, "t_end": 2e-3}, "effects": eff, "numerics": {"courant": 0.2},
           "materials": {"gas": {"eos": "linear", "K0": 1e4, "rho0": 1000.0}},
           "bodies": [{"shape": "rectangle", "material": "gas", "center": [0.0, 0.0], "size": [6e-3, 4e-3],
                       "spacing": 5e-4, "velocity": [V0, 0.0]}]}
    return scene.resolve(raw)


def test_toy_effect_runs_from_its_module_alone():
    with effects.registered(TOY):
        sc = block(True)
        assert sc["toy"] == {"gamma": 100.0}  # its parameter table joined the schema, with its default
        sim = Simulation(sc)
        assert "toy_count" in sim.p.names and "toy" in sim.pl.stages
        while sim.t < 2e-3:
            sim.advance()
        # its pair term: the count of neighbours within 2 h, against a brute-force count
        x, h = sim.p.x, sim.p.h
        q = sim.halo()
        sim.evaluate(q)
        d = np.linalg.norm(x[:, None] - x[None], axis=-1)
        brute = ((d < kernels.SUPPORT * 0.5 * (h[:, None] + h[None])) & (d > 0)).sum(axis=1)
        assert np.array_equal(q.toy_count[: q.n_local], brute)
        # its finishing term: a uniform motion with no stress gradient decays as exp(-gamma t)
        v = np.mean(sim.p.v[:, 0])
        assert v == pytest.approx(V0 * math.exp(-100.0 * sim.t), rel=2e-3)
        with pytest.raises(ConfigError, match="toy.gamma"):
            scene.resolve({**_raw_of(block(True)), "toy": {"gamma": -1.0}})
    # unregistered: the scene key is unknown again
    with pytest.raises(ConfigError, match="unknown key 'toy'"):
        block(True)


def _raw_of(sc):
    return {"scene": {"dim": 2, "t_end": 2e-3}, "effects": {"solid_stress": False, "toy": True},
            "materials": {"gas": {"eos": "linear", "K0": 1e4, "rho0": 1000.0}}, "bodies": sc["bodies"]}


def test_toy_effect_off_is_absent():
    with effects.registered(TOY):
        off, absent = pipeline.build(block(False)), pipeline.build(block(None))
        assert off.options == absent.options and off.fields == absent.fields and off.stages == absent.stages
        assert "toy_count" not in off.fields and "toy" not in off.stages
        sim = Simulation(block(False))
        sim.advance()
        assert np.all(sim.p.v[:, 0] == V0)  # no damping, no stress: the block moves uniformly to the bit


@pytest.mark.parametrize("effect", effects.REGISTRY, ids=lambda e: e.name)
def test_every_effect_off_is_absent(effect):
    """For each registered effect: naming it with its default value equals not naming it at all."""
    raw = {"scene": {"dim": 3}, "effects": {"solid_stress": True},
           "materials": {"rubber": {"eos": "linear"}},
           "bodies": [{"shape": "sphere", "material": "rubber", "radius": 3e-4, "spacing": 1e-4}]}
    named = {**raw, "effects": {**raw["effects"], effect.name: effect.default}}
    if effect.name == "solid_stress":
        named["effects"]["solid_stress"] = True
    a, b = pipeline.build(scene.resolve(named)), pipeline.build(scene.resolve(raw))
    assert a.options == b.options and a.fields == b.fields and a.stages == b.stages
    on_by_default = effect.enabled(scene.resolve(raw))
    assert (effect.name in a.options.names) == on_by_default


def test_schema_comes_from_the_registry():
    sections, choices, positive = scene.schema()
    assert list(sections["effects"]) == [e.name for e in effects.REGISTRY]
    for e in effects.REGISTRY:
        assert sections["effects"][e.name] == e.default
        if e.params:
            assert sections[e.name] == e.params
        if e.choices:
            assert choices[("effects", e.name)] == e.choices
        assert {(e.name, k) for k in e.positive} <= positive
