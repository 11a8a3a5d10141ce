"""Von Mises limiting (docs/PHYSICS.md: the Sirono model) and docs/PHYSICS.md check 5: simple shear saturates at sqrt(3 J2) = Y."""
import math

import numpy as np
import pytest

from mpisph.materials import material_table, resolve_material
from mpisph.physics.plasticity import j2, limit_all, limit_deviator
from mpisph.physics.strength import bulk_modulus, shear_modulus, shear_strength

RHO_S = 2000.0


def dust_row(**kw):
    return material_table([resolve_material("dust", {"eos": "sirono", **kw})])[0]


@pytest.mark.parametrize("dim", [2, 3])
def test_j2_is_half_the_double_contraction(dim):
    rng = np.random.default_rng(1)
    S = rng.normal(size=(4, dim, dim))
    for i in range(4):
        assert j2(S, i, dim) == pytest.approx(0.5 * np.sum(S[i] ** 2), rel=1e-14)
    # pure shear s in the x-y plane: J2 = s^2, sqrt(3 J2) = sqrt(3) s
    S = np.zeros((1, dim, dim))
    S[0, 0, 1] = S[0, 1, 0] = 2.0
    assert j2(S, 0, dim) == 4.0


@pytest.mark.parametrize("dim", [2, 3])
def test_limit_deviator_factors(dim):
    S0 = np.zeros((2, dim, dim))
    S0[1, 0, 0], S0[1, 1, 1], S0[1, 0, 1], S0[1, 1, 0] = 300.0, -300.0, 100.0, 100.0
    jj = 0.5 * np.sum(S0[1] ** 2)
    y = 200.0
    for limiter, f_expect in ((0, y * y / (3 * jj)), (1, y / math.sqrt(3 * jj))):
        S = S0.copy()
        f = limit_deviator(S, 1, y, limiter, dim)
        assert f == pytest.approx(f_expect, rel=1e-14) and f < 1.0
        assert np.allclose(S[1], f_expect * S0[1], rtol=1e-14, atol=0)
        assert limit_deviator(S, 0, y, limiter, dim) == 1.0 and not S[0].any()  # J2 = 0
        S = S0.copy()
        assert limit_deviator(S, 1, math.inf, limiter, dim) == 1.0 and np.array_equal(S, S0)  # Y = inf
        assert limit_deviator(S, 1, 1e4, limiter, dim) == 1.0 and np.array_equal(S, S0)  # inside
    S = S0.copy()
    limit_deviator(S, 1, y, 1, dim)
    assert math.sqrt(3 * j2(S, 1, dim)) == pytest.approx(y, rel=1e-14)


def integrate_shear(eps, mu, y, limiter, dim, dt, n_steps):
    """Explicit Euler of dS/dt = 2 mu (eps - tr(eps)/d I) on one particle, limiting after each step."""
    dev = eps - np.trace(eps) / dim * np.eye(dim)
    S = np.zeros((1, dim, dim))
    vm = np.empty(n_steps)
    for n in range(n_steps):
        S[0] += dt * 2.0 * mu * dev
        limit_deviator(S, 0, y, limiter, dim)
        vm[n] = math.sqrt(3.0 * j2(S, 0, dim))
    return vm, S[0], dev


def strain_rate(kind, dim):
    e = np.zeros((dim, dim))
    if kind == "simple":  # v_x = gamma_dot y with gamma_dot = 1/s
        e[0, 1] = e[1, 0] = 0.5
    else:  # shear plus a volumetric part that the trace removal must drop
        e[0, 0], e[1, 1], e[0, 1], e[1, 0] = 0.7, -0.2, 0.3, 0.3
        if dim == 3:
            e[2, 2], e[1, 2], e[2, 1] = 0.4, -0.25, -0.25
    return e


def vm_rate(mu, dev):
    return 2.0 * mu * math.sqrt(1.5 * np.sum(dev ** 2))  # d sqrt(3 J2)/dt while elastic


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kind", ["simple", "mixed"])
def test_shear_radial_return_saturates_exactly(dim, kind):
    phi = 0.15
    row = dust_row(limiter="radial")
    y = shear_strength(phi, row)  # 198 Pa
    mu = shear_modulus(bulk_modulus(phi * RHO_S, row), row)  # 150 kPa
    eps = strain_rate(kind, dim)
    rate = vm_rate(mu, eps - np.trace(eps) / dim * np.eye(dim))
    t_y = y / rate
    dt = t_y / 500.0
    vm, S, dev = integrate_shear(eps, mu, y, 1, dim, dt, 1500)
    n_el = int(t_y / dt * (1 - 1e-9))
    t = dt * np.arange(1, n_el + 1)
    assert np.allclose(vm[:n_el], rate * t, rtol=1e-12, atol=0)  # elastic: linear in time
    assert np.all(np.abs(vm[n_el + 1:] / y - 1.0) < 1e-12)  # then exactly on the yield surface
    assert np.trace(S) == pytest.approx(0.0, abs=1e-12 * y)  # deviatoric
    assert np.allclose(S / np.linalg.norm(S), dev / np.linalg.norm(dev), rtol=0, atol=1e-12)  # coaxial


