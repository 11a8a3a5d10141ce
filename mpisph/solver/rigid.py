"""Rigid bodies: the particles of a rigid material move as one body (docs/PHYSICS.md: materials and scenes).

From the SPH accelerations a_i of its particles, body b gets the force F = sum m_i a_i and the torque
tau = sum m_i r_i x a_i about its centre of mass; its particles then get the rigid-body acceleration
a_i = A + alpha x r_i + omega x (omega x r_i), with A = F/M, omega = I^-1 L, alpha = I^-1 (tau - omega x I omega).
All sums over a body are exact sums rounded once (`Domain.exact_sum`), so they are bitwise identical on any
rank count. A rigid particle's density and stress do not evolve.

Integrating each particle with these accelerations keeps the body rigid only to the integrator's truncation
error (pair distances drift by ~1e-6 over a collision). `rigidify` therefore ends every step with an exact
isometry: the body's new centre of mass c1, momentum P1 and angular momentum L1 are taken from the integrated
particles, the rotation R over the step is the best fit (Kabsch) of the integrated positions to the old ones,
and the particles are placed at x = c1 + R (x_old - c_old) with v = P1/M + omega1 x (x - c1), omega1 = I1^-1 L1.
Distances stay constant to round-off; M, P1 and L1 are kept exactly.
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
    exact sums of every body, also when it owns none of its particles.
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
        tot = domain.exact_sum(vals)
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


def _moments(domain, m, x, v, dim):
    """Global sums over one body: M, sum m x, sum m v (all ranks, correctly rounded)."""
    ns = len(m)
    vals = np.concatenate([m[:, None], m[:, None] * x, m[:, None] * v], axis=1).reshape(ns, 1 + 2 * dim)
    tot = domain.exact_sum(vals)
    return tot[0], tot[1:1 + dim], tot[1 + dim:1 + 2 * dim]


def rigidify(p, x_old: np.ndarray, domain, bodies) -> None:
    """Make the step of every rigid body an exact rigid motion (owned rows of `p`, in place).

    `x_old` holds the owned positions at the start of the step (the body was rigid there); `p.x`, `p.v` hold
    the integrated positions and velocities. See the module docstring.
    """
    n = p.n_local
    dim = p.dim
    nr = 1 if dim == 2 else 3
    body = p.body[:n]
    for b in bodies:
        sel = np.nonzero(body == b)[0]
        ns = len(sel)
        m = p.m[sel]
        x0, x1, v1 = x_old[sel], p.x[sel], p.v[sel]
        M, mx0, _ = _moments(domain, m, x0, v1, dim)
        if M == 0.0:
            continue
        _, mx1, P1 = _moments(domain, m, x1, v1, dim)
        c0, c1, V1 = mx0 / M, mx1 / M, P1 / M
        r0 = x0 - c0
        H = domain.exact_sum((m[:, None, None] * r0[:, :, None] * (x1 - c1)[:, None, :]).reshape(ns, dim * dim))
        H = H.reshape(dim, dim)  # sum m r0 (x) r1
        if dim == 2:
            ang = np.arctan2(H[0, 1] - H[1, 0], H[0, 0] + H[1, 1])
            cs, sn = np.cos(ang), np.sin(ang)
            R = np.array([[cs, -sn], [sn, cs]])
        else:
            u, _, vt = np.linalg.svd(H)
            dfix = np.diag([1.0, 1.0, np.sign(np.linalg.det(vt.T @ u.T))])
            R = vt.T @ dfix @ u.T
        r1 = r0 @ R.T
        x_new = c1 + r1
        rel_v = v1 - V1
        L1 = domain.exact_sum((m[:, None] * np.asarray(_cross(r1, rel_v, dim)).reshape(ns, nr)))
        X2 = domain.exact_sum((m[:, None, None] * r1[:, :, None] * r1[:, None, :]).reshape(ns, dim * dim))
        X2 = X2.reshape(dim, dim)
        if dim == 2:
            inertia = np.trace(X2)
            om = L1[0] / inertia if inertia > 0 else 0.0
            v_new = V1 + om * np.column_stack([-r1[:, 1], r1[:, 0]])
        else:
            om = np.linalg.pinv(np.trace(X2) * np.eye(3) - X2) @ L1
            v_new = V1 + np.cross(om, r1)
        # sum m (omega x r1) is zero only to the round-off of the centre of mass (~1e-18 M |x|); taking that
        # residue out keeps the body's momentum at P1 step after step instead of letting it random-walk
        _, _, P_new = _moments(domain, m, x_new, v_new, dim)
        p.x[sel] = x_new
        p.v[sel] = v_new + (P1 - P_new) / M
