"""The spatial rod's entry points: one tip wrench (:func:`solve_rod`) or a load set (:func:`solve_rods`).

Both solve the Kirchhoff rod's collocation equations G(z; w) = 0 (:mod:`prbcas.spatial.collocation`:
p′ = d3, q′ = ½ q ⊗ (0, u), m = R K (u − u0) = M + (p(S) − p) × F) with the spatial physics of
:mod:`prbcas.spatial.solvers` down the core's one fallback ladder
(:func:`prbcas.core.fallback.solve_load`), with the options of a :class:`prbcas.spatial.RodOptions`.

A load set goes through the core's sweep driver (:func:`prbcas.core.sweep.run_sweep`): swept in
:func:`continuation_order`, cut into chunks that each start from the unloaded solution (so the
result does not depend on the executor the chunks run on); within a chunk each
load starts from the **secant prediction** along the two loads solved before it,
z1 + γ (z1 − z2) with γ the projection of the wrench step w − w1 on the previous step w1 − w2
(forces scaled by S to moment units, γ clipped to [0, 2]), as the planar engine of
:mod:`prbcas.planar.newton` does; if Newton fails from the prediction it is tried from the
previous solution itself before the rest of the ladder.
"""

from __future__ import annotations

import time

import numpy as np

from ..core.checks import check_chunk_size, check_guess, check_options
from ..core.executors import worker_lock, worker_object
from ..core.fallback import check_solver, solve_load
from ..core.member_loads import SPATIAL, one_load
from ..core.mesh import Mesh
from ..core.options import RodOptions
from ..core.status import Status
from ..core.sweep import ChunkResult, SweepPlan, run_sweep
from .collocation import RodCollocation, discretise_rod
from .collocation_loads import discretise_loaded_rod
from .loads import SpatialLoadSet
from .member import Rod
from .solution import RodBatchSolution, RodSolution
from .solvers import check_wrench, solvers_for, unloaded_outcome


def _check_options(options) -> RodOptions:
    return check_options(options, RodOptions, "prbcas.spatial.RodOptions")


def _check_rod(rod) -> Rod:
    if not isinstance(rod, Rod):
        raise ValueError(f"rod must be a prbcas.spatial.Rod, got {type(rod).__name__}")
    return rod


def solve_rod(rod: Rod, wrench, mesh: Mesh | None = None, solver: str = "ipopt", guess=None,
              options: RodOptions | None = None, *, point_loads=None, distributed=None,
              obstacles=None) -> RodSolution:
    """Solve the spatial rod under one dead tip wrench, and loads along it.

    Parameters
    ----------
    rod : Rod
    wrench : array_like (6,)
        [fx, fy, fz, mx, my, mz] (N, N·mm), fixed in the base frame.
    mesh : Mesh, optional
        Collocation mesh (default ``Mesh()``: 16 intervals of degree 5).
    solver : {"ipopt", "newton"}
        First solver, from ``guess`` (default the unloaded shape); then from the unloaded shape, the
        other solver, then load continuation from the unloaded shape.
    guess : array_like, optional
        Collocation unknowns to start from (e.g. ``other_solution.z`` on the same mesh).
    options : RodOptions, optional
        Tolerances and solver settings (default ``RodOptions()``).
    point_loads : sequence of (s, fx, fy, fz, mx, my, mz), optional
        Dead point wrenches (N, N·mm, base frame) at arcs 0 < s <= S (mm); repeated arcs add up.
    distributed : (qx, qy, qz), optional
        A dead distributed force (N/mm, base frame): each component a number or a profile of s (a
        callable or an expression string, as EI and κ0), finite on [0, S]. With loads along the rod
        the equations are those of :mod:`prbcas.spatial.collocation_loads` (a mesh knot at every load
        arc); without them, today's tip-wrench equations, unchanged.
    obstacles : sequence of prbcas.obstacles Point/Wall/Cylinder (3-vectors), optional
        Rigid frictionless obstacles (:mod:`prbcas.spatial.contact`): the result is then a
        :class:`prbcas.spatial.contact.RodContactSolution` with ``contacts`` (each ``.s``, ``.force`` on the
        rod (N, base frame), ``.point`` (mm), ``.kind``); ``guess`` is then a previous solution of the same
        rod (its contacts start the active set). Without them, the solve is unchanged.

    Returns
    -------
    RodSolution
        ``status`` a :class:`prbcas.core.status.Status`, the detail in ``message``; the loads along the rod
        in ``point_loads`` and ``distributed`` (``parameters`` their vector).
    """
    if obstacles is not None:
        return _solve_contact(rod, wrench, mesh, solver, guess, options, point_loads, distributed, obstacles)
    _check_rod(rod)
    w = check_wrench(wrench)
    check_solver(solver)
    options = _check_options(options)
    if point_loads is not None or distributed is not None:
        layout, p = one_load(rod.length, SPATIAL, w, point_loads, distributed)
        if not layout.is_tip_only:
            return _solve_loaded(rod, w, layout, p, mesh, solver, guess, options)
    col = discretise_rod(rod, mesh)
    sv = solvers_for(col, options)
    z_unl = unloaded_outcome(sv).z
    z0 = check_guess(guess, z_unl)
    out = solve_load(sv, w, z0, z_unl, solver)  # the ladder, then the resolution post-check
    return RodSolution(col, w, out.z, out.success, out.status, out.iterations, out.solver, out.message)


