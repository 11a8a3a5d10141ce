"""SPH smoothing kernels W(r, h) with support 2h, in 2D and 3D (docs/PHYSICS.md: Solid SPH).

Cubic B-spline (Monaghan & Lattanzio 1985): W = sigma_d (1 - 1.5 q^2 + 0.75 q^3) for q < 1,
sigma_d 0.25 (2 - q)^3 for 1 <= q < 2, q = r/h, sigma_d = 10/(7 pi h^2) (2D), 1/(pi h^3) (3D).
Wendland C2 (Wendland 1995; Dehnen & Aly 2012), support 2h: W = sigma_d (1 - q/2)^4 (1 + 2 q),
sigma_d = 7/(4 pi h^2) (2D), 21/(16 pi h^3) (3D). W has units 1/m^d; dW/dr 1/m^(d+1).
Cubic with the Thomas & Couchman (1992) gradient ("cubic_tc"): W is the cubic B-spline, but dW/dq is held at its
extreme value -1 for q < 2/3 instead of falling to 0 at q = 0, so close pairs (and a particle and its mirror image
at a wall) keep repelling: no pairing of compressed particles. Unchanged for q >= 2/3, i.e. at the undisturbed
spacing h/1.3 = 0.77 h.
"""
import math

from numba import njit

CUBIC = 0
WENDLAND_C2 = 1
CUBIC_TC = 2
KERNELS = {"cubic": CUBIC, "wendland_c2": WENDLAND_C2, "cubic_tc": CUBIC_TC}
SUPPORT = 2.0  # kernel support radius in units of h


@njit(cache=True)
def norm(h, dim, kind):
    """Normalisation sigma_d / h^d of kernel `kind`."""
    if kind != WENDLAND_C2:
        return 10.0 / (7.0 * math.pi * h * h) if dim == 2 else 1.0 / (math.pi * h * h * h)
    return 7.0 / (4.0 * math.pi * h * h) if dim == 2 else 21.0 / (16.0 * math.pi * h * h * h)


@njit(cache=True)
def w(r, h, dim, kind):
    """Kernel value W(r, h) in 1/m^dim."""
    q = r / h
    if q >= 2.0:
        return 0.0
    s = norm(h, dim, kind)
    if kind != WENDLAND_C2:
        if q < 1.0:
            return s * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
        t = 2.0 - q
        return s * 0.25 * t * t * t
    t = 1.0 - 0.5 * q
    return s * t * t * t * t * (1.0 + 2.0 * q)


@njit(cache=True)
def w_shape(q, kind):
    """Dimensionless kernel shape (W = norm(h) * w_shape(r/h)); 0 for q >= 2."""
    if q >= 2.0:
        return 0.0
    if kind != WENDLAND_C2:
        if q < 1.0:
            return 1.0 - 1.5 * q * q + 0.75 * q * q * q
        t = 2.0 - q
        return 0.25 * t * t * t
    t = 1.0 - 0.5 * q
    return t * t * t * t * (1.0 + 2.0 * q)


@njit(cache=True)
def dw_dr(r, h, dim, kind):
    """Radial derivative dW/dr in 1/m^(dim+1); grad_i W_ij = dW/dr * r_ij / r."""
    q = r / h
    if q >= 2.0:
        return 0.0
    s = norm(h, dim, kind) / h
    if kind != WENDLAND_C2:
        if kind == CUBIC_TC and q < 2.0 / 3.0:
            return -s
        if q < 1.0:
            return s * (-3.0 * q + 2.25 * q * q)
        t = 2.0 - q
        return -s * 0.75 * t * t
    t = 1.0 - 0.5 * q
    return -s * 5.0 * q * t * t * t


@njit(cache=True)
def dw_shape(q, kind):
    """Dimensionless dW/dq of the kernel shape (dW/dr = norm(h)/h * dw_shape(r/h)); 0 for q >= 2."""
    if q >= 2.0:
        return 0.0
    if kind != WENDLAND_C2:
        if kind == CUBIC_TC and q < 2.0 / 3.0:
            return -1.0
        if q < 1.0:
            return -3.0 * q + 2.25 * q * q
        t = 2.0 - q
        return -0.75 * t * t
    t = 1.0 - 0.5 * q
    return -5.0 * q * t * t * t
