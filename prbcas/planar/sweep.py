"""The planar kind's part of a load sweep: its continuation order and its warm-started chunk solver.

The core's sweep driver (:func:`prbcas.core.sweep.run_sweep`) puts the loads in
:func:`continuation_order` (a serpentine through the load grid, so that each load warm-starts from a
near neighbour), cuts them into chunks of consecutive loads, each starting from the unloaded
solution, and runs the chunks on an executor; :func:`sweep_plan` tells it how a planar chunk is
solved (:func:`solve_chunk`) here and in a worker process (:func:`solve_chunk_task`).
"""

from __future__ import annotations

import numpy as np

from ..core.executors import worker_lock, worker_object
from ..core.fallback import rescue, solve_load
from ..core.options import ContinuumOptions
from ..core.status import Status
from ..core.sweep import ChunkResult, SweepPlan
from .collocation import Collocation, discretise
from .collocation_loads import discretise_loaded
from .newton import choose_compiled
from .solvers import check_accepted, solvers_for, stabilise, unloaded_outcome


def continuation_order(wrenches: np.ndarray) -> np.ndarray:
    """An ordering of the loads in which consecutive loads are neighbours (a serpentine sweep).

    Each component is normalised by its range and binned into about N^(1/3) levels; the bins are
    swept boustrophedon-fashion so that each load warm-starts from a near one. On a Cartesian or
    polar grid the order visits grid neighbours.
    """
    W = np.asarray(wrenches, dtype=float)
    N = W.shape[0]
    if N <= 2:
        return np.arange(N)
    if W.shape[1] != 3:
        return _serpentine(W)
    keys = []
    for j in range(3):
        col = W[:, j]
        uniq = np.unique(col)
        if uniq.size <= max(2, round(N ** (1 / 3)) * 4):
            keys.append(np.searchsorted(uniq, col))
        else:
            lo, hi = col.min(), col.max()
            nb = max(1, round(N ** (1 / 3)))
            keys.append(np.minimum(((col - lo) / (hi - lo) * nb).astype(int), nb - 1))
    # most significant: the moment, then fy, then fx; flip direction on odd parents
    a, b, c = keys[2], keys[1], keys[0]
    b_s = np.where(a % 2 == 0, b, -b)
    c_s = np.where((a + b) % 2 == 0, c, -c)
    return np.lexsort((c_s, b_s, a))


def _level_keys(col: np.ndarray, N: int) -> np.ndarray:
    """The level of each value of one component (its distinct values, or about N^(1/3) bins)."""
    uniq = np.unique(col)
    if uniq.size <= max(2, round(N ** (1 / 3)) * 4):
        return np.searchsorted(uniq, col)
    lo, hi = col.min(), col.max()
    nb = max(1, round(N ** (1 / 3)))
    return np.minimum(((col - lo) / (hi - lo) * nb).astype(int), nb - 1)


def _serpentine(W: np.ndarray) -> np.ndarray:
    """:func:`continuation_order` for parameter rows p of loads along the member (any number of columns):
    the last column most significant, each column's direction flipped on odd parents. A column that is
    the same for all loads (a point load common to the set) adds nothing."""
    N = W.shape[0]
    keys = [_level_keys(W[:, j], N) for j in range(W.shape[1])]
    parent = np.zeros(N, dtype=np.int64)
    flipped = []
    for k in reversed(keys):
        flipped.append(np.where(parent % 2 == 0, k, -k))
        parent = parent + k
    return np.lexsort(tuple(reversed(flipped)))