def _solve_contact(rod, wrench, mesh, solver, guess, options, point_loads, distributed, obstacles):
    """:func:`solve_rod` against ``obstacles`` (:func:`prbcas.spatial.contact.solve_rod_contact`)."""
    from ..obstacles import check_obstacles
    from .contact import check_clear, solve_rod_contact

    obstacles = check_obstacles(obstacles, dim=3)
    check_clear(_check_rod(rod), obstacles, mesh, _check_options(options))
    if guess is not None and not isinstance(guess, RodSolution):
        raise ValueError("with obstacles, guess must be a prbcas.spatial.RodSolution of the same rod (a previous "
                         f"solution), got {type(guess).__name__}")
    base = solve_rod(rod, wrench, mesh, solver, None, options, point_loads=point_loads, distributed=distributed)
    return solve_rod_contact(rod, base.wrench, obstacles, mesh, options, point_loads, distributed, guess=guess,
                             base=base)


def _solve_loaded(rod: Rod, w, layout, p, mesh, solver, guess, options) -> RodSolution:
    """:func:`solve_rod` with loads along the rod (parameter vector ``p`` of ``layout``)."""
    col = discretise_loaded_rod(rod, mesh, layout)
    sv = solvers_for(col, options)
    z_unl = unloaded_outcome(sv).z
    z0 = check_guess(guess, z_unl)
    out = solve_load(sv, p, z0, z_unl, solver)
    return RodSolution(col, w, out.z, out.success, out.status, out.iterations, out.solver, out.message, p)


def continuation_order(wrenches: np.ndarray) -> np.ndarray:
    """Greedy nearest-neighbour path through the loads, starting from the smallest (O(N²) time).

    Components are normalised by their largest magnitude, so forces and moments weigh alike. Not
    :func:`prbcas.planar.sweep.continuation_order`: that one sweeps three columns (fx, fy, m) binned into
    a serpentine over a grid, while a spatial set has six and is typically scattered over a sphere
    of force directions, where a grid serpentine makes long jumps; the greedy path visits near
    neighbours on any set.
    """
    W = np.asarray(wrenches, dtype=float)
    N = W.shape[0]
    scale = np.abs(W).max(axis=0)
    Wn = W / np.where(scale > 0, scale, 1.0)
    left = np.ones(N, dtype=bool)
    order = np.empty(N, dtype=int)
    current = int(np.argmin(np.linalg.norm(Wn, axis=1)))
    for i in range(N):
        order[i] = current
        left[current] = False
        if i + 1 < N:
            d = np.linalg.norm(Wn - Wn[current], axis=1)
            d[~left] = np.inf
            current = int(np.argmin(d))
    return order


def secant_factor(w, w1, w2, S: float, scale=None) -> float:
    """γ of the secant predictor z1 + γ(z1 − z2) from loads w2 → w1 to w (module notes); ``scale`` turns
    the load's components into moment units (default: forces × S for a tip wrench)."""
    scale = np.array([S, S, S, 1.0, 1.0, 1.0]) if scale is None else scale
    d1, d0 = (w - w1) * scale, (w1 - w2) * scale
    den = float(d0 @ d0)
    return min(max(float(d1 @ d0) / den, 0.0), 2.0) if den > 0 else 0.0


def parameter_scale(layout) -> np.ndarray:
    """Moment units of a load's parameters: forces × S, moments × 1, distributed coefficients × S²."""
    S = layout.length
    scale = np.ones(layout.n_params)
    for j in range(1 + layout.arcs.size):
        scale[6 * j:6 * j + 3] = S
    scale[6 * (1 + layout.arcs.size):] = S * S
    return scale


def solve_chunk(col: RodCollocation, W: np.ndarray, solver: str, options: RodOptions, tick=None) -> ChunkResult:
    """Consecutive loads W (m×6, in continuation order), each from the (predicted) previous solution.

    The first load starts from the unloaded solution, and so does the load after a failure. Each load
    goes down the core's ladder (:func:`prbcas.core.fallback.solve_load`) from the secant prediction,
    with the unpredicted previous solution as its second start.
    """
    sv = solvers_for(col, options)
    z_unl = unloaded_outcome(sv).z
    S = col.rod.length
    m = W.shape[0]
    res = ChunkResult.empty(m, col.n_unknowns)
    memo: dict = {}  # Newton's kept factorisation, per chunk, so results do not depend on the executor
    width = W.shape[1]
    scale = None if width == 6 else parameter_scale(col.layout)
    z1, w1, prev = z_unl, np.zeros(width), None  # prev: the (z, w) solved just before (z1, w1), if adjacent
    for i in range(m):
        gamma = secant_factor(W[i], w1, prev[1], S, scale) if options.newton.predict and prev is not None else 0.0
        guess = z1 + gamma * (z1 - prev[0]) if gamma > 0 else z1
        out = solve_load(sv, W[i], guess, z_unl, solver, previous=z1 if gamma > 0 else None, memo=memo)
        res.put(i, out)
        if out.success:
            prev, z1, w1 = (z1, w1), res.Z[i], W[i]
        else:
            prev, z1, w1 = None, z_unl, np.zeros(width)
        if tick is not None:
            tick(1)
    return res


