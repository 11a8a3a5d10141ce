"""mpisph: MPI-parallel solid-body SPH with the modified Sirono porosity model (Guettler et al. 2009).

The local solver (this package's core modules) uses numpy and numba only; the domain decomposition lives in
`mpisph.decomposition` (mpi4py), snapshots in `mpisph.io` (h5py, meshio).
"""
__version__ = "0.1.0"
