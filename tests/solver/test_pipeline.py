"""Effects only where a scene asks for them: a disabled effect allocates no field, is not a stage, and leaves
the compiled options exactly as if the scene had never named it."""
import tomllib

from mpisph import jobs
from mpisph.solver import pipeline
from mpisph.scene import reader as scene
from mpisph.solver.simulation import initial_particles


def elastic(**effects):
    raw = {"scene": {"dim": 3}, "effects": {"solid_stress": True, **effects},
           "materials": {"rubber": {"eos": "linear"}},
           "bodies": [{"shape": "sphere", "material": "rubber", "radius": 3e-4, "spacing": 1e-4}]}
    return scene.resolve(raw)


def test_off_is_absent():
    off = pipeline.build(elastic(xsph=False, gravity=False, artificial_stress=False, tensorial_correction=False))
    absent = pipeline.build(elastic())
    assert off.options == absent.options and off.fields == absent.fields and off.stages == absent.stages


def test_disabled_effects_allocate_nothing():
    pl = pipeline.build(elastic())
    p = initial_particles(elastic(), pl)
    for name in ("rho0p", "K", "rho_cp", "rho_cm", "alpha", "boundary", "body"):
        assert name not in p.names
    assert {"sirono", "von_mises", "viscosity", "contact_alpha", "rigid", "walls"}.isdisjoint(pl.stages)
    porous = scene.resolve(tomllib.loads(jobs.path("bead_drop_2d").read_text()))
    pl2 = pipeline.build(porous)
    assert {"rho0p", "K", "rho_cp", "rho_cm", "alpha", "boundary"} <= set(pl2.fields)
    assert {"sirono", "von_mises", "contact_alpha", "viscosity", "gravity"} <= set(pl2.stages)
    assert "body" not in pl2.fields  # the glass bead is elastic unless rigid = true
    rigid = scene.resolve(scene.apply_overrides(tomllib.loads(jobs.path("bead_drop_2d").read_text()),
                                                ["materials.glass.rigid=true"]))
    assert "body" in pipeline.build(rigid).fields and "rigid" in pipeline.build(rigid).stages