def solve_chunk_task(task: tuple) -> ChunkResult:
    """Worker entry point: ``task = (rod, mesh, W, solver, options)``; the rod's Functions are built
    once per process (:func:`prbcas.core.executors.worker_object`)."""
    rod, mesh, W, solver, options, *layout = task
    with worker_lock():
        col = discretise_loaded_rod(worker_object(rod), mesh, layout[0]) if layout else \
            discretise_rod(worker_object(rod), mesh)
        return solve_chunk(col, np.asarray(W, dtype=float), solver, options)


def sweep_plan(col: RodCollocation, solver: str, options: RodOptions, chunk_size: int) -> SweepPlan:
    """The spatial kind's :class:`prbcas.core.sweep.SweepPlan` for ``col``."""
    return SweepPlan(member=col.rod, member_name="rod", n_unknowns=col.n_unknowns, order=continuation_order,
                     chunk_size=chunk_size, local=lambda W, tick: solve_chunk(col, W, solver, options, tick),
                     task=solve_chunk_task, task_args=lambda W: (col.rod, col.mesh, np.asarray(W), solver, options,
                                                                 *([col.layout] if hasattr(col, "layout") else [])))


def solve_rods(rod: Rod, loads, mesh: Mesh | None = None, solver: str = "newton", executor=None,
               chunk_size: int | None = None, options: RodOptions | None = None,
               progress: bool = False, *, obstacles=None) -> RodBatchSolution:
    """Solve the spatial rod for every wrench of a load set, warm-started along a continuation path.

    Loads are visited in :func:`continuation_order` and cut into chunks of ``chunk_size``; within a
    chunk each load starts from the secant prediction along the previous two converged solutions
    (module notes; the first from the unloaded one), by ``solver`` (Newton by default), with the
    same fallbacks as :func:`solve_rod`. Chunks are independent, so they run on any executor with
    the same results. Failed loads are marked, with their Status, never dropped.

    Parameters
    ----------
    rod : Rod
    loads : SpatialLoadSet or array_like (N, 6)
        Tip wrenches, and loads along the rod (``SpatialLoadSet(..., point_loads=..., distributed=...)``),
        solved on the equations of :mod:`prbcas.spatial.collocation_loads`.
    mesh : Mesh, optional
    solver : {"newton", "ipopt"}
    executor : None, "serial", "processes", "dask" or an executor, optional
        Where the chunks run (:func:`prbcas.core.executors.resolve_executor`); threads are refused.
    chunk_size : int, optional
        Loads per chunk (default ``options.chunk_size``).
    options : RodOptions, optional
        Tolerances, solver settings and the predictor switch (default ``RodOptions()``).
    progress : bool
        Show a progress bar (tqdm) on stderr (serial executor only), as :func:`prbcas.solve_beams`.

    obstacles : sequence of spatial obstacles, optional
        With obstacles each load is solved by :func:`solve_rod` in the order given, from the previous
        solution (one branch along a load path; ``executor`` and ``chunk_size`` unused; tip wrenches only):
        a :class:`prbcas.spatial.contact_batch.RodContactBatch`. Without them, the sweep is unchanged.

    Returns
    -------
    RodBatchSolution
    """
    if obstacles is not None:
        from .contact_batch import solve_rods_contact

        return solve_rods_contact(rod, loads, mesh, solver, options, obstacles)
    _check_rod(rod)
    loads = loads if isinstance(loads, SpatialLoadSet) else SpatialLoadSet(loads)
    check_solver(solver)
    options = _check_options(options)
    chunk_size = options.chunk_size if chunk_size is None else check_chunk_size(chunk_size)
    if loads.along.is_empty:
        col, W = discretise_rod(rod, mesh), loads.wrenches
    else:
        layout = loads.along.layout(rod.length)
        col, W = discretise_loaded_rod(rod, mesh, layout), loads.along.parameters(loads.wrenches)
    sv = solvers_for(col, options)
    if W.shape[0] >= options.newton.compile_from_loads:  # built here, before chunks go to workers
        sv.use_compiled()
    z_unl = unloaded_outcome(sv).z
    t0 = time.perf_counter()
    res = run_sweep(sweep_plan(col, solver, options, chunk_size), W, executor, progress)
    unloaded = RodSolution(col, np.zeros(6), z_unl, True, Status.SUCCESS, 0, "newton", "unloaded shape",
                           None if loads.along.is_empty else np.zeros(W.shape[1]))
    return RodBatchSolution(col, loads, res.Z, res.success, res.status, res.iterations, res.solver, unloaded,
                            time.perf_counter() - t0, res.messages)
