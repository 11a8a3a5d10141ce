"""Kernel normalisation, gradient and support (cubic B-spline, Wendland C2, cubic with the Thomas-Couchman
gradient; 2D and 3D)."""
import math

import numpy as np
import pytest

from mpisph.physics.kernels import CUBIC, CUBIC_TC, WENDLAND_C2, dw_dr, dw_shape, norm, w


@pytest.mark.parametrize("kind", [CUBIC, WENDLAND_C2])
@pytest.mark.parametrize("dim", [2, 3])
def test_normalisation(kind, dim):
    h = 1.7e-5
    r = np.linspace(0.0, 2.0 * h, 20001)
    vals = np.array([w(x, h, dim, kind) for x in r])
    shell = 2 * math.pi * r if dim == 2 else 4 * math.pi * r * r
    integral = np.trapezoid(vals * shell, r)
    assert abs(integral - 1.0) < 1e-7  # trapezoid error ~ (dr/h)^2 ~ 1e-8


@pytest.mark.parametrize("kind", [CUBIC, WENDLAND_C2])
@pytest.mark.parametrize("dim", [2, 3])
def test_gradient_matches_finite_difference_and_support(kind, dim):
    h = 2.0e-5
    for q in np.linspace(0.05, 1.95, 39):
        r = q * h
        eps = 1e-6 * h
        fd = (w(r + eps, h, dim, kind) - w(r - eps, h, dim, kind)) / (2 * eps)
        assert dw_dr(r, h, dim, kind) == pytest.approx(fd, rel=1e-6, abs=1e-9 * abs(w(0.0, h, dim, kind)) / h)
        assert dw_dr(r, h, dim, kind) <= 0.0
    assert w(2.0 * h, h, dim, kind) == 0.0 and dw_dr(2.0 * h, h, dim, kind) == 0.0
    assert w(2.5 * h, h, dim, kind) == 0.0


def test_cubic_central_value():
    h = 1.0
    assert w(0.0, h, 3, CUBIC) == pytest.approx(1.0 / math.pi)
    assert w(0.0, h, 2, CUBIC) == pytest.approx(10.0 / (7.0 * math.pi))


@pytest.mark.parametrize("dim", [2, 3])
def test_thomas_couchman_gradient(dim):
    """Same W as the cubic; dW/dr equal to the cubic's for q >= 2/3, held at its extreme -norm/h below (so a close
    pair repels), continuous at q = 2/3 where the cubic's |dW/dq| peaks at 1."""
    h = 3.0e-5
    for q in np.linspace(0.0, 1.99, 200):
        assert w(q * h, h, dim, CUBIC_TC) == w(q * h, h, dim, CUBIC)
        if q >= 2.0 / 3.0:
            assert dw_dr(q * h, h, dim, CUBIC_TC) == dw_dr(q * h, h, dim, CUBIC)
            assert dw_shape(q, CUBIC_TC) == dw_shape(q, CUBIC)
        else:
            assert dw_dr(q * h, h, dim, CUBIC_TC) == -norm(h, dim, CUBIC) / h
            assert dw_dr(q * h, h, dim, CUBIC) > dw_dr(q * h, h, dim, CUBIC_TC)
    assert dw_shape(2.0 / 3.0 - 1e-12, CUBIC) == pytest.approx(-1.0, abs=1e-9)
