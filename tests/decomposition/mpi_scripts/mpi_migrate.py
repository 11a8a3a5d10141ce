"""Migration and rebalancing conserve particles exactly; gather_owned, refresh and empty ranks behave.

Usage: mpiexec -n N python mpi_migrate.py DIM METHOD SEED   (prints 'migrate ok ...' on rank 0)
"""
import sys

import numpy as np
from mpi4py import MPI

from mpi_common import allgather_rows, check, make_particles, my_share
from mpisph.decomposition import MPIDomain, run_guarded
from mpisph.decomposition.ghosts import owner_of
from mpisph.exact_sum import exact_sum_local
from mpisph.solver.particles import Particles


def same_particles(a: Particles, b: Particles) -> bool:
    return a.names == b.names and len(a) == len(b) and all(
        a.arrays[k].dtype == b.arrays[k].dtype and np.array_equal(a.arrays[k], b.arrays[k]) for k in a.names)


def invariants(dom: MPIDomain, p: Particles):
    n = dom.sum(p.n_local)
    mass = dom.exact_sum(p.m)
    mom = dom.exact_sum(p.m[:, None] * p.v)
    return n, mass.tobytes(), mom.tobytes()


def check_owned(dom: MPIDomain, p: Particles) -> None:
    check(len(p) == p.n_local, "decompose returned ghost rows")
    check(np.all(np.diff(p.gid) > 0), "owned rows not sorted by gid")
    check(np.all(owner_of(p.x, *dom.boxes) == dom.rank), "a particle outside its owner's box")


def test_conservation(comm, dim: int, method: str, seed: int) -> str:
    n_total = 1200
    p0 = make_particles(my_share(n_total, comm, seed), dim, seed)
    dom = MPIDomain(comm, method=method, rebalance_threshold=1.2)
    ref = dom.gather_owned(p0)
    # serial values of the invariants on the gathered input (root), broadcast
    ref_inv = dom.bcast(None if ref is None else (n_total, exact_sum_local(ref.m).tobytes(),
                                                  exact_sum_local(ref.m[:, None] * ref.v).tobytes()))
    p = dom.decompose(p0)
    check_owned(dom, p)
    check(invariants(dom, p) == ref_inv, "invariants changed by the first migration")
    got = dom.gather_owned(p)
    if dom.is_root:
        check(same_particles(got, ref), "gather_owned after migration differs from the input")
    check(dom.n_rebalances == 0 and dom.last_imbalance < 1.2, f"first imbalance {dom.last_imbalance}")
    rng = np.random.default_rng([seed, dom.rank, 7])
    for step in range(3):  # small random moves: migration without rebalancing
        p.x[:] += rng.normal(scale=0.03, size=p.x.shape)
        moved = dom.gather_owned(p)
        p = dom.decompose(p)
        check_owned(dom, p)
        check(invariants(dom, p) == ref_inv, f"invariants changed at step {step}")
        got = dom.gather_owned(p)
        if dom.is_root:
            check(same_particles(got, moved), f"particle set changed at step {step}")
    n_before = dom.n_rebalances
    p.x[:] = 0.2 * p.x ** 3  # crowd everything into one corner: forces a rebalance
    moved = dom.gather_owned(p)
    p = dom.decompose(p)
    check_owned(dom, p)
    check(dom.n_rebalances == n_before + 1, "no rebalance after crowding")
    check(dom.last_imbalance < 1.05, f"imbalance {dom.last_imbalance} after rebalance")
    check(invariants(dom, p) == ref_inv, "invariants changed by rebalancing")
    got = dom.gather_owned(p)
    if dom.is_root:
        check(same_particles(got, moved), "particle set changed by rebalancing")
    for k in ("migrate", "wait"):
        check(dom.timings[k] > 0.0, f"timing {k} not recorded")
    return f"{dom.n_rebalances} rebalance(s), imbalance {dom.last_imbalance:.3f}"


