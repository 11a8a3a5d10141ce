"""The tensorial correction, applied to the summed gradients after the pairs (mpisph/effects/tensorial_correction.py),
makes the divergence and the velocity gradient of a linear velocity field v = A x exact on every particle whose
correction matrix passes the safeguard, free surface included; with and without solid stress (without it the
correction sums the velocity gradient itself), and in the leapfrog's strain pass. The consistent form (the momentum
equation corrected too, Bonet & Lok 1999) gives the same corrected gradients and keeps the energy of an elastic
collision, which the kinematic form does not."""
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "solver"))  # solver_helpers, the collision test
from solver_helpers import MU, corrected_rows, elastic, make_sim  # noqa: E402

A = np.array([[0.3, -0.7], [0.2, -0.1]])  # 1/s: a linear field with divergence 0.2, shear and rotation


def disc(solid: bool, correction: bool, integrator="predictor_corrector", form="kinematic"):
    sim = make_sim(2, [{"shape": "circle", "material": "el", "radius": 4e-3, "spacing": 5e-4}],
                   effects={"solid_stress": solid, "tensorial_correction": correction},
                   numerics={"integrator": integrator}, tensorial_correction={"form": form})
    sim.p.v[:] = sim.p.x @ A.T
    return sim


def rates(sim):
    q = sim.halo()
    return q, sim.evaluate(q)


@pytest.mark.slow
@pytest.mark.parametrize("solid, form", [(True, "kinematic"), (False, "kinematic"), (True, "consistent")])
def test_linear_field_divergence_is_exact_with_correction(solid, form):
    sim = disc(solid, True, form=form)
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


def elastic_collision_energy(form: str | None) -> tuple[float, float]:
    """(largest |E - E0| / E0, largest |P - P0| / sum m |v|) over the 2D oblique collision of two elastic discs of
    tests/solver/test_collision_conservation.py (predictor-corrector), with the correction in `form` (None: off)."""
    import test_collision_conservation as collision
    from solver_helpers import energies, momentum

    def with_correction(dim, bodies, **kw):
        if form is None:
            return make_sim(dim, bodies, **kw)
        return make_sim(dim, bodies, effects={"tensorial_correction": True}, tensorial_correction={"form": form},
                        **kw)
    plain, collision.make_sim = collision.make_sim, with_correction
    try:
        sim, in_a = collision.colliding_pair(2, "predictor_corrector")
    finally:
        collision.make_sim = plain
    e0, p0 = sum(energies(sim)), momentum(sim.p)
    scale = np.sum(sim.p.m * np.linalg.norm(sim.p.v, axis=1))
    worst_e = worst_p = 0.0
    touched = False
    while sim.step < 1500:
        sim.advance()
        worst_e = max(worst_e, abs(sum(energies(sim)) - e0) / e0)
        worst_p = max(worst_p, np.abs(momentum(sim.p) - p0).max() / scale)
        if sim.step % 10 == 0:
            apart = collision.min_distance(sim.p.x, in_a) > 2.6 * collision.DX
            touched |= not apart
            if touched and apart:
                break
    assert touched and apart  # the discs met and came apart
    return worst_e, worst_p


@pytest.mark.slow
def test_the_consistent_form_keeps_the_energy_of_an_elastic_collision():
    """The consistent form's momentum term is the energy conjugate of the corrected velocity gradient, so the
    collision keeps kinetic + elastic energy to its time discretisation, as the uncorrected SPH does (limit 1 %:
    measured 0.34 %, against 0.24 % uncorrected, and 9 % with the kinematic form, whose momentum term is not the
    conjugate of its corrected strain rates at the free surfaces); momentum stays exact (round-off)."""
    worst_e, worst_p = elastic_collision_energy("consistent")
    assert worst_e < 0.01
    assert worst_p < 1e-13


def test_bad_forms_are_refused():
    from mpisph.errors import ConfigError
    with pytest.raises(ConfigError, match="tensorial_correction.form = 'exact'"):
        disc(True, True, form="exact")
    with pytest.raises(ConfigError, match="tensorial_correction.form = 'consistent': needs effects.solid_stress"):
        disc(False, True, form="consistent")
