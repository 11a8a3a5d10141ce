"""Local physics kernels (numba): equations of state, strength relations, plasticity; no MPI here."""
