"""Sweeps over a load set: continuation order, chunks, executors.

:func:`run_sweep` puts the loads in :func:`continuation_order` (a serpentine through the load grid,
so that each load warm-starts from a near neighbour), cuts them into chunks of consecutive loads,
each starting from the unloaded solution, and runs the chunks on an executor
(:mod:`prbcas.core.executors`): serially by default, or on local processes or a Dask cluster, with
identical results, since a chunk's result does not depend on where it runs.
"""

from __future__ import annotations

import pickle

import numpy as np

from ..core.executors import resolve_executor, worker_lock, worker_object
from ..core.options import ContinuumOptions
from ..core.status import Status
from .collocation import Collocation, Mesh, discretise
from .member import Beam
from .newton import choose_compiled
from .solvers import check_accepted, rescue, solve_one, solvers_for, stabilise, unloaded_outcome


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


def solve_chunk(col: Collocation, W: np.ndarray, solver: str, options: ContinuumOptions, tick=None):
    """Solve consecutive loads W (m×3, in continuation order), each from the previous converged one.

    The first load starts from the unloaded solution. With Newton, blocks of loads go through one
    CasADi sweep (:meth:`prbcas.planar.newton.NewtonEngine.sweep`), each load from the secant prediction
    along the two loads solved before it; the sweep's results are accepted up to the first load
    whose residual check fails, which is rescued (:func:`prbcas.planar.solvers.rescue`: Newton
    from the unloaded shape, IPOPT, continuation) before the next block starts from it (without
    prediction). With IPOPT first, each load goes through ``solve_one`` from the previous converged
    load. Every solution is checked for stability *before* it seeds the next load: an unstable one
    (a saddle, beyond buckling) is re-solved by :func:`prbcas.planar.solvers.stabilise`, so the
    sweep never continues along an unstable branch. The mesh-resolution check
    (:func:`prbcas.planar.solvers.check_accepted`) follows.

    Returns
    -------
    Z (m×n, NaN rows on failure), success (m,), status (list of Status), messages (list of str),
    iterations (m,), solver (list)
    """
    sv = solvers_for(col, options)
    z_unl = unloaded_outcome(sv).z
    block = options.newton.block
    m = W.shape[0]
    Z = np.full((m, col.n_unknowns), np.nan)
    success = np.zeros(m, dtype=bool)
    status = [Status.SUCCESS] * m
    messages = [""] * m
    iterations = np.zeros(m, dtype=int)
    used = [""] * m
    gap = np.full(m, np.nan)  # the engine's resolution gaps of the loads it solved (check_accepted)
    guess, guess_w, prev = z_unl, np.zeros(3), None  # prev: the solved (z, w) before guess, if adjacent
    i = 0
    while i < m:
        if solver == "newton":
            hist = None if prev is None else (guess_w, prev[0], prev[1])
            Wb = W[i:i + block]
            Zb, It, R, Cb, Gb = sv.engine.sweep(guess, Wb, hist)
            ok = sv.accepted(Zb, Wb, R)
            j = int(np.argmin(ok)) if not ok.all() else ok.size
            # A saddle must not seed the next loads: the block is accepted up to its first unstable
            # load, which is stabilised (IPOPT) before the sweep goes on from it.
            saddle = False
            if j:
                unstable = col.unstable(Zb[:j], Wb[:j], compression=Cb[:j])
                if unstable.any():
                    j, saddle = int(np.argmax(unstable)), True
            Z[i:i + j], success[i:i + j], iterations[i:i + j] = Zb[:j], True, It[:j]
            gap[i:i + j] = Gb[:j]
            status[i:i + j] = [Status.SUCCESS] * j
            messages[i:i + j] = ["newton"] * j
            used[i:i + j] = ["newton"] * j
            if j:
                prev = (Zb[j - 2], W[i + j - 2]) if j >= 2 else (guess, guess_w)
                guess, guess_w = Zb[j - 1], W[i + j - 1]
            i += j
            if tick is not None and j:
                tick(j)
            if j == ok.size:
                continue
            if saddle:
                out = stabilise(sv, W[i])
                out.iterations += int(It[j])
            else:
                _, why = sv.newton_failure(int(It[j]), float(R[j]))
                out = rescue(sv, W[i], guess, z_unl, "newton", why, int(It[j]))
        else:
            out = solve_one(sv, W[i], guess, z_unl, solver)
        if out.success and col.unstable(out.z[None], W[i][None])[0]:
            out = stabilise(sv, W[i])
        success[i], status[i], iterations[i], used[i] = out.success, out.status, out.iterations, out.solver
        messages[i] = out.message
        if out.success:
            Z[i] = out.z
            guess, guess_w = Z[i], W[i]
        else:
            guess, guess_w = z_unl, np.zeros(3)
        prev = None
        i += 1
        if tick is not None:
            tick(1)
    check_accepted(sv, Z, W, success, status, messages, used, stability=False, gap=gap)
    return Z, success, status, messages, iterations, used


