"""The one sweep driver: a load set in continuation order, cut into chunks, run on an executor,
scattered back into the order of the loads.

Each member kind gives a :class:`SweepPlan`: its continuation order of the loads, how one chunk is
solved in this process (its warm-started chunk solver, which calls the core's fallback ladder of
:mod:`prbcas.core.fallback`), and the module-level task a worker process runs for a chunk. Chunks
start from the unloaded solution, so a chunk's result does not depend on where it runs: serially,
on local processes or on a Dask cluster (:mod:`prbcas.core.executors`), with identical results.
"""

from __future__ import annotations

import pickle
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .executors import resolve_executor
from .fallback import Outcome
from .status import Status


@dataclass
class ChunkResult:
    """The solutions of consecutive loads (a chunk, or a whole sweep), one row per load.

    Attributes
    ----------
    Z : ndarray (m, n_unknowns)
        Collocation unknowns (NaN rows where ``success`` is False).
    success : ndarray of bool (m,)
    status : list of Status (m,)
    messages : list of str (m,)
    iterations : ndarray of int (m,)
    solver : list of str (m,)
        The solver that produced each row (``"newton"``, ``"ipopt"``, ``"continuation"``).
    """

    Z: np.ndarray
    success: np.ndarray
    status: list
    messages: list
    iterations: np.ndarray
    solver: list

    @classmethod
    def empty(cls, m: int, n_unknowns: int) -> ChunkResult:
        """m rows, all failed and NaN until set."""
        return cls(np.full((m, n_unknowns), np.nan), np.zeros(m, dtype=bool), [Status.SUCCESS] * m, [""] * m,
                   np.zeros(m, dtype=int), [""] * m)

    def __len__(self) -> int:
        return self.Z.shape[0]

    def put(self, i: int, out: Outcome) -> None:
        """Row ``i`` from one load's :class:`Outcome` (its z only where it succeeded)."""
        self.success[i], self.status[i], self.messages[i] = out.success, out.status, out.message
        self.iterations[i], self.solver[i] = out.iterations, out.solver
        if out.success:
            self.Z[i] = out.z

    def scatter(self, index: np.ndarray, part: ChunkResult) -> None:
        """Rows ``index`` from ``part`` (a chunk's result, in the chunk's order)."""
        self.Z[index], self.success[index], self.iterations[index] = part.Z, part.success, part.iterations
        for k, q in enumerate(index):
            self.status[q], self.messages[q], self.solver[q] = part.status[k], part.messages[k], part.solver[k]


@dataclass
class SweepPlan:
    """What a member kind gives the sweep driver.

    Attributes
    ----------
    member
        The member, sent to worker processes (it must pickle).
    member_name : str
        ``"beam"`` or ``"rod"``, for the message when it does not pickle.
    n_unknowns : int
        Collocation unknowns per load.
    order : callable
        ``order(W)``: a permutation of the loads in which consecutive loads are near neighbours.
    chunk_size : int
        Loads per chunk.
    local : callable
        ``local(W_chunk, tick)`` → :class:`ChunkResult`: solve a chunk in this process; ``tick(k)``
        (or None) reports k loads done.
    task : callable
        A module-level function ``task(args)`` → :class:`ChunkResult` that a worker runs.
    task_args : callable
        ``task_args(W_chunk)`` → the picklable argument of ``task`` for one chunk.
    """

    member: object
    member_name: str
    n_unknowns: int
    order: Callable
    chunk_size: int
    local: Callable
    task: Callable
    task_args: Callable


def run_sweep(plan: SweepPlan, W: np.ndarray, executor=None, progress: bool = False) -> ChunkResult:
    """Solve every load of W (N rows) by chunks of the plan's continuation order, on ``executor``.

    Returns
    -------
    ChunkResult
        In the order of W.
    """
    N = W.shape[0]
    order = plan.order(W)
    pieces = [order[a:a + plan.chunk_size] for a in range(0, N, plan.chunk_size)]
    ex, owned = resolve_executor(executor)
    try:
        if ex is None:
            results = _run_here(plan, W, pieces, progress)
        else:
            try:
                pickle.dumps(plan.member)
            except Exception as exc:
                raise ValueError(f"the {plan.member_name} cannot be sent to worker processes ({exc}); give its "
                                 "profiles as numbers, expression strings or module-level functions") from None
            results = ex.map(plan.task, [plan.task_args(W[idx]) for idx in pieces])
    finally:
        if owned:
            ex.close()
    out = ChunkResult.empty(N, plan.n_unknowns)
    for idx, part in zip(pieces, results):
        out.scatter(idx, part)
    return out


def _run_here(plan: SweepPlan, W, pieces, progress: bool) -> list:
    """The chunks solved in this process, with a progress bar (tqdm, stderr) if asked."""
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=W.shape[0], desc="continuum", unit="load", leave=False)
    try:
        return [plan.local(W[idx], None if bar is None else bar.update) for idx in pieces]
    finally:
        if bar is not None:
            bar.close()
