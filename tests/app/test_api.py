"""The Python API (mpisph.app.api, mpisph.stop): a scene built in Python is the TOML scene, converts to TOML and back,
fails with the TOML path's errors; runs stop where their rule says, on every rank alike; the README's example runs
as written on 2 ranks."""
import re
import sys

import numpy as np
import pytest

import mpisph
from mpisph import jobs
from mpisph.scene import reader as scene
from mpisph import stop  # the public name (mpisph.solver.stop)
from mpisph.errors import ConfigError
from mpi_helpers import ROOT, checked, run_python


def default_in_python() -> "mpisph.Scene":
    """jobs/default.toml written with the builder."""
    s = mpisph.Scene("default", dim=3, t_end=4.0e-3,
                     description="bouncing porous aggregate, 1 mm, phi 0.15, 0.2 m/s onto a rigid wall "
                                 "(reduced resolution)")
    s.numerics(h_over_dx=1.3, courant=0.3)
    s.effects(solid_stress=True, porosity=True, plasticity=True, tensorial_correction=True, contact=True,
              viscosity="contact")
    s.material("dust", eos="sirono", K0=1.0e4)
    s.body("aggregate", "sphere", "dust", radius=0.5e-3, spacing=8.333333333333333e-5,
           center=np.array([0.0, 0.0, 0.55e-3]), velocity=[0.0, 0.0, -0.2])
    s.wall(axis="z", position=0.0, side="below", adhesion=False, slip=False, alpha=1.0)
    s.section("contact", weld_pressure=3.0e3)
    s.output(every_time=2.0e-4)
    return s.diagnostics("bounce")


def test_builder_gives_the_toml_scene():
    assert default_in_python().resolve() == scene.load(jobs.path("default"))


def test_load_and_to_toml_round_trip():
    s = mpisph.Scene.load("two_aggregates", ["bodies.upper.velocity=[0.0, 0.0, -0.5]"])
    r = s.resolve()
    assert r["bodies"][0]["velocity"] == [0.0, 0.0, -0.5]
    assert mpisph.Scene.from_toml(s.to_toml()).resolve() == r


def test_set_addresses_keys_by_path():
    s = default_in_python().set("bodies.aggregate.velocity", np.array([0.0, 0.0, -1.0])).set("numerics.courant", 0.2)
    r = s.resolve()
    assert r["bodies"][0]["velocity"] == [0.0, 0.0, -1.0] and r["numerics"]["courant"] == 0.2


def test_errors_are_the_toml_paths():
    with pytest.raises(ConfigError) as api_err:
        default_in_python().numerics(courrant=0.2).resolve()
    with pytest.raises(ConfigError) as toml_err:
        scene.load(jobs.path("default"), ["numerics.courrant=0.2"])
    strip = lambda e: re.sub(r"^[^:]*: ", "", str(e.value))  # noqa: E731 - the source name differs
    assert strip(api_err) == strip(toml_err) and "courant" in strip(api_err)
    assert "\n" not in str(api_err.value)
    with pytest.raises(ConfigError, match="allowed a Scene"):
        mpisph.run(42)


def test_stop_rules_refuse_bad_values():
    for bad in (lambda: stop.after_steps(0), lambda: stop.at_time(-1.0), lambda: stop.when(3),
                lambda: stop.when(bool, every=0), lambda: stop.separated(hold=-1)):
        with pytest.raises(ValueError):
            bad()


def _small():
    return default_in_python().output(every_time=0.0, every_steps=5)


