"""The drivers: the command line (`cli`), a run with its output schedule and summary (`run`), side-by-side
studies (`study`), the collision-outcome map (`collision_map`) and the benchmarks (`bench`). They load the MPI
layer (`mpisph.decomposition`) and the I/O (`mpisph.io`); the core modules of `mpisph` import nothing from
here."""
