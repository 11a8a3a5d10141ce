"""VTU/PVD conversion: files read back by meshio (and pyvista) with the right points and fields, the stress
tensor sigma = -p I + S, the filling factor rho / rho_s, and a .pvd that lists every snapshot in order."""
import math
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest

from mpisph.io import write_snapshot
from mpisph.io.vtu import convert, filling_factor, main_convert, point_data
from mpisph.solver.particles import CORE_FIELDS, Particles

RHO_S = 2000.0


def write_run(out, dim: int, n: int, times=(0.0, 2.5e-5, 5.0e-5)):
    """Snapshots of random particles, materials 0 (porous, rho_s = 2000) and 1 (unknown rho_s)."""
    rng = np.random.default_rng(dim)
    names = CORE_FIELDS + ("S", "p")
    written = []
    for k, t in enumerate(times):
        p = Particles.empty(dim, n, names)
        for name in ("x", "v", "S", "p", "h"):
            p.arrays[name][...] = rng.normal(size=p.arrays[name].shape)
        p.rho[:] = rng.uniform(300.0, 1200.0, n)
        p.mat[:] = np.arange(n) % 2
        p.gid[:] = rng.permutation(n)
        meta = dict(time=t, step=10 * k, dt=1e-7, n_ranks=1, decomposition="serial", scene_toml="",
                    code_version="test", solid_density_by_material=[RHO_S, math.nan])
        write_snapshot(out, k, p, meta)
        written.append(p)
    return written


@pytest.mark.parametrize("dim", [2, 3])
def test_vtu_files_hold_points_and_fields(tmp_path, dim):
    n = 40
    parts = write_run(tmp_path, dim, n)
    (tmp_path / "snap_000009.h5").write_bytes(b"\x89HDF\r\n\x1a\n broken")  # skipped: not complete
    paths = convert(tmp_path)
    assert [p.name for p in paths] == ["snap_000000.vtu", "snap_000001.vtu", "snap_000002.vtu", "snapshots.pvd"]
    for p, path in zip(parts, paths[:-1]):
        m = meshio.read(path)
        assert m.points.shape == (n, 3)
        np.testing.assert_array_equal(m.points[:, :dim], p.x)
        if dim == 2:
            assert not m.points[:, 2].any()  # 2D padded with z = 0
        d = m.point_data
        for key in ("velocity", "density", "filling_factor", "pressure", "stress", "material", "rank", "gid"):
            assert key in d, key
            assert len(d[key]) == n
        assert d["velocity"].shape == (n, 3) and d["stress"].shape == (n, 9)
        np.testing.assert_array_equal(d["gid"], p.gid)
        np.testing.assert_array_equal(d["rank"], 0)
        np.testing.assert_array_equal(d["velocity"][:, :dim], p.v)
        # filling factor: rho / rho_s for material 0; material 1 has no rho_s -> NaN
        porous = p.mat == 0
        np.testing.assert_allclose(d["filling_factor"][porous], p.rho[porous] / RHO_S, rtol=1e-15)
        assert np.isnan(d["filling_factor"][~porous]).all()
        # sigma = -p I + S, 2D padded: S in the x-y block, -p on all three diagonal entries
        sigma = d["stress"].reshape(n, 3, 3)
        want = np.zeros((n, 3, 3))
        want[:, :dim, :dim] = p.S
        want -= p.p[:, None, None] * np.eye(3)
        np.testing.assert_allclose(sigma, want, rtol=0, atol=1e-15)
    root = ET.parse(paths[-1]).getroot()
    sets = root.find("Collection").findall("DataSet")
    assert [s.get("file") for s in sets] == [p.name for p in paths[:-1]]
    assert [float(s.get("timestep")) for s in sets] == [0.0, 2.5e-5, 5.0e-5]


def test_pyvista_reads_the_time_series(tmp_path):
    pv = pytest.importorskip("pyvista")
    write_run(tmp_path, 3, 25)
    paths = convert(tmp_path, tmp_path / "elsewhere")
    reader = pv.PVDReader(str(paths[-1]))
    assert list(reader.time_values) == [0.0, 2.5e-5, 5.0e-5]
    reader.set_active_time_value(5.0e-5)
    mesh = reader.read()[0]
    assert mesh.n_points == 25 and mesh["stress"].shape == (25, 9) and "filling_factor" in mesh.point_data


def test_filling_factor_sources():
    rho = np.array([300.0, 600.0, 2540.0, 500.0, 450.0])
    mat = np.array([0, 0, 1, 2, 3], dtype=np.int32)
    arrays = {"rho": rho, "mat": mat}
    # rho_s > 0: ratio; <= 0: a dense material, phi = 1; NaN or beyond the list: unknown
    phi = filling_factor(arrays, {"solid_density_by_material": [2000.0, 0.0, math.nan]})
    np.testing.assert_allclose(phi[:3], [0.15, 0.30, 1.0], rtol=1e-15)
    assert np.isnan(phi[3:]).all()
    np.testing.assert_allclose(filling_factor(arrays, {"solid_density": 1500.0}), rho / 1500.0, rtol=1e-15)
    assert np.isnan(filling_factor(arrays, {})).all()
    stored = {**arrays, "filling_factor": np.full(5, 0.4)}
    np.testing.assert_array_equal(filling_factor(stored, {"solid_density": 1500.0}), 0.4)


def test_rank_comes_from_the_rank_counts_when_not_stored():
    arrays = {"x": np.zeros((5, 2)), "gid": np.arange(5), "rho": np.ones(5)}
    _, data = point_data(arrays, {"rank_counts": [2, 0, 3]})
    np.testing.assert_array_equal(data["rank"], [0, 0, 2, 2, 2])
    assert "stress" not in data  # neither p nor S stored


def test_main_convert(tmp_path, capsys):
    assert main_convert([str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "no complete snapshot" in err and err.count("\n") == 1
    write_run(tmp_path, 2, 10, times=(0.0,))
    assert main_convert([str(tmp_path), "--out", str(tmp_path / "v")]) == 0
    assert (tmp_path / "v" / "snapshots.pvd").is_file() and (tmp_path / "v" / "snap_000000.vtu").is_file()


def test_main_convert_names_a_skipped_snapshot(tmp_path, capsys):
    write_run(tmp_path, 2, 10, times=(0.0, 1e-5))
    (tmp_path / "snap_000007.h5").write_bytes(b"junk, not HDF5")
    assert main_convert([str(tmp_path)]) == 0
    cap = capsys.readouterr()
    assert "wrote 2 VTU files" in cap.out
    assert "skipped snap_000007.h5" in cap.err and cap.err.count("\n") == 1, cap.err


def test_vtu_field_data_gives_every_array_its_unit(tmp_path):
    write_run(tmp_path, 3, 12, times=(0.0,))
    path = convert(tmp_path)[0]
    m = meshio.read(path)
    units = {k.split(":", 1)[1]: bytes(v.astype(np.uint8)).decode() for k, v in m.field_data.items()}
    assert units["Points"] == "m" and units["velocity"] == "m/s" and units["stress"] == "Pa"
    assert units["density"] == "kg/m^3" and units["filling_factor"] == "1" and units["pressure"] == "Pa"
    assert set(m.point_data) <= set(units), set(m.point_data) - set(units)
