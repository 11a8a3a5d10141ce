"""mpisph: MPI-parallel solid-body SPH with the modified Sirono porosity model (Guettler et al. 2009).

The Python API (`mpisph.app.api`, README "Scenes in Python"): `mpisph.Scene` builds a scene, `mpisph.run` runs
it on one rank or under `mpirun -n N`, `mpisph.stop` holds the stop rules (`mpisph.solver.stop`),
`mpisph.read_snapshot` reads a snapshot as arrays. These names load `mpisph.app.api` (a driver, above the solver)
at their first use, so `import mpisph` alone loads neither MPI nor h5py.

The local solver (this package's core modules) uses numpy and numba only; the domain decomposition lives in
`mpisph.decomposition` (mpi4py), snapshots in `mpisph.io` (h5py, meshio).
"""
__version__ = "0.1.0"

#: lab tables of the seed paper shipped with the package (Table 1: compression_curves.csv, Table 2:
#: deceleration_experiments.csv)
REFERENCE_DATA = __import__("pathlib").Path(__file__).resolve().parent / "data"

import hashlib as _hashlib
import os as _os
from pathlib import Path as _Path

# In a source checkout the subpackages mpisph.decomposition, mpisph.io and mpisph.jobs are the top-level folders
# beside this one (pyproject.toml maps them so in an install). When this folder is imported from the checkout
# (cwd = the repository root shadows an installed copy), let the subpackages be found there too.
_checkout = _Path(__file__).resolve().parent.parent
if all((_checkout / sub / "__init__.py").is_file() for sub in ("decomposition", "io", "jobs")):
    __path__.append(str(_checkout))

# The one numba cache-key scheme: numba keys a cached function on its own file (and its closure values) only,
# so an edit to a module it calls would leave stale machine code. The cache folder is therefore keyed on the
# package's sources: <NUMBA_CACHE_DIR or ~/.cache/mpisph-numba>/<hash of every .py file of mpisph>. Closures that
# capture other compiled functions get deterministic ids (mpisph.effects.compose.stable) so that they are found.
import numba as _numba  # noqa: E402

_root = _Path(__file__).resolve().parent
_src = sorted([*_root.rglob("*.py"), *_root.parent.joinpath("decomposition").glob("*.py")])
_key = _hashlib.sha256(b"".join(p.read_bytes() for p in _src)).hexdigest()[:16]
_base = _Path(_os.environ["NUMBA_CACHE_DIR"]) if _os.environ.get("NUMBA_CACHE_DIR") else (
    _Path.home() / ".cache" / "mpisph-numba")
_numba.config.CACHE_DIR = str(_base / _key)

#: the public API's names, each an attribute of `mpisph.app.api` (loaded at the first use of one of them)
API = ("Scene", "Result", "run", "read_snapshot", "load_result", "world")


def __getattr__(name: str):
    import importlib
    if name in API:
        return getattr(importlib.import_module("mpisph.app.api"), name)
    if name == "stop":  # the stop rules' module (core: no MPI)
        return importlib.import_module("mpisph.solver.stop")
    raise AttributeError(f"module 'mpisph' has no attribute {name!r}")
