"""The order of the effects (mpisph/effects/__init__.py, `Effect.after`): an effect that needs another's stage data
before its own terms names it in `after`; a registry that puts it earlier is refused, with one line, when the loop
is built (`pipeline.build`) or when a test registers an effect."""
import pytest

from mpisph import effects
from mpisph.solver import pipeline
from mpisph.scene import reader as scene
from mpisph.effects import Effect


def two_blocks():
    return scene.resolve({"scene": {"dim": 2}, "materials": {"gas": {"eos": "linear", "K0": 1e4, "rho0": 1000.0}},
                          "bodies": [{"shape": "rectangle", "material": "gas", "center": [0.0, 0.0],
                                      "size": [2e-3, 2e-3], "spacing": 5e-4}]})


def test_the_registry_as_written_keeps_every_declared_order():
    effects.check_order()
    place = {e.name: k for k, e in enumerate(effects.REGISTRY)}
    declared = {e.name: e.after for e in effects.REGISTRY if e.after}
    # the limited deviator: solid_stress copies S into Slim, plasticity limits it, artificial stress reads it
    assert declared["plasticity"] == ("solid_stress",)
    assert set(declared["artificial_stress"]) == {"solid_stress", "plasticity"}
    assert all(place[a] < place[e] for e, names in declared.items() for a in names)


def test_a_misordered_registry_is_refused_when_the_loop_is_built(monkeypatch):
    sc = two_blocks()  # resolved with the registry as written
    reader = Effect("toy_reader", "reads the toy writer's stage array", after=("toy_writer",))
    writer = Effect("toy_writer", "fills a stage array")
    monkeypatch.setattr(effects, "REGISTRY", [*effects.REGISTRY, reader, writer])
    with pytest.raises(ValueError, match="^effect 'toy_reader' needs the stage data of 'toy_writer' before it .* "
                                         "move 'toy_reader' after 'toy_writer'$"):
        pipeline.build(sc)
    effects.check_order([*effects.REGISTRY[:-2], writer, reader])  # the same effects in the declared order


def test_the_real_effects_reordered_are_refused(monkeypatch):
    sc = two_blocks()
    order = [e for e in effects.REGISTRY if e.name != "solid_stress"]
    monkeypatch.setattr(effects, "REGISTRY", order + [effects.by_name("solid_stress")])
    with pytest.raises(ValueError, match="effect 'plasticity' needs the stage data of 'solid_stress'"):
        pipeline.build(sc)


def test_an_unknown_name_in_after_is_refused_on_registration():
    typo = Effect("toy_typo", "names an effect that does not exist", after=("porosty",))
    with pytest.raises(ValueError, match="after = \\('porosty',\\) names 'porosty', not in the registry"):
        with effects.registered(typo):
            pass
    assert typo not in effects.REGISTRY
