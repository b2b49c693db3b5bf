"""The one fallback ladder of a continuum solve, for either member kind.

A load is solved by the kind's first solver from a guess; if that is not accepted, from the unloaded
state; then by the other solver from the guess; then by the load continuation λ·w, λ: 0 → 1 of
:mod:`prbcas.core.continuation` from the unloaded state. Each rung is judged by the kind's own
acceptance test (a residual check independent of what the solver says), and an accepted load then
passes the kind's own post-checks (:meth:`KindSolvers.post_check`: planar stability, spatial mesh
resolution) before it counts as a success.

The kind supplies only its physics, through the :class:`KindSolvers` protocol: how to run one
solver from one start (an :class:`Attempt`), which continuation policy it follows, and its
post-checks. The policy, the order of the rungs and the messages are here, once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .continuation import Ramp, follow
from .status import Status


class UnloadedShapeError(ValueError):
    """The unloaded shape (w = 0) could not be solved on this mesh: the member turns too much for its
    intervals (the kinds' messages say what to change). A ValueError, since it follows from the
    input (member and mesh), so the command line reports it in one line (exit 2)."""


#: The two continuum solvers every kind has.
SOLVER_CHOICES = ("newton", "ipopt")


@dataclass
class Attempt:
    """One solver run from one start: the unknowns reached, whether the kind's acceptance test
    passed, the Status and message it earned, and the iterations spent."""

    z: np.ndarray
    ok: bool
    status: Status
    message: str
    iterations: int


@dataclass
class Outcome:
    """One load's result: the collocation unknowns, whether accepted, its Status and message, work
    spent, and the solver that produced it (``"newton"``, ``"ipopt"`` or ``"continuation"``)."""

    z: np.ndarray
    success: bool
    status: Status
    message: str
    iterations: int
    solver: str


@dataclass(frozen=True)
class ContinuationPolicy:
    """How a kind walks λ·w: the step rule and which solvers each step tries.

    Attributes
    ----------
    ramp : Ramp
        Step sizes and the secant predictor (:class:`prbcas.core.continuation.Ramp`).
    solvers : tuple of str or None
        The solver tried first at each step and the one tried if it fails; None: the load's own
        first solver, then the other.
    retry_from : {"solution", "prediction"}
        Where the second solver of a step starts: the last solution on the path, or the same
        predicted guess the first solver started from.
    """

    ramp: Ramp = Ramp()
    solvers: tuple | None = None
    retry_from: str = "prediction"


class KindSolvers(Protocol):
    """What a member kind gives the ladder (planar :class:`prbcas.planar.solvers.Solvers`, spatial
    :class:`prbcas.spatial.solvers.RodSolvers`)."""

    continuation: ContinuationPolicy

    def run(self, solver: str, z0: np.ndarray, w: np.ndarray, memo: dict | None = None) -> Attempt:
        """``solver`` from ``z0`` under ``w``, judged by the kind's acceptance test."""

    def post_check(self, out: Outcome, w: np.ndarray) -> Outcome:
        """The kind's checks of an accepted load (stability, resolution): ``out`` or its failure."""


def other_solver(solver: str) -> str:
    """The fallback solver of ``solver``."""
    return "ipopt" if solver == "newton" else "newton"


def check_solver(solver) -> str:
    """``solver`` if it is one of :data:`SOLVER_CHOICES`, else ValueError."""
    if solver not in SOLVER_CHOICES:
        raise ValueError(f"solver must be one of {SOLVER_CHOICES}, got {solver!r}")
    return solver


def unloaded_solution(sv: KindSolvers, n_wrench: int, z0, what: str) -> Outcome:
    """The solution for w = 0 from ``z0`` (Algorithm 2, step 3), solved once per (collocation,
    options) and cached on the collocation; :class:`UnloadedShapeError` if it cannot be solved.
    ``what`` names the member in the message ("shape", "rod")."""

    def build():
        out = solve_load(sv, np.zeros(n_wrench), z0, z0, "newton")
        if not out.success:
            raise UnloadedShapeError(f"the unloaded {what} could not be solved: {out.status.value} ({out.message}); "
                                     "refine the mesh (more intervals) or check the member's curvature (1/mm)")
        return out

    return sv.col.cached(("unloaded", sv.options), build)


def solve_load(sv: KindSolvers, w, guess, z_unloaded, solver: str, *, previous=None, memo=None) -> Outcome:
    """One load through the whole ladder, then the kind's post-checks.

    The rungs: ``solver`` from ``guess``; from ``previous`` (the unpredicted start of a sweep, where
    ``guess`` was a prediction); from the unloaded state; the other solver from ``guess``; load
    continuation from the unloaded state (:func:`continuation`). ``memo`` is the sweep's solver
    memory (a kept factorisation), passed to every rung.
    """
    first = sv.run(solver, guess, w, memo)
    if first.ok:
        out = Outcome(first.z, True, first.status, first.message, first.iterations, solver)
    else:
        out = rescue(sv, w, guess, z_unloaded, solver, first.message, first.iterations, previous=previous,
                     memo=memo)
    return sv.post_check(out, w) if out.success else out


def rescue(sv: KindSolvers, w, guess, z_unloaded, solver: str, why: str, iterations: int, *, previous=None,
           memo=None) -> Outcome:
    """The rungs after ``solver`` failed from ``guess`` (``why``, ``iterations`` spent so far): see
    :func:`solve_load`. Returns the first accepted outcome, before the kind's post-checks."""
    starts = []
    if previous is not None and previous is not guess:
        starts.append((solver, previous))
    if guess is not z_unloaded and previous is not z_unloaded:
        starts.append((solver, z_unloaded))
    starts.append((other_solver(solver), guess))
    reasons = [why]
    for name, z0 in starts:
        a = sv.run(name, z0, w, memo)
        iterations += a.iterations
        if a.ok:
            return Outcome(a.z, True, a.status, a.message, iterations, name)
        reasons.append(a.message)
    return continuation(sv, w, z_unloaded, solver, iterations, "; ".join(reasons))


def continuation(sv: KindSolvers, w, z0, solver: str, iterations: int, why: str) -> Outcome:
    """Ramp λ·w from the unloaded state ``z0`` by the kind's :class:`ContinuationPolicy`."""
    policy = sv.continuation
    first, second = policy.solvers or (solver, other_solver(solver))

    def step(guess, z, w_lam):
        a = sv.run(first, guess, w_lam)
        zt, ok, it = a.z, a.ok, a.iterations
        if not ok:
            b = sv.run(second, z if policy.retry_from == "solution" else guess, w_lam)
            zt, ok, it = b.z, b.ok, it + b.iterations
        return zt, ok, it

    path = follow(step, np.asarray(w, dtype=float), z0, policy.ramp)
    iterations += path.iterations
    if not path.reached:
        return Outcome(z0 * np.nan, False, Status.CONTINUATION_STALLED,
                       f"continuation stalled at lambda={path.lam:.4g} after {path.steps} steps ({why})",
                       iterations, "continuation")
    return Outcome(path.z, True, Status.SUCCESS_BY_CONTINUATION, f"continuation in {path.steps} steps",
                   iterations, "continuation")