def solve_chunk(col: Collocation, W: np.ndarray, solver: str, options: ContinuumOptions, tick=None) -> ChunkResult:
    """Solve consecutive loads W (m×3, in continuation order), each from the previous converged one.

    The first load starts from the unloaded solution. With Newton, blocks of loads go through one
    CasADi sweep (:meth:`prbcas.planar.newton.NewtonEngine.sweep`), each load from the secant prediction
    along the two loads solved before it; the sweep's results are accepted up to the first load
    whose residual check fails, which goes down the rest of the core's fallback ladder
    (:func:`prbcas.core.fallback.rescue`: Newton from the unloaded shape, IPOPT, continuation) before
    the next block starts from it (without prediction). With IPOPT first, each load goes through the
    whole ladder (:func:`prbcas.core.fallback.solve_load`) from the previous converged load. Every
    solution is checked for stability *before* it seeds the next load: an unstable one (a saddle,
    beyond buckling) is re-solved by :func:`prbcas.planar.solvers.stabilise`, so the sweep never
    continues along an unstable branch. The mesh-resolution check
    (:func:`prbcas.planar.solvers.check_accepted`) follows.
    """
    sv = solvers_for(col, options)
    z_unl = unloaded_outcome(sv).z
    block = options.newton.block
    m = W.shape[0]
    res = ChunkResult.empty(m, col.n_unknowns)
    gap = np.full(m, np.nan)  # the engine's resolution gaps of the loads it solved (check_accepted)
    guess, guess_w, prev = z_unl, np.zeros(col.n_params), None  # prev: the solved (z, w) before guess, if adjacent
    i = 0
    while i < m:
        if solver == "newton":
            hist = None if prev is None else (guess_w, prev[0], prev[1])
            Wb = W[i:i + block]
            Zb, It, R, Cb, Gb = sv.engine.sweep(guess, Wb, hist)
            j, saddle = _accepted_prefix(sv, Zb, Wb, R, Cb)
            res.Z[i:i + j], res.success[i:i + j], res.iterations[i:i + j] = Zb[:j], True, It[:j]
            gap[i:i + j] = Gb[:j]
            res.status[i:i + j] = [Status.SUCCESS] * j
            res.messages[i:i + j] = ["newton"] * j
            res.solver[i:i + j] = ["newton"] * j
            if j:
                prev = (Zb[j - 2], W[i + j - 2]) if j >= 2 else (guess, guess_w)
                guess, guess_w = Zb[j - 1], W[i + j - 1]
            i += j
            if tick is not None and j:
                tick(j)
            if j == len(Wb):
                continue
            if saddle:
                out = stabilise(sv, W[i])
                out.iterations += int(It[j])
            else:
                _, why = sv.newton_failure(int(It[j]), float(R[j]))
                out = rescue(sv, W[i], guess, z_unl, "newton", why, int(It[j]))
                out = sv.post_check(out, W[i]) if out.success else out
        else:
            out = solve_load(sv, W[i], guess, z_unl, solver)
        res.put(i, out)
        guess, guess_w = (out.z, W[i]) if out.success else (z_unl, np.zeros(col.n_params))
        prev = None
        i += 1
        if tick is not None:
            tick(1)
    check_accepted(sv, res.Z, W, res.success, res.status, res.messages, res.solver, stability=False, gap=gap)
    return res


def _accepted_prefix(sv, Zb, Wb, R, Cb) -> tuple[int, bool]:
    """How many leading loads of a Newton block are accepted and stable, and whether the block stops
    at a saddle: a saddle must not seed the next loads, so the block is accepted up to its first
    unstable load, which is stabilised (IPOPT) before the sweep goes on from it."""
    ok = sv.accepted(Zb, Wb, R)
    j = int(np.argmin(ok)) if not ok.all() else ok.size
    if j:
        unstable = sv.col.unstable(Zb[:j], Wb[:j], compression=Cb[:j])
        if unstable.any():
            return int(np.argmax(unstable)), True
    return j, False


def solve_chunk_task(task: tuple) -> ChunkResult:
    """Solve one chunk in a worker process: ``task = (beam, mesh, W, solver, compiled, options[, layout])``
    (the load layout with loads along the member; W then holds parameter rows).

    The worker keeps the beams it has seen (:func:`prbcas.core.executors.worker_object`), so the
    CasADi Functions are built once.
    """
    beam, mesh, W, solver, compiled, options, *layout = task
    with worker_lock():
        if layout and layout[0] is not None:  # loads along the member
            col = discretise_loaded(worker_object(beam), mesh, worker_object(layout[0]))
        else:
            col = discretise(worker_object(beam), mesh)
        if solver == "newton":
            choose_compiled(solvers_for(col, options).engine, len(W), compiled)
        return solve_chunk(col, np.asarray(W, dtype=float), solver, options)


def sweep_plan(col: Collocation, solver: str, options: ContinuumOptions, compiled: bool = False) -> SweepPlan:
    """The planar kind's :class:`prbcas.core.sweep.SweepPlan` for ``col`` (``compiled``: workers run
    the Newton engine as compiled C, as this process does)."""
    # (with loads along the member their layout goes to the workers too: both must pickle)
    member = col.beam if col.layout is None else (col.beam, col.layout)
    return SweepPlan(member=member, member_name="beam" if col.layout is None else "beam or its load profiles",
                     n_unknowns=col.n_unknowns, order=continuation_order,
                     chunk_size=options.chunk_size,
                     local=lambda W, tick: solve_chunk(col, W, solver, options, tick),
                     task=solve_chunk_task,
                     task_args=lambda W: (col.beam, col.mesh, np.asarray(W), solver, compiled, options)
                     + (() if col.layout is None else (col.layout,)))
