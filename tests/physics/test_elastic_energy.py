"""The elastic energy (mpisph/physics/elastic_energy.py): the bulk part is the work p/rho^2 drho stored along a
linear elastic branch (checked against a numerical quadrature, and against p^2/(2K) at small strain), the shear part
S:S/(4 mu) is mu eps:eps of a pure shear, mu is the material's own (a dense solid's fixed mu, Sirono's MU_RATIO K),
and the integrator benchmark's energy is that of the same function."""
from types import SimpleNamespace

import numpy as np
import pytest

from mpisph.materials import material_table, resolve_material
from mpisph.solver.particles import Particles
from mpisph.physics import elastic_energy as ee

K = 1.0e5  # Pa
RHO_REF = 300.0  # kg/m^3


@pytest.mark.parametrize("x", [-0.3, -0.02, 1e-4, 0.05, 0.6])
def test_bulk_part_is_the_work_stored_along_the_branch(x):
    """rho * int_{rho_ref}^{rho} p/rho'^2 drho' (J/m^3), p = K (rho'/rho_ref - 1), by a fine trapezoid rule."""
    rho = RHO_REF * (1.0 + x)
    r = np.linspace(RHO_REF, rho, 200001)
    f = K * (r / RHO_REF - 1.0) / r ** 2
    work = rho * float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(r)))
    assert ee.bulk_density(K * x, K) == pytest.approx(work, rel=1e-7)


def test_bulk_part_is_the_linear_elastic_one_at_small_strain():
    for x in (1e-3, -1e-3):
        assert ee.bulk_density(K * x, K) == pytest.approx((K * x) ** 2 / (2.0 * K), rel=1e-3)
    assert ee.bulk_density(0.0, K) == 0.0 and ee.bulk_density(5.0, 0.0) == 0.0  # no modulus: nothing stored


def test_shear_part_of_a_pure_shear():
    """S = 2 mu eps for eps_xy = eps_yx = g: S:S/(4 mu) = mu eps:eps = 2 mu g^2."""
    mu, g = 4.0e4, 3e-3
    S = np.zeros((3, 3))
    S[0, 1] = S[1, 0] = 2.0 * mu * g
    assert ee.shear_density(S, mu) == pytest.approx(2.0 * mu * g ** 2, rel=1e-14)
    assert ee.shear_density(S, 0.0) == 0.0
    assert ee.density(1.0e3, K, S, mu) == pytest.approx(ee.bulk_density(1.0e3, K) + 2.0 * mu * g ** 2, rel=1e-14)


def test_the_shear_modulus_is_the_materials_own():
    """A linear solid's energy uses its `mu`; a Sirono dust's MU_RATIO K of the particle's stored K."""
    table = material_table([resolve_material("el", {"eos": "linear", "rho0": 1000.0, "K0": 1.0e6, "mu": 2.0e5}),
                            resolve_material("dust", {"eos": "sirono"})])
    S = np.zeros((2, 3, 3))
    S[:, 0, 1] = S[:, 1, 0] = 100.0
    ss = 2 * 100.0 ** 2
    Ks = np.array([1.0e6, 5.0e3])
    e = ee.particle_energies(np.array([2.0, 3.0]), np.array([1000.0, 500.0]), np.zeros(2), Ks, S,
                             np.array([0, 1]), table)
    assert e[0] == pytest.approx(2.0 / 1000.0 * ss / (4.0 * 2.0e5), rel=1e-14)
    assert e[1] == pytest.approx(3.0 / 500.0 * ss / (4.0 * 0.5 * 5.0e3), rel=1e-14)  # mu_ratio 0.5 (default)


def test_the_benchmarks_energy_is_the_integral_of_the_linear_eos():
    """bench energy on a linear solid: sum m K0/rho0 (ln(rho/rho0) + rho0/rho - 1) + V S:S/(4 mu)."""
    from mpisph.app.bench.energy import elastic_energy
    table = material_table([resolve_material("el", {"eos": "linear", "rho0": 1000.0, "K0": 1.0e6, "mu": 2.0e5})])
    n = 50
    rng = np.random.default_rng(1)
    p = Particles.empty(3, n, ("gid", "mat", "x", "v", "m", "h", "rho", "S"))
    p.m[:] = rng.uniform(1e-6, 2e-6, n)
    p.rho[:] = 1000.0 * (1.0 + rng.uniform(-0.02, 0.02, n))
    S = rng.normal(0.0, 1e3, (n, 3, 3))
    p.S[:] = 0.5 * (S + S.transpose(0, 2, 1))
    sim = SimpleNamespace(p=p, pl=SimpleNamespace(table=table))
    r = p.rho / 1000.0
    want = np.sum(p.m * 1.0e6 / 1000.0 * (np.log(r) + 1.0 / r - 1.0))
    want += np.sum(p.m / p.rho * np.einsum("iab,iab->i", p.S, p.S) / (4.0 * 2.0e5))
    assert elastic_energy(sim) == pytest.approx(want, rel=1e-9)
