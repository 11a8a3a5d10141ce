"""Linear-consistency (tensorial) correction of kernel gradients (docs/PHYSICS.md: Solid SPH; Randles & Libersky 1996).

M_i^ab = sum_j V_j (x_j - x_i)^a dW_ij/dx_i^b; corrected gradient C_i grad W_ij with C_i = (M_i^T)^-1, so that
sum_j V_j (f_j - f_i) (C_i grad W_ij) is exact for linear f (dimensionless matrices).

Safeguard: C_i = I when M_i is singular or C_i is not finite, when any |C_ab| > ENTRY_MAX = 5 (a one-sided or
line-like neighbourhood: some direction holds less than ~1/5 of the full-support moment), or when
|det C_i| < DET_MIN = 0.2 (neighbours crowded beyond their volumes, e.g. interpenetrating bodies); the caller
counts resets.

Decision (against a "|det C| > 5" reset, measured in tests/solver/test_rigid_rotation.py): an
ordinary free surface has M ~ 0.5-0.6 I, so det C is ~3.4 on a flat 3D face, ~12 on a 3D edge, ~48 on a cube
corner and 6-13 on most surface particles of a lattice-carved sphere (8.4 on the tips of a 2D disc). Resetting
those well-conditioned particles to C = I makes the velocity gradient of a rigid rotation W there W M, whose
symmetric part (W M - M W)/2 is a spurious strain rate that never decays in the body frame: S grows without
bound and the angular momentum drifts (a 389-particle sphere lost 40 % of L in 0.6 rad; with the correction
kept it conserves L to 1e-5). Hence no upper bound on det C; ENTRY_MAX still catches degenerate M.
"""
import math

from numba import njit

ENTRY_MAX = 5.0  # largest allowed |C_ab|
DET_MIN = 0.2  # smallest allowed |det C|


@njit(cache=True)
def safeguarded_inverse_transpose(Mm, dim, out):
    """Write (M^T)^-1 into `out` (dim x dim); fall back to I and return True when the safeguard fires."""
    if dim == 2:
        det = Mm[0, 0] * Mm[1, 1] - Mm[0, 1] * Mm[1, 0]
        ok = det != 0.0 and math.isfinite(det)
        if ok:
            inv = 1.0 / det  # (M^T)^-1 = adj(M^T) / det
            out[0, 0] = Mm[1, 1] * inv
            out[1, 1] = Mm[0, 0] * inv
            out[0, 1] = -Mm[1, 0] * inv
            out[1, 0] = -Mm[0, 1] * inv
    else:  # a = M^T, read in place (no copy: the pair loops allocate nothing)
        a00, a01, a02 = Mm[0, 0], Mm[1, 0], Mm[2, 0]
        a10, a11, a12 = Mm[0, 1], Mm[1, 1], Mm[2, 1]
        a20, a21, a22 = Mm[0, 2], Mm[1, 2], Mm[2, 2]
        det = (a00 * (a11 * a22 - a12 * a21)
               - a01 * (a10 * a22 - a12 * a20)
               + a02 * (a10 * a21 - a11 * a20))
        ok = det != 0.0 and math.isfinite(det)
        if ok:
            inv = 1.0 / det
            out[0, 0] = (a11 * a22 - a12 * a21) * inv
            out[0, 1] = (a02 * a21 - a01 * a22) * inv
            out[0, 2] = (a01 * a12 - a02 * a11) * inv
            out[1, 0] = (a12 * a20 - a10 * a22) * inv
            out[1, 1] = (a00 * a22 - a02 * a20) * inv
            out[1, 2] = (a02 * a10 - a00 * a12) * inv
            out[2, 0] = (a10 * a21 - a11 * a20) * inv
            out[2, 1] = (a01 * a20 - a00 * a21) * inv
            out[2, 2] = (a00 * a11 - a01 * a10) * inv
    if ok:
        if abs(1.0 / det) < DET_MIN:  # det C = 1 / det M
            ok = False
        for a_ in range(dim):
            for b in range(dim):
                if not abs(out[a_, b]) <= ENTRY_MAX:  # also catches NaN
                    ok = False
    if not ok:
        for a_ in range(dim):
            for b in range(dim):
                out[a_, b] = 1.0 if a_ == b else 0.0
        return True
    return False
