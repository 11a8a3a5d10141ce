"""Scene files: defaults, validation with one-line messages, effect dependencies, overrides, TOML round trip."""
import tomllib

import pytest

from mpisph import jobs
from mpisph.scene import reader as scene
from mpisph.errors import ConfigError


def raw():
    return tomllib.loads(jobs.path("porous_collision").read_text())


def test_defaults_and_round_trip():
    s = scene.resolve(raw())
    assert s["numerics"]["kernel"] == "cubic" and s["effects"]["viscosity"] == "off"
    assert s["materials"]["dust"]["pm"] == 1.3e3 and s["materials"]["dust"]["phi2"] == 0.58
    again = scene.resolve(tomllib.loads(scene.to_toml(s)))
    assert again == s


@pytest.mark.parametrize("patch, message", [
    (lambda r: r["numerics"].__setitem__("courant", -1.0), "numerics.courant = -1.0: must be > 0"),
    (lambda r: r["numerics"].__setitem__("kernel", "gauss"), "numerics.kernel = 'gauss': allowed cubic, wendland_c2"),
    (lambda r: r.__setitem__("efects", {}), "unknown key 'efects'; did you mean 'effects'?"),
    (lambda r: r["materials"]["dust"].__setitem__("K0", -5.0), "materials.dust.K0 = -5.0: must be a finite number > 0"),
    (lambda r: r["materials"]["dust"].update(phi1=0.6), "need 0 <= phi1 < phi2 < 1"),
    (lambda r: r["materials"]["dust"].__setitem__("Kzero", 1.0), "unknown key 'Kzero'"),
    (lambda r: r["bodies"][0].__setitem__("material", "glass"), "bodies.left.material = 'glass': allowed dust"),
    (lambda r: r["effects"].__setitem__("porosity", False), "eos = 'sirono' needs effects.porosity = true"),
    (lambda r: r["effects"].__setitem__("viscosity", "all"), "needs a material with alpha > 0"),
])
def test_bad_input_is_one_line_naming_key(patch, message):
    r = raw()
    patch(r)
    with pytest.raises(ConfigError) as e:
        scene.resolve(r)
    assert message in str(e.value)
    assert "\n" not in str(e.value)


def test_plasticity_needs_strength_model():
    r = {"scene": {"dim": 3}, "effects": {"plasticity": True},
         "materials": {"rubber": {"eos": "linear"}},
         "bodies": [{"shape": "sphere", "material": "rubber", "radius": 1e-3, "spacing": 2e-4}]}
    with pytest.raises(ConfigError, match="needs a material with a strength model"):
        scene.resolve(r)


def test_overrides_by_name_and_type():
    r = scene.apply_overrides(raw(), ["numerics.courant=0.2", "bodies.right.velocity=[-1.0, 0, 0]",
                                      "materials.dust.shear_model=tensile"])
    s = scene.resolve(r)
    assert s["numerics"]["courant"] == 0.2
    assert s["bodies"][1]["velocity"] == [-1.0, 0.0, 0.0]
    assert s["materials"]["dust"]["shear_model"] == "tensile"
    with pytest.raises(ConfigError, match="no entry 'middle'"):
        scene.apply_overrides(raw(), ["bodies.middle.radius=1"])


def test_porosity_needs_a_sigma_curve_material():
    r = {"scene": {"dim": 3}, "effects": {"porosity": True},
         "materials": {"rubber": {"eos": "linear"}},
         "bodies": [{"shape": "sphere", "material": "rubber", "radius": 1e-3, "spacing": 2e-4}]}
    with pytest.raises(ConfigError, match=r"effects.porosity = true: needs a material with eos = 'sirono'"):
        scene.resolve(r)
