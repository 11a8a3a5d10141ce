"""Local physics functions (numba): equations of state, strength relations, plasticity; no MPI here."""
