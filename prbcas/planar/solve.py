"""The planar continuum model's entry points: :func:`solve_beam` (one wrench), :func:`solve_beams` (a set).

Both solve the elastica of Eq. (3)/(9) as transcribed by :mod:`prbcas.planar.collocation` with the
planar physics of :mod:`prbcas.planar.solvers` down the core's one fallback ladder
(:func:`prbcas.core.fallback.solve_load`: Newton first, IPOPT, continuation); :func:`solve_beams`
sweeps the load set with the core's sweep driver (:func:`prbcas.core.sweep.run_sweep`) and the
planar chunk solver of :mod:`prbcas.planar.sweep`. The results are the containers of
:mod:`prbcas.planar.solution`.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from ..core.checks import check_chunk_size, check_guess, check_options
from ..core.fallback import check_solver, solve_load
from ..core.member_loads import PLANAR, one_load, parse_point_loads
from ..core.options import ContinuumOptions
from ..core.sweep import run_sweep
from .collocation import Mesh, discretise
from .collocation_loads import discretise_loaded
from .loads import LoadSet
from .member import Beam
from .newton import choose_compiled
from .solution import BatchSolution, BeamSolution
from .solvers import check_accepted, check_wrench, solvers_for, unloaded_outcome
from .sweep import continuation_order, sweep_plan

__all__ = ["solve_beam", "solve_beams", "solution_for", "BeamSolution", "BatchSolution", "continuation_order"]


def solve_beam(beam: Beam, wrench, mesh: Mesh | None = None, solver: str = "newton", guess=None,
               options: ContinuumOptions | None = None, *, point_loads=None, distributed=None) -> BeamSolution:
    """Solve the continuum model of Eq. (3) for one tip wrench, and loads along the member if given.

    Parameters
    ----------
    beam : Beam
    wrench : array_like (3,)
        [fx, fy, m] (N, N, N·mm) at the tip.
    mesh : Mesh, optional
        Collocation mesh (default ``Mesh()``).
    solver : {"newton", "ipopt"}
        The first solver tried; the other is the fallback, then load continuation.
    guess : array_like, optional
        Initial nodal θ values (default: the unloaded shape).
    options : ContinuumOptions, optional
        Solver tolerances and budgets (default ``ContinuumOptions()``).

    point_loads : sequence of (s, fx, fy, m), optional
        Dead point wrenches at arcs 0 < s <= S (mm; N, N, N·mm, base frame): see :mod:`prbcas.planar.collocation_loads`.
    distributed : (qx, qy), optional
        A distributed dead force (N/mm), each component a number or a profile of s (as EI and κ0).

    Returns
    -------
    BeamSolution
        With :attr:`~BeamSolution.point_loads`, :attr:`~BeamSolution.distributed` and the load's parameter vector.
    """
    w = check_wrench(wrench)
    check_solver(solver)
    options = _check_options(options)
    if point_loads is None and distributed is None:
        col, p = discretise(beam, mesh), w  # tip loads only: the tip-load transcription, bit for bit
    else:
        layout, p = one_load(beam.length, PLANAR, w, point_loads, distributed)
        col = discretise_loaded(beam, mesh, layout)
        p = w if col.layout is None else p
    sv = solvers_for(col, options)
    z_unl = col.z_unloaded
    z0 = check_guess(guess, z_unl)
    out = solve_load(sv, p, z0, z_unl, solver)  # the ladder, then the stability post-check
    Z, ok, status, used = out.z[None, :].copy(), np.array([out.success]), [out.status], [out.solver]
    messages = [out.message]
    check_accepted(sv, Z, p[None, :], ok, status, messages, used, stability=False)  # mesh resolution
    return BeamSolution(col, w, Z[0], bool(ok[0]), status[0], out.iterations, used[0], messages[0],
                        parameters=None if col.layout is None else p)


def solve_beams(beam: Beam, loads, mesh: Mesh | None = None, solver: str = "newton", progress: bool = False,
                executor=None, chunk_size: int | None = None, compiled: bool | None = None,
                options: ContinuumOptions | None = None, *, point_loads=None,
                distributed=None) -> BatchSolution:
    """Solve the continuum model for every wrench of a LoadSet.

    Loads are visited in :func:`prbcas.planar.sweep.continuation_order` and cut into chunks of ``chunk_size``
    consecutive loads. Within a chunk each load starts from the solution of the previous converged
    load, the first from the unloaded solution; chunks are independent, so they can run on any
    executor and the results do not depend on which one (nor on the number of workers). Failed
    loads are marked (``success`` False, status kept) and never stop the batch.

    Parameters
    ----------
    beam : Beam
    loads : LoadSet or array_like (N, 3)
    mesh : Mesh, optional
    solver : {"newton", "ipopt"}
        The first solver tried per load. Newton runs as the batch engine of :mod:`prbcas.planar.newton`.
    progress : bool
        Show a progress bar (tqdm) on stderr (serial executor only).
    executor : None, "serial", "processes", "dask", or an executor, optional
        Where the chunks run (:func:`prbcas.core.executors.resolve_executor`): in this process (default),
        in local worker processes, on a Dask cluster, or on a given
        :class:`concurrent.futures.ProcessPoolExecutor`, :class:`prbcas.ProcessExecutor`,
        :class:`prbcas.DaskExecutor` or ``distributed.Client``. Threads are refused.
    chunk_size : int, optional
        Loads per chunk (default ``options.chunk_size``, 1024); overrides the options.
    compiled : bool, optional
        Run the Newton engine as compiled C (True), in CasADi's virtual machine (False), or decide
        (None: see :func:`prbcas.planar.newton.choose_compiled`). The results agree to round-off.
    options : ContinuumOptions, optional
        Solver tolerances, budgets and chunking (default ``ContinuumOptions()``).
    point_loads, distributed : optional
        Loads along the member for every load of the set, as :class:`prbcas.LoadSet` takes them (a
        mapping arc → wrenches, or a sequence of ``(s, fx, fy, m)`` applied to all loads; ``(qx, qy)``
        or an (N, 2) array), when ``loads`` holds none itself. The loads of a :class:`prbcas.LoadSet`
        with loads along the member are solved on the collocation of their layout
        (:mod:`prbcas.planar.collocation_loads`), each load being its parameter vector.

    Returns
    -------
    BatchSolution
    """
    loads = _load_set(loads, point_loads, distributed)
    check_solver(solver)
    options = _check_options(options)
    if chunk_size is not None:
        options = replace(options, chunk_size=check_chunk_size(chunk_size))
    if compiled not in (None, True, False):
        raise ValueError(f"compiled must be True, False or None (auto), got {compiled!r}")
    t0 = time.perf_counter()
    if loads.along.is_empty:
        col, W = discretise(beam, mesh), loads.wrenches
    else:  # loads along the member: the collocation of their layout, one parameter row per load
        col = discretise_loaded(beam, mesh, loads.along.layout(beam.length))
        W = loads.along.parameters(loads.wrenches) if col.layout is not None else loads.wrenches
    sv = solvers_for(col, options)
    if solver == "newton":
        choose_compiled(sv.engine, len(loads), compiled)
    use_compiled = sv.engine.compiled_path is not None
    u = unloaded_outcome(sv)
    unloaded = BeamSolution(col, np.zeros(3), u.z, True, u.status, u.iterations, u.solver, u.message)
    res = run_sweep(sweep_plan(col, solver, options, use_compiled), W, executor, progress)
    if col.layout is not None:
        unloaded.parameters = np.zeros(col.n_params)
    return BatchSolution(col, loads, res.Z, res.success, res.status, res.iterations, res.solver, unloaded,
                         time.perf_counter() - t0, res.messages)


def solution_for(beam: Beam, loads=None, solution: BatchSolution | None = None,
                 mesh: Mesh | None = None) -> BatchSolution:
    """``solution`` if given (checked to belong to ``beam`` and ``loads``), else ``solve_beams(beam, loads)``.

    The common entry of everything that consumes continuum solutions (fits, metrics): they accept a
    precomputed :class:`BatchSolution` or loads to solve.
    """
    if solution is not None:
        if not isinstance(solution, BatchSolution):
            raise ValueError("solution must be a BatchSolution from prbcas.solve_beams")
        if solution.beam is not beam:
            raise ValueError("solution was computed for another beam")
        if loads is not None and (len(loads) != len(solution.loads)
                                  or not np.array_equal(np.asarray(loads), solution.loads.wrenches)):
            raise ValueError("solution was computed for other loads")
        if isinstance(loads, LoadSet) and not _same_along(loads, solution):
            raise ValueError("solution was computed for other loads along the member")
        return solution
    if loads is None:
        raise ValueError("give loads (a LoadSet) or a precomputed solution")
    if not isinstance(loads, LoadSet):
        loads = LoadSet(loads)
    return solve_beams(beam, loads, mesh=mesh)


def _same_along(loads: LoadSet, solution: BatchSolution) -> bool:
    """Whether ``loads`` has the loads along the member that ``solution`` was solved for."""
    other = solution.loads.along
    mine = loads.along
    if mine.is_empty or other.is_empty:
        return mine.is_empty and other.is_empty
    return (np.array_equal(mine.arcs, other.arcs) and (mine.shapes is None) == (other.shapes is None)
            and (mine.shapes is None or all(a is b or a == b for a, b in zip(mine.shapes, other.shapes)))
            and np.array_equal(mine.parameters(loads.wrenches), other.parameters(solution.loads.wrenches)))


def _load_set(loads, point_loads, distributed) -> LoadSet:
    """``loads`` as a :class:`LoadSet`, with the keywords' loads along the member if given."""
    if point_loads is None and distributed is None:
        return loads if isinstance(loads, LoadSet) else LoadSet(loads)
    if isinstance(loads, LoadSet) and not loads.along.is_empty:
        raise ValueError("the load set holds loads along the member already: give point_loads/distributed "
                         "in the LoadSet or as keywords, not both")
    if point_loads is not None and not isinstance(point_loads, Mapping):
        arcs, values = parse_point_loads(point_loads, PLANAR, np.inf)  # one set of (s, fx, fy, m) for all loads
        point_loads = {float(a): v for a, v in zip(arcs, values)}
    return LoadSet(loads.wrenches if isinstance(loads, LoadSet) else loads, point_loads=point_loads,
                   distributed=distributed)


def _check_options(options) -> ContinuumOptions:
    return check_options(options, ContinuumOptions, "prbcas.ContinuumOptions")
