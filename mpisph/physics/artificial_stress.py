"""Artificial stress against the tensile instability (Monaghan 2000; Gray, Monaghan & Swift 2001).

The stress sigma_i is diagonalised; each positive (tensile) principal value sigma_k gives R_k = -eps sigma_k
(zero otherwise); R_i is rotated back to the frame of the particle. The pair term added to the acceleration is
sum_j m_j f_ij^n (R_i/rho_i^2 + R_j/rho_j^2) . grad W_ij with f_ij = W(r_ij)/W(dp) (SPEC section 4). Pa.
"""
import numpy as np
from numba import njit


@njit(cache=True)
def artificial_stress_tensor(sig, eps, dim, out):
    """Write R = -eps * (positive part of sig) (Pa, dim x dim, symmetric `sig`) into `out`."""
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
    vals, vecs = np.linalg.eigh(sig)
    for a_ in range(3):
        for b in range(3):
            s = 0.0
            for k in range(3):
                if vals[k] > 0.0:
                    s += -eps * vals[k] * vecs[a_, k] * vecs[b, k]
            out[a_, b] = s
