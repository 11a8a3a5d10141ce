"""`MPIDomain`: the `mpisph.solver.domain` contract on many MPI ranks (ORB or slab boxes, migration, halo, reductions).

Each rank owns the particles inside its box [lo, hi) (m). `decompose` recomputes the boxes on the first call and
whenever the work imbalance max(work) / mean(work) exceeds `rebalance_threshold`, then migrates every particle
to its owner (all fields). `build_halo` appends ghost copies of every foreign particle within `reach` (m) of
this rank's box; `refresh` updates named ghost fields through the stored plan. Work per particle comes from
`weights_fn(p)` (e.g. neighbour counts; default 1 each).

`run_guarded` (errors.py, re-exported here) is the entry-point guard: an exception on any rank prints one line
and aborts all ranks.
"""
from __future__ import annotations

import logging
import pickle
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
from mpi4py import MPI

from mpisph import exact_sum as exact
from mpisph.solver.domain import split_totals
from mpisph.errors import error_line  # re-exported
from mpisph.solver.particles import Particles, row_views

from . import exchange
from .errors import run_guarded  # re-exported
from .ghosts import ghost_send_lists, owner_of
from .orb import bisect_boxes, quantize_weights, weight_stats
from .slab import AXIS_NAMES, parse_axis, slab_boxes
from .traffic import Traffic

__all__ = ["MPIDomain", "CommReduce", "HaloPlan", "run_guarded", "error_line"]

log = logging.getLogger("mpisph.decomposition")

METHODS = ("orb", "slab")


class CommReduce:
    """`orb.Reduce` over an MPI communicator (Allreduce; exact for integers and for min); each call is counted in
    `traffic` (purpose 'reduce') when one is given."""

    def __init__(self, comm, traffic: Traffic | None = None):
        self.comm = comm
        self.traffic = traffic

    def sum(self, a: np.ndarray) -> np.ndarray:
        out = np.ascontiguousarray(a).copy()
        self.comm.Allreduce(MPI.IN_PLACE, out, op=MPI.SUM)
        if self.traffic is not None:
            self.traffic.collective("reduce", out.nbytes)
        return out

    def min(self, a: np.ndarray) -> np.ndarray:
        out = np.ascontiguousarray(a).copy()
        self.comm.Allreduce(MPI.IN_PLACE, out, op=MPI.MIN)
        if self.traffic is not None:
            self.traffic.collective("reduce", out.nbytes)
        return out


@dataclass
class HaloPlan:
    """What `build_halo` sent and received, replayed by `refresh`."""

    send_idx: np.ndarray  # owned rows sent, grouped by destination rank
    send_counts: np.ndarray
    recv_counts: np.ndarray  # ghosts from each source rank, in rank order
    n_local: int

    def __post_init__(self):
        self.n_ghost = int(self.recv_counts.sum())  # ghost rows (every refresh checks it)
        # what each refresh sends (no rows go to this rank itself: `ghost_send_lists`), counted once per plan
        self.peers = int(np.count_nonzero(self.send_counts))
        self.n_sent = int(self.send_counts.sum())


