"""The tensorial correction, applied to the summed gradients after the pairs (mpisph/effects/tensorial_correction.py),
makes the divergence and the velocity gradient of a linear velocity field v = A x exact on every particle whose
correction matrix passes the safeguard, free surface included; with and without solid stress (without it the
correction sums the velocity gradient itself), and in the leapfrog's strain pass."""
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "solver"))
from solver_helpers import MU, corrected_rows, elastic, make_sim  # noqa: E402

A = np.array([[0.3, -0.7], [0.2, -0.1]])  # 1/s: a linear field with divergence 0.2, shear and rotation


def disc(solid: bool, correction: bool, integrator="predictor_corrector"):
    sim = make_sim(2, [{"shape": "circle", "material": "el", "radius": 4e-3, "spacing": 5e-4}],
                   effects={"solid_stress": solid, "tensorial_correction": correction},
                   numerics={"integrator": integrator})
    sim.p.v[:] = sim.p.x @ A.T
    return sim


def rates(sim):
    q = sim.halo()
    return q, sim.evaluate(q)


@pytest.mark.slow
@pytest.mark.parametrize("solid", [True, False])
def test_linear_field_divergence_is_exact_with_correction(solid):
    sim = disc(solid, True)
    q, k = rates(sim)
    ok = corrected_rows(q, sim.solver.nb, 2)
    assert ok.mean() > 0.95  # the surface particles are corrected too, not reset
    n = q.n_local
    div = -k.drho / q.rho[:n]  # d rho/dt = -rho div v
    assert np.allclose(div[ok], np.trace(A), rtol=1e-10, atol=1e-12)
    if solid:  # S = 0: dS = 2 mu (eps - tr(eps)/2 I), eps = sym A, exactly
        e = 0.5 * (A + A.T) - 0.5 * np.trace(A) * np.eye(2)
        assert np.allclose(k.dS[ok], 2 * MU * e, rtol=1e-9, atol=1e-9 * MU)


@pytest.mark.slow
def test_linear_field_divergence_is_wrong_at_the_surface_without_correction():
    sim = disc(True, False)
    q, k = rates(sim)
    div = -k.drho / q.rho[: q.n_local]
    assert np.max(np.abs(div - np.trace(A))) > 0.05 * abs(np.trace(A)) + 0.1  # the failing case the fix is for


@pytest.mark.slow
def test_strain_pass_uses_the_same_correction():
    sim = disc(True, True, integrator="leapfrog")
    q, k = rates(sim)
    drho, dS = sim.solver.strain_rates(q)
    # same v, same lists, the C_i kept from the rates call (the kernel gradient differs by round-off only: the
    # rates loop takes the equal-h fast path)
    assert np.allclose(drho, k.drho, rtol=1e-12, atol=0)
    assert np.allclose(dS, k.dS, rtol=1e-10, atol=1e-10 * MU)
