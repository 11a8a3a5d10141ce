"""How much memory a scene needs per rank, estimated from its specs before any particle is built.

Particle count: `mpisph.scene.shapes.estimated_count`, no lattice built: each body's volume (area in 2D) over the volume
per lattice point (dx^d on the cubic lattice, sqrt(3)/2 dx^2 on the triangular one); a box or rectangle is
counted exactly, lattice row by row.

Bytes (measured on the default scene, 106,431 particles, 3 steps on one rank: peak RSS 389 MB against 208 MB
after a 251-particle run in the same process, i.e. 1,701 B per particle):

- run state, `STATE_FACTOR` x the bytes of every field of `mpisph.solver.particles.FIELDS` (257 B per particle in 3D,
  193 B in 2D) per owned or ghost row: the fields, the integrator's start-of-step copies and rates, and an
  evaluation's stage arrays (pressure, sound speed, 1/rho, volume, correction matrices);
- neighbour lists, `LIST_FACTOR` x 8 B per neighbour per owned row: the CSR index (int64) and its exact-size copy
  coexist at the end of a build (`mpisph.solver.neighbours`); the neighbours are the lattice points within the padded
  search radius (2 h_over_dx + skin h_over_dx dx_max / dx spacings): 80 in the 3D interior at h/dx = 1.3 (75.9
  on average in the measured sphere, whose lists then hold 2 x 8 x 75.9 = 1,214 B per particle, which leaves
  487 B = 1.9 x 257 B for the state: `STATE_FACTOR`; the estimate of the measured run is 402 MB, +3 %);
- the initial set, which every rank builds whole before keeping its share (`mpisph.solver.simulation`): the built fields
  twice (per-body pieces and their concatenation) plus one body's positions: 194 B per particle in 3D, 138 B in
  2D (numpy's peak under tracemalloc);
- a snapshot, when the scene writes them: the writers build each file in memory before writing it
  (`mpisph.io.atomic`), so for that moment a rank also holds its owned rows of every field once more (the HDF5
  file's own overhead is a few kB);
- ghosts (halo and wall mirrors): a layer of the search reach on each face of a rank's domain that borders
  another rank (one face per ORB cut, up to 2d) or a wall;
- `BASE_BYTES` per rank: Python, numpy, numba and the compiled loops (208 MB after the small run, warm numba
  cache; compiling anew takes more, for the compile's duration).

A rank's estimate is the larger of the initial build and the run state, plus the base. `check_memory` compares
the ranks sharing a node with that node's MemAvailable (/proc/meminfo) and refuses in one line what exceeds it.
"""
from __future__ import annotations

import math

import numpy as np

from ..scene import shapes
from ..errors import ConfigError
from .particles import FIELDS, shape_of

#: run state per row as a multiple of the bytes of every field (see the module docstring)
STATE_FACTOR = 1.9
#: neighbour-list bytes per owned row as a multiple of 8 B x neighbours (the list and its exact-size copy)
LIST_FACTOR = 2.0
#: fields `geometry.build_bodies` returns for the whole initial set
BUILT_FIELDS = ("x", "v", "m", "h", "rho", "mat", "boundary", "body", "piece", "sponge_rate")
#: bytes per rank before any particle: interpreter, numpy, numba, the compiled loops
BASE_BYTES = 2.1e8
GIB = 2.0 ** 30


def estimate_particles(scene: dict) -> float:
    """Estimated particle count of a resolved scene (all bodies)."""
    dim = scene["scene"]["dim"]
    return float(sum(shapes.estimated_count(b, dim) for b in scene["bodies"]))


def _row_bytes(names, dim: int) -> int:
    """Bytes of one row of the named fields."""
    return sum(np.dtype(FIELDS[k].dtype).itemsize * math.prod(shape_of(FIELDS[k].shape, 1, dim)[1:]) for k in names)


def neighbours_per_particle(body: dict, scene: dict) -> float:
    """Neighbours of an interior particle of `body`: its lattice points within the padded search radius,
    2 h + skin h_max (`mpisph.solver.neighbours`), at most numerics.max_neighbours."""
    num = scene["numerics"]
    dx_max = max(b["spacing"] for b in scene["bodies"])
    radius = (2.0 + num["skin"] * dx_max / body["spacing"]) * num["h_over_dx"]  # spacings
    n = shapes.lattice_of(body).within(radius, scene["scene"]["dim"])
    return float(min(num["max_neighbours"], n))