def test_refresh(comm, dim: int, method: str, seed: int) -> None:
    dom = MPIDomain(comm, method=method)
    p = dom.decompose(make_particles(my_share(800, comm, seed), dim, seed))
    g = dom.build_halo(p, 0.15)
    n = g.n_local
    old = {k: a[n:].copy() for k, a in g.arrays.items()}
    g.v[:n] += 1.0
    g.S[:n] *= 3.0
    g.mat[:n] += 5
    g.rho[:n] *= 2.0
    dom.refresh(g, ["v", "S", "mat"])
    owners = allgather_rows(comm, g)
    by_gid = {int(q): i for i, q in enumerate(owners["gid"])}
    rows = np.array([by_gid[int(q)] for q in g.gid[n:]], dtype=np.int64)
    for k in ("v", "S", "mat"):
        check(np.array_equal(g.arrays[k][n:], owners[k][rows]), f"refreshed ghost {k} not the owner's value")
    for k in g.names:
        if k not in ("v", "S", "mat"):
            check(np.array_equal(g.arrays[k][n:], old[k]), f"ghost {k} changed although not named")
    check(comm.allreduce(len(g) - n) > 0, "no ghosts: the refresh test is vacuous")
    check(dom.timings["halo"] > 0.0, "halo timing not recorded")
    # stage arrays (one row per particle row, not particle fields) travel in the same message as the named
    # fields: the ghosts get the owners' rows of each, and only the ghost rows change
    pres = np.full(len(g), np.nan)
    pres[:n] = g.gid[:n] * 0.5 + 1.0
    tens = np.full((len(g), dim, dim), np.nan)
    tens[:n] = g.gid[:n, None, None] * np.arange(dim * dim).reshape(dim, dim)
    g.x[:n] += 1e-3
    dom.refresh(g, ["x"], (("pressure", pres), ("Slim", tens)))
    own = {k: comm.allgather(a[:n]) for k, a in (("pressure", pres), ("Slim", tens), ("x", g.x))}
    for k, a in (("pressure", pres), ("Slim", tens), ("x", g.x)):
        ref = np.concatenate(own[k])[rows]
        check(np.array_equal(a[n:], ref), f"refreshed ghost rows of {k} not the owner's values")
    check(np.array_equal(pres[:n], g.gid[:n] * 0.5 + 1.0), "refresh changed an owned row of an array")
    try:
        dom.refresh(g, ["x"], (("bad", np.zeros((n, 2))),))  # too few rows: every rank refuses alike
        check(False, "an array without a row per particle row was accepted")
    except ValueError as e:
        check("'bad'" in str(e) and "rows" in str(e), f"unclear error: {e}")


def test_empty_ranks(comm, dim: int, method: str) -> None:
    """Fewer particles than ranks: some ranks own nothing, every call still works."""
    size = comm.Get_size()
    gids = np.arange(size - 1) if comm.Get_rank() == size - 1 else np.zeros(0, dtype=np.int64)
    p0 = make_particles(gids, dim, 11)
    dom = MPIDomain(comm, method=method)
    p = dom.decompose(p0)
    check_owned(dom, p)
    check(comm.allreduce(p.n_local) == size - 1, "particles lost")
    check(comm.allreduce(int(p.n_local == 0)) >= 1, "no empty rank: the test is vacuous")
    g = dom.build_halo(p, 10.0)
    dom.refresh(g, ["x", "S"])
    check(len(g) - g.n_local == (size - 1) - p.n_local, "with a huge reach every foreign particle is a ghost")
    m = dom.exact_sum(g.m[: g.n_local])
    all_p = make_particles(np.arange(size - 1), dim, 11)
    check(m.tobytes() == exact_sum_local(all_p.m).tobytes(), "exact_sum with empty ranks")
    got = dom.gather_owned(g)
    if dom.is_root:
        check(same_particles(got, all_p), "gather_owned with empty ranks")
    lo = dom.min(float(p.x[:, 0].min()) if p.n_local else np.inf)
    check(lo == all_p.x[:, 0].min(), "min with empty ranks")
    none = Particles.empty(dim, 0, p0.names)
    z = dom.exact_sum(none.v)
    check(z.shape == (dim,) and not z.any(), "exact_sum of nothing")


def main() -> None:
    comm = MPI.COMM_WORLD
    dim, method, seed = int(sys.argv[1]), sys.argv[2], int(sys.argv[3])
    info = test_conservation(comm, dim, method, seed)
    test_refresh(comm, dim, method, seed)
    test_empty_ranks(comm, dim, method)
    if comm.Get_rank() == 0:
        print(f"migrate ok: {info}", flush=True)


if __name__ == "__main__":
    run_guarded(main, MPI.COMM_WORLD)
