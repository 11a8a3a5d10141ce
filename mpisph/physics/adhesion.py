"""The surface attraction between bodies: a pair potential whose depth is the work of separation W per unit
area (docs/PHYSICS.md: the surface attraction).

For two particles of different bodies at distance r, h = h_ij = (h_i + h_j)/2, q = r/h < 2:

  U_ij = -c_d W_ij V_i V_j psi(q) / h^(d+1)              (J in 3D, J/m in 2D)
  psi(q) = (1 - q/2)^4 (1 + 2 q),   dpsi/dq = -5 q (1 - q/2)^3

c_d normalises U so that two half-spaces in contact hold -W per unit area (Derjaguin's sum of a radial pair
energy g(r) across a plane: E/A = pi int g r^3 dr in 3D, 2 int g r^2 dr in 2D):

  c_3 = 1 / (pi int_0^2 psi q^3 dq) = 63 / (10 pi),   c_2 = 1 / (2 int_0^2 psi q^2 dq) = 21 / 8.

On a lattice the sum of U over a flat interface falls short of the integral: the nearest pairs across are one
spacing apart, and 2h spans only two or three layers. The sum across a (001) plane of the cubic lattice (the square
one in 2D) at h = 1.3 dx is 0.80 of it (0.77 at 1.2, 0.92 at 2.0). So the pair potential is divided by that
sum at the scene's h/dx, `flat_lattice_sum`, and a flat cubic interface holds W per unit area at any spacing;
other interfaces (the triangular lattice, planes at an angle) keep a few per cent of error (tests/physics).

The force on i, -dU/dx_i = c_d W_ij V_i V_j psi'(q) / h^(d+2) e, e = (x_i - x_j)/r, pulls the two together
(psi' <= 0); it vanishes at q = 0 and at q = 2 with its slope. W_ij: the Berthelot rule sqrt(W_i W_j) for two
porous materials, the porous side's W against a non-porous one (dust on glass), 0 where a side has none.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

#: c_d of the module docstring, by dimension
NORMALISATION = {2: 21.0 / 8.0, 3: 63.0 / (10.0 * math.pi)}


@njit(cache=True, inline="always")
def psi(q):
    """The potential's shape psi(q) (1), 0 for q >= 2."""
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    return t * t * t * t * (1.0 + 2.0 * q)


@njit(cache=True, inline="always")
def dpsi(q):
    """dpsi/dq (1), 0 for q >= 2."""
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    return -5.0 * q * t * t * t


def flat_lattice_sum(dim: int, h_over_dx: float) -> float:
    """The sum of -U per unit area (in units of W) across a (001) plane of the cubic lattice (square in 2D) of
    spacing 1, h = h_over_dx, with c_d: the lattice's share of the continuum's W (module docstring)."""
    h = float(h_over_dx)
    reach = int(math.ceil(2.0 * h)) + 1
    lat = np.arange(-reach, reach + 1, dtype=float)
    layers = np.arange(reach + 1, dtype=float) + 0.5  # planes at +-(k + 1/2) on the two sides
    gaps = (layers[:, None] + layers[None, :]).ravel()  # normal distance of a lower and an upper plane
    if dim == 3:
        lateral = (lat[:, None] ** 2 + lat[None, :] ** 2).ravel()
    else:
        lateral = lat ** 2
    r = np.sqrt(gaps[:, None] ** 2 + lateral[None, :])
    q = np.minimum(r / h, 2.0)
    t = 1.0 - 0.5 * q
    return float(NORMALISATION[dim] * np.sum(t ** 4 * (1.0 + 2.0 * q)) / h ** (dim + 1))


def pair_work(materials: list[dict]) -> np.ndarray:
    """The (n, n) matrix of W_ij (J/m^2) between the resolved materials, in table order (module docstring)."""
    n = len(materials)
    w = np.zeros((n, n))
    for a, ma in enumerate(materials):
        for b, mb in enumerate(materials):
            por_a, por_b = ma["eos"] == "sirono", mb["eos"] == "sirono"
            wa = ma.get("work_of_separation") if por_a else None
            wb = mb.get("work_of_separation") if por_b else None
            if por_a and por_b:
                w[a, b] = math.sqrt(wa * wb) if wa is not None and wb is not None else 0.0
            elif por_a or por_b:
                w[a, b] = float(wa if por_a else wb) if (wa if por_a else wb) is not None else 0.0
    return w


@njit(cache=True)
def interface_energy(x, m, rho, h, piece, mat, w_pair, offsets, index, dim, c):
    """Sum of U_ij (J; J/m in 2D) over the interface pairs of rows 0..n-1 with their full lists (each pair counted
    from both sides, halved): particles of different pieces within 2 h_ij. x, m, rho, h, piece, mat: the rows'
    fields (owned first, then ghosts); offsets, index: the owned rows' lists; c the potential's normalisation
    (c_d / `flat_lattice_sum`)."""
    e = 0.0
    for i in range(offsets.shape[0] - 1):
        for k in range(offsets[i], offsets[i + 1]):
            j = index[k]
            if piece[j] == piece[i]:
                continue
            wij = w_pair[mat[i], mat[j]]
            if wij == 0.0:
                continue
            r2 = 0.0
            for a in range(dim):
                r2 += (x[i, a] - x[j, a]) ** 2
            hij = 0.5 * (h[i] + h[j])
            q = math.sqrt(r2) / hij
            if q >= 2.0:
                continue
            e -= 0.5 * c * wij * (m[i] / rho[i]) * (m[j] / rho[j]) * psi(q) / hij ** (dim + 1)
    return e
