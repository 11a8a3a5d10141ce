"""Variable smoothing length: h follows the density where the dust is compacted (docs/PHYSICS.md, "Smoothing length").

  h_i = h0_i min(1, (rho0_i / rho_i)^(1/d))        (m)

h0 and rho0 are the particle's smoothing length and density at the start, so rho h^d stays constant (the
kernel keeps the same number of neighbours, h / spacing stays h_over_dx) as a particle is compressed, and h never
grows past h0 in tension: the halo, the wall images and the Verlet lists, sized for the largest h at the start,
stay valid for the whole run. h is set after every step from the committed density (`commit`); within a step it
is fixed. The pair terms use the symmetric h_ij = (h_i + h_j)/2 (W and grad W of the pair), so they stay
antisymmetric and linear momentum is exact; the ghosts and the wall images receive h with x and v. No grad-h
(Omega) terms: those follow from a summed density's dependence on h (Springel & Hernquist 2002; Price 2012),
and here the density is integrated by the continuity equation, which does not depend on h_i.
"""
from __future__ import annotations

import numpy as np

from ..fieldspec import FieldSpec
from .base import Effect


class VariableH(Effect):
    def options(self, scene):
        return (True,)

    def initialise(self, p, hooks):
        p.h0[:] = p.h
        p.rho_h0[:] = p.rho

    def commit(self, q, hooks, opts):
        n = q.n_local
        q.h[:n] = smoothing_length(q.h0[:n], q.rho_h0[:n], q.rho[:n], q.dim)


def smoothing_length(h0: np.ndarray, rho0: np.ndarray, rho: np.ndarray, dim: int) -> np.ndarray:
    """h = h0 min(1, (rho0 / rho)^(1/d)) (m): the module docstring's rule, elementwise."""
    return h0 * np.minimum(1.0, (rho0 / rho) ** (1.0 / dim))


SPECS = (
    FieldSpec("h0", "scalar", "float64", "m", "smoothing length at the start (variable_h)"),
    FieldSpec("rho_h0", "scalar", "float64", "kg/m^3", "density at the start, where h = h0 (variable_h)"),
)

EFFECT = VariableH("variable_h", __doc__.splitlines()[0], field_specs=SPECS, fields=("h0", "rho_h0"),
                   ghost_fields=("h",))