def solve_chunk_task(task: tuple):
    """Solve one chunk in a worker process: ``task = (beam, mesh, W, solver, compiled, options)``.

    Returns what :func:`solve_chunk` returns in the calling process. The worker keeps the beams it
    has seen (:func:`prbcas.core.executors.worker_object`), so the CasADi Functions are built once.
    """
    beam, mesh, W, solver, compiled, options = task
    with worker_lock():
        col = discretise(worker_object(beam), mesh)
        if solver == "newton":
            choose_compiled(solvers_for(col, options).engine, len(W), compiled)
        return solve_chunk(col, np.asarray(W, dtype=float), solver, options)


def run_sweep(col: Collocation, W: np.ndarray, solver: str, options: ContinuumOptions, executor=None,
              progress: bool = False, compiled: bool = False):
    """Solve every load of W (N×3) by chunks of the continuation order, on ``executor``.

    Returns
    -------
    Z (N×n), success (N,), status (list of Status), messages (list), iterations (N,), solver (list),
    all in the order of W.
    """
    N = W.shape[0]
    order = continuation_order(W)
    chunk = options.chunk_size
    pieces = [order[a:a + chunk] for a in range(0, N, chunk)]
    ex, owned = resolve_executor(executor)
    try:
        if ex is None:
            bar = None
            if progress:
                from tqdm import tqdm

                bar = tqdm(total=N, desc="continuum", unit="load", leave=False)
            results = [solve_chunk(col, W[idx], solver, options, None if bar is None else bar.update)
                       for idx in pieces]
            if bar is not None:
                bar.close()
        else:
            results = _run_chunks(ex, col.beam, col.mesh, [W[idx] for idx in pieces], solver, compiled, options)
    finally:
        if owned:
            ex.close()
    Z = np.full((N, col.n_unknowns), np.nan)
    success = np.zeros(N, dtype=bool)
    status = [Status.SUCCESS] * N
    messages = [""] * N
    iterations = np.zeros(N, dtype=int)
    used = [""] * N
    for idx, (Zc, sc, stc, mc, itc, uc) in zip(pieces, results):
        Z[idx], success[idx], iterations[idx] = Zc, sc, itc
        for k, q in enumerate(idx):
            status[q], messages[q], used[q] = stc[k], mc[k], uc[k]
    return Z, success, status, messages, iterations, used


def _run_chunks(executor, beam: Beam, mesh: Mesh, chunks, solver: str, compiled: bool, options):
    """Solve the chunks of wrenches on ``executor``; a list of per-chunk results, in order."""
    try:
        pickle.dumps(beam)
    except Exception as exc:
        raise ValueError(f"the beam cannot be sent to worker processes ({exc}); give EI and curvature as "
                         "numbers, expression strings or module-level functions") from None
    tasks = [(beam, mesh, np.asarray(W), solver, compiled, options) for W in chunks]
    return executor.map(solve_chunk_task, tasks)
