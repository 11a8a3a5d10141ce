"""Correctly rounded sums (mpisph.exact_sum): math.fsum's bits in any order of the rows and any split of them."""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from mpisph.exact_sum import MAX_ROWS, accumulators, exact_sum_local, to_float


def _hard(n: int, seed: int) -> np.ndarray:
    """Values over 600 decades with both signs, subnormals, near-cancelling pairs: plain sums depend on the order."""
    rng = np.random.default_rng(seed)
    v = rng.choice([-1.0, 1.0], size=(n, 3)) * rng.random((n, 3)) * 10.0 ** rng.integers(-300, 300, (n, 3))
    return np.vstack([v, -v[: n // 3] * (1 + 2.0 ** -52), [[5e-324, -1.5e-323, 1e-310]]])


def test_equals_fsum_in_any_order_and_any_split():
    v = _hard(3000, 1)
    fsum = np.array([math.fsum(v[:, c]) for c in range(v.shape[1])])
    assert v.sum(axis=0).tobytes() != v[::-1].sum(axis=0).tobytes() or not np.array_equal(v.sum(axis=0), fsum)
    assert exact_sum_local(v).tobytes() == fsum.tobytes()
    order = np.random.default_rng(2).permutation(len(v))
    assert exact_sum_local(v[order]).tobytes() == fsum.tobytes()
    parts = [accumulators(v[order[i::5]]) for i in range(5)]  # five "ranks": integer sums of the accumulators
    assert to_float(sum(parts)).tobytes() == fsum.tobytes()


@pytest.mark.parametrize("values", [[1.0, 2.0 ** -53, 2.0 ** -100], [-1.0, -(2.0 ** -53)], [1.0, 2.0 ** -53],
                                    [0.1] * 10, [1e-310, 3e-320, -1e-311], [5e-324] * 3, [1e308, 1e308, -1e308],
                                    [2.0 ** 1023, -(2.0 ** 970)]])
def test_rounding_cases(values):
    """Ties to even, a bit just above half, subnormal totals, an intermediate sum beyond the float range (where
    math.fsum gives up): the exact rational sum, rounded once by Fraction."""
    assert exact_sum_local(np.array(values))[0] == float(sum(Fraction(x) for x in values))


def test_non_finite_and_empty():
    assert math.isnan(exact_sum_local(np.array([1.0, math.nan]))[0])
    assert math.isnan(exact_sum_local(np.array([math.inf, -math.inf]))[0])
    assert exact_sum_local(np.array([math.inf, 1.0, math.inf]))[0] == math.inf
    assert exact_sum_local(np.array([-math.inf, 1.0]))[0] == -math.inf
    assert exact_sum_local(np.array([1e308, 1e308]))[0] == math.inf  # exact total beyond the float range
    out = exact_sum_local(np.zeros((0, 2, 3)))
    assert out.shape == (6,) and not out.any()


def test_shapes_are_flattened_per_row():
    v = np.arange(24.0).reshape(4, 2, 3)
    assert np.array_equal(exact_sum_local(v), v.sum(axis=0).reshape(-1))
    assert exact_sum_local(np.arange(5.0)).shape == (1,)


def test_too_many_rows_is_a_clear_error():
    with pytest.raises(ValueError, match="at most"):
        accumulators(np.broadcast_to(np.zeros(1), (MAX_ROWS + 1,)))


def test_serial_domain_batches_give_the_single_sums():
    """SerialDomain.exact_totals of several partials: each one's exact_sum, bit for bit (the MPI domain's is
    checked by tests/decomposition/mpi_scripts/mpi_exact_sum.py)."""
    from mpisph.solver.domain import SerialDomain
    rng = np.random.default_rng(11)
    dom = SerialDomain()
    blocks = [rng.normal(size=(n, k)) * 10.0 ** rng.uniform(-6, 6, size=(n, k)) for n, k in ((40, 3), (1, 1), (0, 2))]
    got = dom.exact_totals([dom.exact_partial(b) for b in blocks])
    assert [g.tobytes() for g in got] == [dom.exact_sum(b).tobytes() for b in blocks]
    assert dom.exact_totals([]) == []
