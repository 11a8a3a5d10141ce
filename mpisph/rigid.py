"""Rigid bodies: the particles of a rigid material move as one body (SPEC section 6: rigid projectile option).

From the SPH accelerations a_i of its particles, body b gets the force F = sum m_i a_i and the torque
tau = sum m_i r_i x a_i about its centre of mass; its particles then get the rigid-body acceleration
a_i = A + alpha x r_i + omega x (omega x r_i), with A = F/M, omega = I^-1 L, alpha = I^-1 (tau - omega x I omega).
All sums are taken in ascending global id over all ranks (`Domain.ordered_sum`), so they are bitwise
identical on any rank count. A rigid particle's density and stress do not evolve.
"""
from __future__ import annotations

import numpy as np


def _cross(a, b, dim):
    if dim == 2:
        return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return np.cross(a, b)


def rigid_accelerations(p, dvdt: np.ndarray, domain, bodies) -> None:
    """Replace the accelerations of rigid particles (owned rows) by their body's rigid motion, in place.

    `bodies` are the scene's indices of rigid bodies (`Pipeline.rigid_bodies`). Every rank takes part in the
    ordered sums of every body, also when it owns none of its particles.
    """
    n = p.n_local
    dim = p.dim
    body = p.body[:n]
    for b in bodies:
        sel = np.nonzero(body == b)[0]
        m = p.m[sel]
        x = p.x[sel]
        v = p.v[sel]
        a = dvdt[sel]
        mx = m[:, None] * x
        ns = len(sel)
        nr = 1 if dim == 2 else 3  # components of an angular quantity
        cols = [m[:, None], mx, m[:, None] * v, m[:, None] * a, _cross(mx, v, dim).reshape(ns, nr),
                _cross(mx, a, dim).reshape(ns, nr), (mx[:, :, None] * x[:, None, :]).reshape(ns, dim * dim)]
        vals = np.concatenate(cols, axis=1)
        tot = domain.ordered_sum(p.gid[sel], vals)
        if tot[0] == 0.0:
            continue
        k = 0
        M = tot[k]; k += 1
        c = tot[k:k + dim] / M; k += dim
        P = tot[k:k + dim]; k += dim
        F = tot[k:k + dim]; k += dim
        L0 = tot[k:k + nr]; k += nr
        T0 = tot[k:k + nr]; k += nr
        X2 = tot[k:k + dim * dim].reshape(dim, dim)
        V = P / M
        L = L0 - _cross(c * M, V, dim)  # about the centre of mass
        T = T0 - _cross(c, F, dim)
        Xc = X2 - M * np.outer(c, c)  # second moment about the centre of mass
        r = x - c
        if dim == 2:
            I = np.trace(Xc)
            om = float(L[0]) / I if I > 0 else 0.0
            al = float(T[0]) / I if I > 0 else 0.0
            acc = F / M + al * np.column_stack([-r[:, 1], r[:, 0]]) - om * om * r
        else:
            I = np.trace(Xc) * np.eye(3) - Xc
            Iinv = np.linalg.pinv(I)
            om = Iinv @ L
            al = Iinv @ (T - np.cross(om, I @ om))
            acc = F / M + np.cross(al, r) + np.cross(om, np.cross(om, r))
        dvdt[sel] = acc
