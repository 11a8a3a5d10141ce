"""Correctly rounded sums: the same bits whatever the order of the terms, hence on any rank count.

Every finite float64 is an integer times a power of two, x = M 2^E with |M| < 2^53 and E >= -1074 (read off its
bits: M the significand with its implicit bit, E from the exponent field). A column is summed exactly into a long
fixed-point integer: 70 signed 64-bit limbs of 32 bits each, limb b counting units of 2^(32 b - 1074) (a Kulisch
accumulator). Integer addition is exact and associative, so the limbs of all ranks
are added by one integer MPI reduction in any order, and the total is rounded once to the nearest float
(`to_float`). No rank gathers the others' rows: what travels is 73 integers per column, not a row per particle.

Each addition puts less than 2^33 into a limb that holds 2^63, so up to 2^29 rows (over all ranks together) are
summed without a carry pass (`MAX_ROWS`). Columns with an inf or NaN give inf or NaN, as IEEE addition would in
any order (counters of +inf, -inf and NaN travel with the limbs); a finite exact sum beyond the float range gives
+-inf.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

LIMBS = 70  # 32-bit limbs: 2^-1074 ... 2^(32 * 70 - 1074), beyond the largest float64 with room for carries
OFFSET = 1074  # 2^-OFFSET, the smallest subnormal, is the unit of limb 0
WIDTH = LIMBS + 3  # per column: the limbs, then the counts of +inf, -inf and NaN
MAX_ROWS = 2 ** 29


@njit(cache=True)
def accumulate(bits, out):
    """Add the rows of the float64 values whose bits are `bits` (n, k) int64 to the accumulators `out` (k, WIDTH)."""
    n, k = bits.shape
    mask = np.int64(0xFFFFFFFF)
    frac_mask = np.int64((1 << 52) - 1)
    for r in range(n):
        for c in range(k):
            u = bits[r, c]
            field = (u >> 52) & 0x7FF
            frac = u & frac_mask
            if field == 0x7FF:  # inf or NaN
                out[c, LIMBS + (2 if frac != 0 else (1 if u < 0 else 0))] += 1
                continue
            if field == 0:  # subnormal or zero: frac 2^-1074
                if frac == 0:
                    continue
                big = frac
                shift = 0
            else:  # (2^52 + frac) 2^(field - 1075)
                big = frac | (np.int64(1) << 52)
                shift = field - 1
            b = shift >> 5
            s = shift & 31
            lo = (big & mask) << s  # < 2^63
            hi = (big >> 32) << s  # < 2^52
            if u >= 0:
                out[c, b] += lo & mask
                out[c, b + 1] += (lo >> 32) + (hi & mask)
                out[c, b + 2] += hi >> 32
            else:
                out[c, b] -= lo & mask
                out[c, b + 1] -= (lo >> 32) + (hi & mask)
                out[c, b + 2] -= hi >> 32


@njit(cache=True)
def _digits(acc):
    """(signs, kinds, digits) per column: the sign (+-1) and the 32-bit digits (k, LIMBS) of |sum_b limb_b 2^(32 b)|
    (little-endian, uint32), and the kind of the IEEE sum (0 finite, 1 NaN, 2 +inf, 3 -inf)."""
    k = acc.shape[0]
    signs = np.ones(k, dtype=np.int64)
    kinds = np.zeros(k, dtype=np.int64)
    digits = np.zeros((k, LIMBS), dtype=np.uint32)
    a = np.empty(LIMBS, dtype=np.int64)
    for c in range(k):
        pinf, ninf, nan = acc[c, LIMBS], acc[c, LIMBS + 1], acc[c, LIMBS + 2]
        if nan > 0 or (pinf > 0 and ninf > 0):
            kinds[c] = 1
        elif pinf > 0:
            kinds[c] = 2
        elif ninf > 0:
            kinds[c] = 3
        if kinds[c] != 0:
            continue
        for sign in (1, -1):  # carry the digits of +sum; if the top comes out negative, those of -sum
            for j in range(LIMBS):
                a[j] = sign * acc[c, j]
            for j in range(LIMBS - 1):
                carry = a[j] >> 32  # floor division by 2^32: a[j] becomes its digit in [0, 2^32)
                a[j] -= carry << 32
                a[j + 1] += carry
            if a[LIMBS - 1] >= 0:
                signs[c] = sign
                break
        for j in range(LIMBS):
            digits[c, j] = np.uint32(a[j])
    return signs, kinds, digits


SPECIAL = (0.0, math.nan, math.inf, -math.inf)


@njit(cache=True)
def _bit(digits, c, b):
    """Bit b (b >= 0) of the magnitude held by the 32-bit digits of column c."""
    return (np.int64(digits[c, b >> 5]) >> (b & 31)) & 1


@njit(cache=True)
def _round(signs, kinds, digits):
    """Each column's sum sign * sum_j digits_j 2^(32 j - OFFSET), rounded once to the nearest float64 (ties to
    even, beyond the largest float: +-inf), or the special value of its kind."""
    k = digits.shape[0]
    out = np.empty(k)
    for c in range(k):
        if kinds[c] != 0:
            out[c] = SPECIAL[kinds[c]]
            continue
        top = LIMBS - 1
        while top >= 0 and digits[c, top] == 0:
            top -= 1
        if top < 0:
            out[c] = 0.0
            continue
        e = 32 * top + 31  # e: the position of the leading bit (units of 2^-OFFSET)
        while _bit(digits, c, e) == 0:
            e -= 1
        shift = max(e - 52, 0)  # bits below the 53 kept; none below 2^53 units (exact: subnormals, smallest normals)
        mag = 0
        for b in range(e, shift - 1, -1):
            mag = 2 * mag + _bit(digits, c, b)
        if shift > 0 and _bit(digits, c, shift - 1):  # at least half a unit of the last kept bit: round up,
            low = shift - 1  # unless exactly half (bits 0 .. low - 1 all zero) and mag even
            sticky = (np.int64(digits[c, low >> 5]) & ((np.int64(1) << (low & 31)) - 1)) != 0
            for j in range(low >> 5):
                sticky = sticky or digits[c, j] != 0
            if sticky or (mag & 1):
                mag += 1
                if mag == np.int64(1) << 53:
                    mag >>= 1
                    shift += 1
        out[c] = signs[c] * math.ldexp(float(mag), shift - OFFSET)  # inf beyond the float range
    return out


def to_float(acc: np.ndarray) -> np.ndarray:
    """The column sums held by the accumulators `acc` (k, WIDTH), each rounded once to the nearest float64."""
    signs, kinds, digits = _digits(np.ascontiguousarray(acc))
    return _round(signs, kinds, digits)


def accumulators(values: np.ndarray) -> np.ndarray:
    """The accumulators (k, WIDTH) of the rows of `values` (n,) or (n, ...), k = prod(shape[1:])."""
    v = np.asarray(values, dtype=np.float64)
    if len(v) > MAX_ROWS:
        raise ValueError(f"exact sum of {len(v)} rows: allowed at most {MAX_ROWS} (mpisph.exact_sum.MAX_ROWS)")
    k = 1
    for d in v.shape[1:]:
        k *= d
    v = np.ascontiguousarray(v.reshape(len(v), k))
    acc = np.zeros((k, WIDTH), dtype=np.int64)
    accumulate(v.view(np.int64), acc)
    return acc


def exact_sum_local(values: np.ndarray) -> np.ndarray:
    """Column sums of the rows of `values` (n,) or (n, ...), correctly rounded, flat: length prod(shape[1:])."""
    return to_float(accumulators(values))