def test_run_stops_at_its_rule_and_returns_arrays(tmp_path):
    seen = []
    res = mpisph.run(_small(), tmp_path / "a", stop=stop.after_steps(12), observe=lambda sim: seen.append(sim.step),
                     every=4)
    assert res.stopped_by == "after 12 steps" and res.summary["steps"] == 12
    assert seen == [4, 8, 12]
    assert res.series["t_s"].shape == res.series["v_normal_m_s"].shape == (12,)
    parts = res.particles()
    assert parts["x"].shape == (895, 3) and np.all(np.diff(parts["gid"]) > 0)
    snap = res.snapshot(-1)  # steps 0, 5, 10 and the end
    assert snap["step"] == 12 and np.array_equal(snap["x"], parts["x"])
    assert [mpisph.read_snapshot(p)["step"] for p in res.snapshots()] == [0, 5, 10, 12]
    # a rule of this rank's particles, or'ed with one of time: the first that holds stops the run
    lowest = stop.when(lambda sim: sim.p.x[: sim.p.n_local, 2].min() < 0.3e-3, name="low")
    res2 = mpisph.run(_small(), tmp_path / "b", stop=lowest | stop.at_time(1.0e-3))
    z = res2.particles()["x"][:, 2].min()
    assert res2.stopped_by == "low" and z < 0.3e-3
    assert res2.summary["simulated_time_s"] < 1.0e-3


@pytest.mark.parametrize("rule", ["separated", "recaptured"])
def test_separated_and_recaptured_need_a_bounce(tmp_path, rule):
    s = _small().diagnostics("none")
    with pytest.raises(ConfigError, match=f"stop rule '{rule}': needs diagnostics.kind = 'bounce'"):
        mpisph.run(s, tmp_path, stop=getattr(stop, rule)())


def readme_example() -> str:
    text = (ROOT / "README.md").read_text()
    m = re.search(r"<!-- readme-example: two_bodies.py -->\n```python\n(.*?)```", text, re.S)
    assert m, "README: the example block is missing"
    return m.group(1)


@pytest.mark.slow
def test_readme_example_on_two_ranks(mpi, tmp_path):
    (tmp_path / "two_bodies.py").write_text(readme_example())
    out = checked(run_python("two_bodies.py", ranks=2, timeout=600, cwd=tmp_path)).stdout
    assert (tmp_path / "runs" / "two_bodies" / "v_rel.png").is_file()
    line = [x for x in out.splitlines() if x.startswith("separated e =")]
    assert len(line) == 1, out  # printed once, on the root
    e = float(line[0].split("=")[1])
    assert 0.0 < e < 1.0  # an inelastic bounce: they separate, with less than the approach speed
    summary = mpisph.load_result(tmp_path / "runs" / "two_bodies")
    assert summary["ranks"] == 2 and summary["stopped_by"] == "separated"
    assert summary["simulated_time_s"] < 8e-3  # stopped before t_end


def _per_rank_lines(folder, ranks: int) -> str:
    """The lines the ranks of a script wrote to rank<r>.txt, one per line ('' for a rank that wrote none)."""
    return "\n".join((folder / f"rank{r}.txt").read_text() if (folder / f"rank{r}.txt").exists() else ""
                     for r in range(ranks))


@pytest.mark.slow
def test_a_local_rule_stops_every_rank_on_the_same_step(mpi, tmp_path):
    """A rule true on rank 1 only: both ranks leave at the same step (no rank waits in a collective)."""
    script = tmp_path / "one_rank.py"
    script.write_text(
        "import sys, mpisph\nfrom mpisph import stop\n"
        f"sys.path.insert(0, {str(ROOT / 'tests')!r}); sys.path.insert(0, {str(ROOT / 'tests' / 'app')!r})\n"
        "from test_api import _small\n"
        "r = mpisph.run(_small(), 'out', stop=stop.when(lambda sim: sim.domain.rank == 1 and sim.step >= 7))\n"
        "rank = r.simulation.domain.rank\n"
        "open(f'rank{rank}.txt', 'w').write(f'rank {rank} step {r.simulation.step} {r.stopped_by}')\n")
    checked(run_python(script.name, ranks=2, timeout=300, cwd=tmp_path))
    out = _per_rank_lines(tmp_path, 2)  # one file per rank: two ranks' stdout may interleave mid-line
    steps = sorted(re.findall(r"rank (\d) step (\d+) (\S+)", out))
    assert steps == [("0", "7", "<lambda>"), ("1", "7", "<lambda>")], out