def _cuts(n_ranks: int, dim: int) -> int:
    """Faces of a rank's ORB domain that border another rank: one per bisection, at most 2 dim."""
    return 0 if n_ranks <= 1 else min(2 * dim, math.ceil(math.log2(n_ranks)))


def estimate(scene: dict, n_ranks: int) -> dict:
    """The estimate's parts: particles (total, per rank, ghosts per rank) and bytes per rank (build, run, total)."""
    dim = scene["scene"]["dim"]
    num = scene["numerics"]
    counts = [shapes.estimated_count(b, dim) for b in scene["bodies"]]
    n = float(sum(counts))
    nb = sum(c * neighbours_per_particle(b, scene) for c, b in zip(counts, scene["bodies"])) / max(n, 1.0)
    imbalance = scene["decomposition"]["rebalance_threshold"] if n_ranks > 1 else 1.0
    n_local = n / n_ranks * imbalance
    reach = (2.0 + num["skin"]) * num["h_over_dx"]  # spacings
    faces = min(2 * dim, _cuts(n_ranks, dim) + len(scene["walls"]))
    ghosts = min(n, faces * reach * (n_local ** (1.0 / dim) + 2.0 * reach) ** (dim - 1)) if faces else 0.0
    build = (2 * _row_bytes(BUILT_FIELDS, dim) + 8 * dim) * n
    run = STATE_FACTOR * _row_bytes(FIELDS, dim) * (n_local + ghosts) + LIST_FACTOR * 8.0 * nb * n_local
    out = scene["output"]
    snapshot = _row_bytes(FIELDS, dim) * n_local if out["every_time"] > 0 or out["every_steps"] > 0 else 0.0
    return {"particles": n, "per_rank": n_local, "ghosts_per_rank": ghosts, "neighbours": nb,
            "build_bytes": build, "run_bytes": run, "snapshot_bytes": snapshot,
            "bytes_per_rank": BASE_BYTES + max(build, run + snapshot)}


def estimate_bytes_per_rank(scene: dict, n_ranks: int) -> float:
    """Estimated peak memory (bytes) of one rank running `scene` on `n_ranks` ranks."""
    return estimate(scene, n_ranks)["bytes_per_rank"]


def mem_available() -> float | None:
    """MemAvailable of this node (bytes, /proc/meminfo), or None when it cannot be read."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    value, unit = line.split()[1:3]
                    return float(value) * {"kB": 1024.0}.get(unit, 1.0)
    except (OSError, ValueError, IndexError):
        return None
    return None


def check_memory(scene: dict, n_ranks: int, nodes: list | None = None, available: float | None = None) -> dict:
    """Refuse (ConfigError, one line) a scene whose estimate exceeds the available memory; returns the estimate.

    `nodes`: [(ranks on the node, its MemAvailable in bytes or None), ...] for every node of the run
    (`mpisph.decomposition.node_memory`, collective), so that all ranks see the same nodes and raise together.
    Without it the ranks are taken to share this node (`available` bytes, default MemAvailable). Skipped where
    the memory cannot be read."""
    est = estimate(scene, n_ranks)
    need = est["bytes_per_rank"]
    if nodes is None:
        nodes = [(n_ranks, mem_available() if available is None else available)]
    known = [(k, a) for k, a in nodes if a is not None]
    if not known:
        return est
    k, avail = max(known, key=lambda ka: ka[0] * need / ka[1] if ka[1] > 0 else math.inf)
    if k * need > avail:
        on_node = f", {k} ranks on a node: {k * need / GIB:.3g} GiB" if k > 1 else ""
        raise ConfigError(f"scene {scene['scene']['name']!r}: about {est['particles']:.3g} particles need about "
                          f"{need / GIB:.3g} GiB per rank on {n_ranks} rank(s){on_node}, but "
                          f"{avail / GIB:.3g} GiB is available (MemAvailable): use a coarser spacing, or more "
                          "nodes (mpisph.solver.memory_estimate)")
    return est