@pytest.mark.parametrize("dim", [2, 3])
def test_shear_benz_asphaug_converges_to_y(dim):
    phi = 0.15
    row = dust_row()  # Benz-Asphaug default
    y = shear_strength(phi, row)
    mu = shear_modulus(bulk_modulus(phi * RHO_S, row), row)
    eps = strain_rate("simple", dim)
    rate = vm_rate(mu, eps - np.trace(eps) / dim * np.eye(dim))
    errs = []
    for n_per in (200, 400, 800):
        dt = y / rate / n_per
        vm, _, _ = integrate_shear(eps, mu, y, 0, dim, dt, 20 * n_per)
        d = rate * dt  # increment of sqrt(3 J2) per step
        # once limited, Benz-Asphaug stays within one increment below Y (it scales to Y^2/sqrt(3 J2) <= Y)
        sat = vm[n_per + 1:]
        assert np.all(sat <= y * (1 + 1e-12)) and np.all(sat >= y - d * (1 + 1e-9))
        # s -> Y^2/(s + d) oscillates onto its fixed point (sqrt(d^2 + 4 Y^2) - d)/2 = Y - d/2 + O(d^2), the
        # oscillation decaying as (1 - d/Y)^steps: after 19 n_per steps it is below 1e-8 of d
        assert vm[-1] == pytest.approx((math.sqrt(d * d + 4 * y * y) - d) / 2, rel=1e-9)
        errs.append(1.0 - vm[-1] / y)
    # first order in dt: the gap to Y halves with dt
    assert errs[0] / errs[1] == pytest.approx(2.0, rel=0.01)
    assert errs[1] / errs[2] == pytest.approx(2.0, rel=0.01)
    assert errs[-1] < 1e-3


@pytest.mark.parametrize("model,extra", [("sqrt", {}), ("sigma", {}), ("tensile", {}),
                                         ("general", {"shear_C": 1.5, "shear_beta": 0.3}),
                                         ("constant", {"yield_strength": 800.0})])
@pytest.mark.parametrize("dim", [2, 3])
def test_shear_each_model_saturates_at_its_y(model, extra, dim):
    phi = 0.23
    row = dust_row(shear_model=model, limiter="radial", **extra)
    y = shear_strength(phi, row)
    mu = shear_modulus(bulk_modulus(phi * RHO_S, row), row)
    eps = strain_rate("simple", dim)
    dt = y / vm_rate(mu, eps) / 100.0
    vm, _, _ = integrate_shear(eps, mu, y, 1, dim, dt, 300)
    assert np.all(np.abs(vm[120:] / y - 1.0) < 1e-12)


def test_limit_all_counts_and_skips_unlimited_materials():
    table = material_table([resolve_material("dust", {"eos": "sirono"}),
                            resolve_material("glass", {"eos": "murnaghan"}),
                            resolve_material("steel", {"eos": "linear", "shear_model": "constant",
                                                       "yield_strength": 1.0e3, "limiter": "radial"})])
    dim = 3
    mat = np.array([0, 0, 1, 2, 2, 0], dtype=np.int32)
    rho = np.array([300.0, 460.0, 2540.0, 1000.0, 1000.0, 300.0])
    S = np.zeros((6, dim, dim))
    y_dust = [shear_strength(0.15, table[0]), shear_strength(0.23, table[0])]
    S[0, 0, 1] = S[0, 1, 0] = 2.0 * y_dust[0] / math.sqrt(3)  # outside: sqrt(3 J2) = 2 Y
    S[1, 0, 1] = S[1, 1, 0] = 0.5 * y_dust[1] / math.sqrt(3)  # inside
    S[2, 0, 1] = S[2, 1, 0] = 1.0e9  # glass, no shear strength
    S[3, 0, 0], S[3, 1, 1] = 2.0e3, -2.0e3  # sqrt(3 J2) = sqrt(3) 2e3 > 1e3
    S[4, 0, 0], S[4, 1, 1] = 1.0, -1.0
    S[5, 0, 1] = S[5, 1, 0] = 1.0e6  # ghost beyond n: untouched
    S0 = S.copy()
    assert limit_all(5, mat, rho, S, table, dim) == 2
    assert np.allclose(S[0], S0[0] * 0.25, rtol=1e-14, atol=0)  # Benz-Asphaug: (Y / 2Y)^2
    assert math.sqrt(3 * j2(S, 3, dim)) == pytest.approx(1.0e3, rel=1e-14)
    for i in (1, 2, 4, 5):
        assert np.array_equal(S[i], S0[i])