def test_import_mpisph_loads_no_mpi():
    code = "import sys, mpisph; mpisph.stop; assert 'mpi4py' not in sys.modules and 'h5py' not in sys.modules"
    checked(run_python("-c", code, timeout=120))
    assert sys.modules.get("mpisph.app.api") is not None  # this module's use of mpisph.Scene loaded it


def test_a_measured_map_travels_with_the_scene(tmp_path):
    """A body's filling factor given as arrays: saved as TOML plus the data file it names, read back the same,
    and the run's folder holds both (scene.toml names the copy beside it)."""
    from mpisph.scene.initial_fields import GridField
    vals = np.linspace(0.14, 0.18, 5)[:, None, None] * np.ones((5, 5, 5))  # phi rising along x
    g = GridField(vals, (-0.6e-3, -0.6e-3, -0.05e-3), 0.3e-3)
    s = _small()
    s.raw["bodies"] = []
    s.body("aggregate", "sphere", "dust", radius=0.5e-3, spacing=0.5e-3 / 4, center=[0.0, 0.0, 0.55e-3],
           velocity=[0.0, 0.0, -0.2], phi_field=g)
    path = s.save(tmp_path / "scene" / "map.toml")
    again = scene.load(path)
    assert again["bodies"][0]["phi_file"] == str((tmp_path / "scene" / "default_aggregate_phi.npz").resolve())
    res = mpisph.run(s, tmp_path / "run", stop=stop.after_steps(2))
    x, rho = res.particles()["x"], res.particles()["rho"]
    from mpisph.scene.geometry import build_bodies
    built = build_bodies(again)
    assert np.array_equal(built["rho"], g.value(built["x"]) * 2000.0)  # phi rho_s, from the map
    assert np.corrcoef(x[:, 0], rho)[0, 1] > 0.9  # denser where the map says (after 2 steps)
    written = (tmp_path / "run" / "scene.toml").read_text()
    assert 'phi_file = "default_aggregate_phi.npz"' in written and (tmp_path / "run" / "default_aggregate_phi.npz").is_file()


def test_random_field_keys(tmp_path):
    from mpisph.scene.geometry import build_bodies
    from mpisph.errors import SceneWarning
    s = _small().set("bodies.aggregate.phi_std", 0.01).set("bodies.aggregate.phi_correlation_length", 3.0e-4)
    phi = build_bodies(s.resolve())["rho"] / 2000.0
    # one draw over a body ~3 correlation lengths across: its spread is below the field's, its mean near phi0
    assert 0.003 < phi.std() < 0.012 and abs(phi.mean() - 0.15) < 0.01
    with pytest.raises(ConfigError, match="phi_correlation_length"):
        _small().set("bodies.aggregate.phi_std", 0.02).resolve()
    with pytest.raises(ConfigError, match="phi_std"):
        _small().set("bodies.aggregate.phi_std", -1.0).resolve()
    with pytest.warns(SceneWarning, match="below 2 h"):
        _small().set("bodies.aggregate.phi_std", 0.02).set("bodies.aggregate.phi_correlation_length",
                                                            1.0e-4).resolve()


@pytest.mark.slow
def test_a_bad_scene_under_mpirun_raises_on_every_rank(mpi, tmp_path):
    """An error every rank raises together reaches every rank's script as the exception (no abort cuts it off)."""
    script = tmp_path / "bad.py"
    script.write_text(
        "import mpisph\nfrom mpisph.errors import ConfigError\n"
        "s = mpisph.Scene.load('default').numerics(courrant=0.2)\n"
        "try:\n    mpisph.run(s, 'out')\nexcept ConfigError as e:\n"
        "    rank = mpisph.world().rank\n"
        "    open(f'rank{rank}.txt', 'w').write(f'rank {rank} caught {\"courant\" in str(e)}')\n")
    checked(run_python(script.name, ranks=2, timeout=300, cwd=tmp_path))
    out = _per_rank_lines(tmp_path, 2)
    assert sorted(re.findall(r"rank (\d) caught (True|False)", out)) == [("0", "True"), ("1", "True")], out
