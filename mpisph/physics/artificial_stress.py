"""Artificial stress against the tensile instability (Monaghan 2000; Gray, Monaghan & Swift 2001).

The stress sigma_i is diagonalised; each positive (tensile) principal value sigma_k gives R_k = -eps sigma_k
(zero otherwise); R_i is rotated back to the frame of the particle. The pair term added to the acceleration is
sum_j m_j f_ij^n (R_i/rho_i^2 + R_j/rho_j^2) . grad W_ij with f_ij = W(r_ij)/W(dp) (docs/PHYSICS.md: stabilisation). Pa.

The 3D eigen-decomposition is a cyclic Jacobi iteration written out here: numba's np.linalg.eigh needs SciPy's
LAPACK, which is not a dependency (and numba compiles both branches, so it broke 2D scenes as well).
"""
import math

import numpy as np
from numba import njit

JACOBI_SWEEPS = 20  # cyclic sweeps; a symmetric 3 x 3 converges to round-off in ~5


@njit(cache=True)
def symmetric_eigen3(a, vals, vecs):
    """Eigenvalues `vals` (3,) and eigenvectors `vecs` (columns, 3 x 3) of the symmetric 3 x 3 `a` (Jacobi).

    `a` is left unchanged; a = vecs diag(vals) vecs^T to round-off.
    """
    symmetric_eigen3_inplace(a.copy(), vals, vecs)


@njit(cache=True)
def symmetric_eigen3_inplace(m, vals, vecs):
    """`symmetric_eigen3` that overwrites `m` (allocates nothing)."""
    for i in range(3):
        for j in range(3):
            vecs[i, j] = 1.0 if i == j else 0.0
    scale = 0.0
    for i in range(3):
        for j in range(3):
            scale = max(scale, abs(m[i, j]))
    for _ in range(JACOBI_SWEEPS):
        off = abs(m[0, 1]) + abs(m[0, 2]) + abs(m[1, 2])
        if off <= 1e-300 or off <= 1e-17 * scale:
            break
        for p in range(2):
            for q in range(p + 1, 3):
                if m[p, q] == 0.0:
                    continue
                theta = 0.5 * (m[q, q] - m[p, p]) / m[p, q]
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(3):  # m <- m J  (columns p, q)
                    mkp = m[k, p]
                    mkq = m[k, q]
                    m[k, p] = c * mkp - s * mkq
                    m[k, q] = s * mkp + c * mkq
                for k in range(3):  # m <- J^T m  (rows p, q)
                    mpk = m[p, k]
                    mqk = m[q, k]
                    m[p, k] = c * mpk - s * mqk
                    m[q, k] = s * mpk + c * mqk
                for k in range(3):
                    vkp = vecs[k, p]
                    vkq = vecs[k, q]
                    vecs[k, p] = c * vkp - s * vkq
                    vecs[k, q] = s * vkp + c * vkq
    for i in range(3):
        vals[i] = m[i, i]


@njit(cache=True)
def artificial_stress_tensor(sig, eps, dim, out):
    """Write R = -eps * (positive part of sig) (Pa, dim x dim, symmetric `sig`) into `out`."""
    artificial_stress_tensor_into(sig.copy(), eps, dim, out, np.empty(3), np.empty((3, 3)))  # sig unchanged


@njit(cache=True)
def artificial_stress_tensor_into(sig, eps, dim, out, vals, vecs):
    """`artificial_stress_tensor` with the eigen-decomposition's work arrays given (vals (3,), vecs (3, 3); 3D
    only), for loops that allocate nothing; `sig` is overwritten in 3D."""
    if dim == 2:
        a, b, c = sig[0, 0], sig[0, 1], sig[1, 1]
        if b == 0.0 and a == c:
            r = -eps * a if a > 0.0 else 0.0
            out[0, 0] = r
            out[1, 1] = r
            out[0, 1] = 0.0
            out[1, 0] = 0.0
            return
        theta = 0.5 * np.arctan2(2.0 * b, a - c)
        cs, sn = np.cos(theta), np.sin(theta)
        s1 = a * cs * cs + 2.0 * b * cs * sn + c * sn * sn
        s2 = a * sn * sn - 2.0 * b * cs * sn + c * cs * cs
        r1 = -eps * s1 if s1 > 0.0 else 0.0
        r2 = -eps * s2 if s2 > 0.0 else 0.0
        out[0, 0] = r1 * cs * cs + r2 * sn * sn
        out[1, 1] = r1 * sn * sn + r2 * cs * cs
        out[0, 1] = (r1 - r2) * cs * sn
        out[1, 0] = out[0, 1]
        return
    symmetric_eigen3_inplace(sig, vals, vecs)
    for a_ in range(3):
        for b in range(3):
            s = 0.0
            for k in range(3):
                if vals[k] > 0.0:
                    s += -eps * vals[k] * vecs[a_, k] * vecs[b, k]
            out[a_, b] = s