class MPIDomain:
    """Domain decomposition over `comm` (see `mpisph.solver.domain` for the contract). `decompose` also sets the
    'rank' field, when allocated, to the owner rank.

    Attributes: `boxes` (lo, hi) each (size, dim) or None before the first `decompose`; `last_imbalance`
    (max/mean work of the boxes in use after the last `decompose`); `n_rebalances` (box recomputations after
    the first); `timings` (seconds accumulated: 'migrate' in `decompose`, 'halo' in `build_halo`/`refresh`,
    'wait' in barrier, bcast and reductions, where the load imbalance of the preceding work shows up);
    `traffic` (`decomposition.traffic.Traffic`: calls, messages and bytes this rank sent, by purpose).
    """

    def __init__(self, comm, method: str = "orb", axis="auto", rebalance_threshold: float = 1.1,
                 weights_fn: Callable[[Particles], np.ndarray] | None = None):
        if method not in METHODS:
            raise ValueError(f"method = {method!r}: allowed 'orb' or 'slab'")
        if not (isinstance(rebalance_threshold, (int, float)) and rebalance_threshold >= 1.0):
            raise ValueError(f"rebalance_threshold = {rebalance_threshold!r}: allowed a number >= 1")
        if weights_fn is not None and not callable(weights_fn):
            raise ValueError(f"weights_fn = {weights_fn!r}: allowed None or a function p -> weights")
        self.comm = comm
        self.method = method
        self.axis = parse_axis(axis)
        self.rebalance_threshold = float(rebalance_threshold)
        self.weights_fn = weights_fn
        self.rank = comm.Get_rank()
        self.size = comm.Get_size()
        self.is_root = self.rank == 0
        self.boxes: tuple[np.ndarray, np.ndarray] | None = None
        self.slab_axis: int | None = None
        self.last_imbalance = float("nan")
        self.n_rebalances = 0
        self.timings = {"migrate": 0.0, "halo": 0.0, "wait": 0.0}
        self.traffic = Traffic(self.rank)
        self._reduce = CommReduce(comm, self.traffic)
        self._plan: HaloPlan | None = None
        self._programs: dict[tuple, exchange.RefreshProgram] = {}  # prepared refreshes of the plan, by fields

    @property
    def ghost_rows(self) -> int:
        """Ghost rows of the halo in use (0 before the first `build_halo`)."""
        return self._plan.n_ghost if self._plan is not None else 0

    @property
    def name(self) -> str:
        if self.method == "orb":
            return "orb"
        axis = self.slab_axis if self.slab_axis is not None else self.axis
        return f"slab-{AXIS_NAMES[axis]}" if axis != "auto" else "slab-auto"

    # ---- decomposition -------------------------------------------------------------------------------------
    def decompose(self, p: Particles) -> Particles:
        t0 = time.perf_counter()
        self._check_layout(p)
        owned = p if len(p) == p.n_local else p.owned()
        x = np.ascontiguousarray(owned.x, dtype=np.float64)
        w = self._work_units(owned)
        first = self.boxes is None
        if first:
            self._compute_boxes(x, w)
        owner, imbalance = self._owners(x, owned.gid, w)
        if not first and imbalance > self.rebalance_threshold:
            before = imbalance
            self._compute_boxes(x, w)
            owner, imbalance = self._owners(x, owned.gid, w)
            self.n_rebalances += 1
            if self.is_root:
                log.info("%s: rebalanced (imbalance %.3f -> %.3f)", self.name, before, imbalance)
        self.last_imbalance = imbalance
        stay = owner == self.rank
        leave = np.flatnonzero(~stay)
        leave = leave[np.argsort(owner[leave], kind="stable")]  # grouped by destination
        send_counts = np.bincount(owner[leave], minlength=self.size).astype(np.int64)
        lay = exchange.layout(owned.arrays, owned.names)
        recv_counts = self._exchange_counts(send_counts)
        rows = exchange.alltoallv_rows(self.comm, exchange.pack_rows(owned.arrays, lay, leave), send_counts,
                                       recv_counts)
        self.traffic.rows("migrate", send_counts, exchange.row_bytes(lay))
        if len(leave) == 0 and len(rows) == 0:
            arrays = {k: a.copy() for k, a in owned.arrays.items()}
        else:
            arrivals = exchange.unpack_rows(rows, lay)
            arrays = {k: np.concatenate([a[stay], arrivals[k]]) for k, a in owned.arrays.items()}
        if not np.all(arrays["gid"][1:] > arrays["gid"][:-1]):
            by_gid = np.argsort(arrays["gid"], kind="stable")
            arrays = {k: a[by_gid] for k, a in arrays.items()}
        if "rank" in arrays:
            arrays["rank"][:] = self.rank
        self._set_plan(None)
        if self.is_root:
            log.debug("%s: imbalance %.3f", self.name, imbalance)
        self.timings["migrate"] += time.perf_counter() - t0
        return Particles(p.dim, arrays)

    def _check_layout(self, p: Particles) -> None:
        """Every rank must hold the same fields with the same dtypes and trailing shapes (else no rank goes on)."""
        for k in ("gid", "x"):
            if k not in p:
                raise ValueError(f"particles lack field {k!r}: the domain needs 'gid' and 'x'")
        sig = (p.dim, tuple((k, a.dtype.str, a.shape[1:]) for k, a in p.arrays.items()))
        sigs = self.comm.allgather(sig)
        self.traffic.collective("layout", len(pickle.dumps(sig)))
        if any(s != sigs[0] for s in sigs):
            bad = next(r for r, s in enumerate(sigs) if s != sigs[0])
            raise ValueError(f"particle fields differ between ranks: rank 0 has {sigs[0]!r}, rank {bad} {sigs[bad]!r}")

    def _work_units(self, owned: Particles) -> np.ndarray:
        if self.weights_fn is None:
            w = np.ones(owned.n_local)
        else:
            w = np.asarray(self.weights_fn(owned), dtype=np.float64).reshape(-1)[: owned.n_local]
            if len(w) != owned.n_local:
                raise ValueError(f"weights_fn returned {len(w)} weights: allowed one per owned particle "
                                 f"({owned.n_local})")
        w_max, integer, ok = weight_stats(w)
        g = self._reduce.min(np.array([-w_max, float(integer), float(ok)]))
        if g[2] < 1.0:
            raise ValueError("weights_fn returned a negative or non-finite weight: allowed finite weights >= 0")
        return quantize_weights(w, -g[0], bool(g[1]))

    def _compute_boxes(self, x: np.ndarray, w: np.ndarray) -> None:
        if self.method == "orb":
            lo, hi = bisect_boxes(x, w, self.size, self._reduce)
        else:
            lo, hi, self.slab_axis = slab_boxes(x, w, self.size, self._reduce, self.axis)
        self.boxes = (lo, hi)

    def _owners(self, x: np.ndarray, gid: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, float]:
        """Owner rank of every particle and the imbalance max/mean of the work per rank (exact integer sums)."""
        owner = owner_of(x, *self.boxes)
        lost = owner < 0
        work = np.zeros(self.size + 1, dtype=np.int64)
        np.add.at(work, owner[~lost], w[~lost])
        work[-1] = np.count_nonzero(lost)
        work = self._reduce.sum(work)
        if work[-1] > 0:
            where = f" (e.g. gid {int(gid[lost][0])})" if lost.any() else ""
            raise ValueError(f"{int(work[-1])} particles have non-finite positions{where}: allowed finite x")
        total = int(work[:-1].sum())
        return owner, (float(work[:-1].max()) * self.size / total if total > 0 else 1.0)

    # ---- halo ----------------------------------------------------------------------------------------------
    def build_halo(self, p: Particles, reach: float) -> Particles:
        t0 = time.perf_counter()
        if self.boxes is None:
            raise ValueError("build_halo called before decompose: the domain has no boxes yet")
        if not (np.isfinite(reach) and reach >= 0.0):
            raise ValueError(f"reach = {reach!r}: allowed a finite distance >= 0 (m)")
        n = p.n_local
        lo, hi = self.boxes
        lists = ghost_send_lists(np.ascontiguousarray(p.x[:n]), lo, hi, self.rank, float(reach))
        send_idx = np.concatenate(lists).astype(np.int64)
        send_counts = np.array([len(a) for a in lists], dtype=np.int64)
        recv_counts = self._exchange_counts(send_counts)
        lay = exchange.layout(p.arrays, p.names)
        rows = exchange.alltoallv_rows(self.comm, exchange.pack_rows(p.arrays, lay, send_idx), send_counts,
                                       recv_counts)
        self.traffic.rows("halo", send_counts, exchange.row_bytes(lay))
        ghosts = exchange.unpack_rows(rows, lay)
        self._set_plan(HaloPlan(send_idx, send_counts, recv_counts, n))
        out = Particles(p.dim, {k: np.concatenate([a[:n], ghosts[k]]) for k, a in p.arrays.items()}, n)
        self.timings["halo"] += time.perf_counter() - t0
        return out

    def refresh(self, p: Particles, names, arrays=()) -> None:
        t0 = time.perf_counter()
        plan = self._plan
        if plan is None:
            raise ValueError("refresh called without a halo: call build_halo after decompose first")
        names = (names,) if isinstance(names, str) else tuple(names)
        for k in names:
            if k not in p:
                raise ValueError(f"refresh: field {k!r} not allocated: allowed {', '.join(p.names)}")
        if p.n_local != plan.n_local or len(p) < plan.n_local + plan.n_ghost:
            raise ValueError(f"refresh: particles have {p.n_local} owned + {len(p) - p.n_local} ghost rows, the halo "
                             f"plan {plan.n_local} + {plan.n_ghost}: call build_halo again")
        extra = row_views(arrays, len(p), "refresh")
        views = p.float_row_views(names) if names else ()
        if views is None and extra:  # a field that is not float64: the generic path below, the arrays apart
            self._run_program(((), tuple(n for n, _ in arrays)), extra, plan)
        elif views is not None:
            if views or extra:
                self._run_program((names, tuple(n for n, _ in arrays)), views + extra, plan)
            names = ()
        if names:
            lay = exchange.layout(p.arrays, names)
            rows = exchange.alltoallv_rows(self.comm, exchange.pack_rows(p.arrays, lay, plan.send_idx),
                                           plan.send_counts, plan.recv_counts)
            self.traffic.sent("refresh", plan.peers, plan.n_sent * exchange.row_bytes(lay))
            for k, a in exchange.unpack_rows(rows, lay).items():
                p.arrays[k][plan.n_local:plan.n_local + plan.n_ghost] = a
        self.timings["halo"] += time.perf_counter() - t0

    def _run_program(self, key: tuple, views: tuple, plan: HaloPlan) -> None:
        """Send the owners' rows of the (n, w) float64 `views` to the ghost rows, through the program kept for `key`
        (rows after the halo, the wall mirrors, are the solver's)."""
        prog = self._programs.get(key)
        if prog is None:
            width = sum(v.shape[1] for v in views)
            prog = self._programs[key] = exchange.RefreshProgram(self.comm, width, plan.send_counts,
                                                                  plan.recv_counts)
        prog.run(views, plan.send_idx, plan.n_local)
        self.traffic.sent("refresh", plan.peers, plan.n_sent * 8 * prog.send.shape[1])

    def _exchange_counts(self, send_counts: np.ndarray) -> np.ndarray:
        """`exchange.exchange_counts`, counted (purpose 'counts': one int64 to each rank)."""
        self.traffic.collective("counts", 8 * self.size)
        return exchange.exchange_counts(self.comm, send_counts)

    def _set_plan(self, plan: HaloPlan | None) -> None:
        for prog in self._programs.values():
            prog.free()
        self._programs = {}
        self._plan = plan

    # ---- reductions and collectives ------------------------------------------------------------------------
    def _waited(self, t0: float) -> None:
        self.timings["wait"] += time.perf_counter() - t0

    def min(self, x: float) -> float:
        t0 = time.perf_counter()
        out = float(self._reduce.min(np.array([x], dtype=np.float64))[0])
        self._waited(t0)
        return out

    def max(self, x: float) -> float:
        t0 = time.perf_counter()
        out = -float(self._reduce.min(np.array([-x], dtype=np.float64))[0])
        self._waited(t0)
        return out

    def maxima(self, xs) -> np.ndarray:
        """Element-wise global maxima of a few numbers, in one reduction (exact)."""
        t0 = time.perf_counter()
        out = -self._reduce.min(-np.asarray(xs, dtype=np.float64))
        self._waited(t0)
        return out

    def sum(self, x):
        """Global sum of a number or an array (diagnostics only: the order of addition depends on the ranks)."""
        t0 = time.perf_counter()
        a = np.asarray(x)
        kind = np.int64 if a.dtype.kind in "iub" else np.float64
        out = self._reduce.sum(a.astype(kind).reshape(-1)).reshape(a.shape)
        self._waited(t0)
        return out.item() if a.ndim == 0 else out

    def exact_sum(self, values: np.ndarray) -> np.ndarray:
        """Column sums over all ranks of the rows of `values`, exact and rounded once (`mpisph.exact_sum`): one
        integer Allreduce of the accumulators, the same bits on every rank and for every rank count."""
        return self.exact_totals([self.exact_partial(values)])[0]

    def exact_partial(self, values: np.ndarray) -> np.ndarray:
        """This rank's exact accumulators of the column sums of `values` (no communication; see `exact_totals`)."""
        if len(values) * self.size > exact.MAX_ROWS:
            raise ValueError(f"exact_sum of {len(values)} rows on each of {self.size} ranks: allowed at most "
                             f"{exact.MAX_ROWS} rows in all (mpisph.exact_sum.MAX_ROWS)")
        return exact.accumulators(values)

    def exact_totals(self, partials: list[np.ndarray]) -> list[np.ndarray]:
        """The column sums over all ranks of each of `partials` (`exact_partial`), each exact and rounded once: one
        integer Allreduce for them all, the bits of `exact_sum` on each."""
        t0 = time.perf_counter()
        acc = np.concatenate(partials) if partials else np.zeros((0, exact.WIDTH), dtype=np.int64)
        self.comm.Allreduce(MPI.IN_PLACE, acc, op=MPI.SUM)
        self.traffic.collective("reduce", acc.nbytes)
        out = split_totals(partials, acc)
        self._waited(t0)
        return out

    def gather_owned(self, p: Particles) -> Particles | None:
        owned = p if len(p) == p.n_local else p.owned()
        lay = exchange.layout(owned.arrays, owned.names)
        rows = exchange.gatherv_rows(self.comm, exchange.pack_rows(owned.arrays, lay, np.arange(owned.n_local)))
        if not self.is_root:
            return None
        return Particles(p.dim, exchange.unpack_rows(rows, lay)).sorted_by_gid()

    def barrier(self) -> None:
        t0 = time.perf_counter()
        self.comm.Barrier()
        self.traffic.collective("sync", 0)
        self._waited(t0)

    def bcast(self, obj):
        t0 = time.perf_counter()
        out = self.comm.bcast(obj, root=0)
        self.traffic.collective("sync", 0)  # small Python objects (verdicts, diagnostics): their size not counted
        self._waited(t0)
        return out

    def abort(self, code: int = 1) -> None:
        self.comm.Abort(code)
