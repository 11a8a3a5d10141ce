"""The effect registry drives the run: an effect defined here alone (no edit elsewhere) is part of the schema,
allocates its field, runs its pair and finishing terms inside the compiled pair loop, and is absent when off;
every registered effect is "off = absent"."""
import math
import tomllib

import numpy as np
import pytest
from numba import njit

from mpisph import effects
from mpisph.physics import kernels
from mpisph.solver import pipeline
from mpisph.scene import reader as scene
from mpisph.effects import PARAMS, Build, Effect
from mpisph.effects.compose import stable
from mpisph.errors import ConfigError
from mpisph.solver.particles import FieldSpec
from mpisph.solver.simulation import Simulation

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
        def pair(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sci, sc, accsi, accs):
            sci[S0] += 1.0  # each pair once: both of its particles count it
            sc[j, S0] += 1.0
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


@pytest.mark.slow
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


class Tracer(Effect):
    """Toy effect that owns everything about itself: a tracer vector q (m/s) per particle, integrated,
    dq_i/dt = (sum_j V_j q_j W_ij - q_i) / tau, started at the initial velocity; a time-step limit
    dt <= [tracer].dt_cap (s); and a counter of the particles with |q| > [tracer].threshold after each step
    (`tracer_fast`). A wall's mirror rows carry q reflected, because q is declared a vector."""

    def options(self, scene):
        return (True, float(scene["tracer"]["dt_cap"]), float(scene["tracer"]["threshold"]))

    def values(self, scene):
        return (float(scene["tracer"]["tau"]),)

    def initialise(self, p, hooks):
        p.tracer_q[:] = p.v

    def row(self, b: Build):
        DIM, S0 = b.dim, b.sc["tracer"]

        @njit(cache=True)
        def row(i, st, sc, counters):
            for a in range(DIM):
                sc[S0 + a] = 0.0
        return self.compiled(b, row)

    def pair(self, b: Build):
        DIM, S0, Q, VOL_ = b.dim, b.sc["tracer"], b.at["tracer_q"], effects.VOL

        @njit(cache=True)
        def pair(i, j, sk, r, r2, hij, wr, inv_rr, dx, dv, gw, st, sci, sc, accsi, accs):
            vol, q = st[VOL_], st[Q]
            for a in range(DIM):  # each pair once: i's sum and j's
                sci[S0 + a] += vol[j] * q[j, a] * wr
                sc[j, S0 + a] += vol[i] * q[i, a] * wr
        return self.compiled(b, pair)

    def finish(self, b: Build):
        DIM, S0, P0, Q, DQ = b.dim, b.sc["tracer"], b.par["tracer"], b.at["tracer_q"], b.at["tracer_dq"]

        @njit(cache=True)
        def finish(i, st, sc, acc, out):
            tau = st[PARAMS][P0]
            for a in range(DIM):
                st[DQ][i, a] = (sc[S0 + a] - st[Q][i, a]) / tau
        return self.compiled(b, finish)

    def dt_limit(self, p, rates, table, opts):
        return opts[1], 0

    def commit(self, q, hooks, opts):
        n = q.n_local
        hooks.counts[0] += int(np.count_nonzero(np.sum(q.tracer_q[:n] ** 2, axis=1) > opts[2] ** 2))


TRACER = Tracer("tracer", "toy tracer vector, integrated, with a time-step limit and a counter",
                params={"tau": 2e-4, "dt_cap": 1.5e-5, "threshold": 0.25}, positive=("tau", "dt_cap"),
                field_specs=(FieldSpec("tracer_q", "vector", "float64", "m/s", "toy tracer"),),
                fields=("tracer_q",), integrated=("tracer_q",), rates={"tracer_q": "tracer_dq"},
                stage_arrays={"tracer_dq": "vector"}, reads=("tracer_q", "tracer_dq"), ghost_fields=("tracer_q",),
                needs_w=True, scratch=2, counters=("tracer_fast",))
TRACER_SCENE = """
[scene]
dim = 2
t_end = 1.5e-3
[effects]
solid_stress = false
tracer = true
[numerics]
courant = 0.2
[materials.gas]
eos = "linear"
K0 = 1.0e4
rho0 = 1000.0
[[bodies]]
shape = "rectangle"
material = "gas"
center = [0.0, 0.0]
size = [6.0e-3, 4.0e-3]
spacing = 5.0e-4
velocity = [0.1, -0.3]
[[walls]]
axis = "y"
position = -2.7e-3
side = "below"
"""


@pytest.mark.slow
def test_tracer_owns_its_field_integration_limit_and_counter(tmp_path):
    """Serial: the declared vector field is allocated, reflected on the wall's mirrors, integrated with the rate
    its terms fill, limits the step, and its counter reaches summary.json."""
    from mpisph.app.run import run_scene
    from mpisph.solver.walls import VECTOR, mirror_kind
    with effects.registered(TRACER):
        sc = scene.resolve(tomllib.loads(TRACER_SCENE))
        assert mirror_kind("tracer_q") == VECTOR
        r = run_scene(sc, tmp_path, quiet=True, max_steps=60)
        sim = r.simulation
        assert sim.dt == 1.5e-5  # the toy's limit is below the sound-speed one (4.1e-5 s)
        q = sim.p.tracer_q
        assert np.all(np.isfinite(q)) and not np.array_equal(q, sim.p.v)  # integrated, apart from v
        # a mirror row holds its source's q with the normal (y) component reversed
        hq = sim.halo()
        src = sim.walls.stages[0][1]
        start = sim.walls.stages[0][0]
        assert len(src) > 0
        np.testing.assert_array_equal(hq.tracer_q[start:start + len(src), 0], hq.tracer_q[src, 0])
        np.testing.assert_array_equal(hq.tracer_q[start:start + len(src), 1], -hq.tracer_q[src, 1])
        fast = r.summary["safeguards"]["tracer_fast"]
        assert 0 < fast <= 60 * len(sim.p)
    assert "tracer_q" not in __import__("mpisph.solver.particles", fromlist=["FIELDS"]).FIELDS  # gone with the effect


@pytest.mark.slow
def test_tracer_on_two_ranks_with_a_wall_equals_one_rank(mpi, tmp_path):
    import json
    path = tmp_path / "tracer.toml"
    path.write_text(TRACER_SCENE)
    effect = f"{__file__}:TRACER"
    runs = [mpi.dump_run(path, 80, tmp_path / f"r{n}.npz", n, effect=effect) for n in (1, 2)]
    mpi.scene_dumps([runs], tmp_path, ranks=2, timeout=600)
    a, b = (np.load(tmp_path / f"r{n}.npz") for n in (1, 2))
    assert int(a["step"]) == int(b["step"]) == 80
    for k in ("x", "v", "rho", "tracer_q"):
        assert np.array_equal(a[k], b[k]), k
    assert json.loads(str(a["counts"])) == json.loads(str(b["counts"]))
    assert json.loads(str(a["counts"]))["tracer"][0] > 0
