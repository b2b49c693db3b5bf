"""One vocabulary for the outcome of every solve in prbcas: the :class:`Status` enum.

A continuum solve (:mod:`prbcas.planar`), a chain equilibrium (:mod:`prbcas.planar.chain`) and a fit
(:mod:`prbcas.planar.fit`) all report a :class:`Status` member. Its string value is what JSON files and the
command line show; code and tests compare members (``sol.status is Status.SUCCESS``), never
substrings. The human-readable detail (a residual, the step where continuation stalled) travels
separately, as a ``message``.
"""

from __future__ import annotations

from enum import StrEnum


class Status(StrEnum):
    """Outcome of a solve. ``status.ok`` is True for the three kinds of success.

    Members
    -------
    SUCCESS
        Converged from the first guess: residual check passed (and, where checked, stable).
    SUCCESS_BY_CONTINUATION
        Converged by load continuation from the unloaded state.
    SUCCESS_STABILISED
        A solver had reached an unstable equilibrium; the stable one was found instead (planar: by IPOPT,
        a minimiser, from the unloaded shape; spatial: by continuation along a symmetry-breaking
        perturbation that is then removed).
    ACCEPTABLE
        IPOPT stopped at its *acceptable* tolerance, not its own: usable, but not converged.
    MAX_ITERATIONS
        The iteration budget ran out.
    RESIDUAL_TOO_LARGE
        The solver stopped, but the independent residual check failed.
    CONTINUATION_STALLED
        Load continuation could not reach the full load.
    MESH_TOO_COARSE
        Converged, but the collocation mesh does not resolve the deformation.
    UNSTABLE
        Only an unstable equilibrium (a saddle) was found.
    INFEASIBLE
        IPOPT detected an infeasible problem or its restoration failed.
    SOLVER_ERROR
        Any other solver failure (invalid numbers, step computation, user interrupt...).
    """

    SUCCESS = "success"
    SUCCESS_BY_CONTINUATION = "success_by_continuation"
    SUCCESS_STABILISED = "success_stabilised"
    ACCEPTABLE = "acceptable"
    MAX_ITERATIONS = "max_iterations"
    RESIDUAL_TOO_LARGE = "residual_too_large"
    CONTINUATION_STALLED = "continuation_stalled"
    MESH_TOO_COARSE = "mesh_too_coarse"
    UNSTABLE = "unstable"
    INFEASIBLE = "infeasible"
    SOLVER_ERROR = "solver_error"

    @property
    def ok(self) -> bool:
        """True for SUCCESS, SUCCESS_BY_CONTINUATION and SUCCESS_STABILISED."""
        return self in _OK

    @classmethod
    def from_ipopt(cls, return_status: str) -> Status:
        """The member for an IPOPT ``return_status`` (``solver.stats()["return_status"]``)."""
        return _IPOPT.get(str(return_status), cls.SOLVER_ERROR)


_OK = frozenset({Status.SUCCESS, Status.SUCCESS_BY_CONTINUATION, Status.SUCCESS_STABILISED})

_IPOPT = {
    "Solve_Succeeded": Status.SUCCESS,
    "Solved_To_Acceptable_Level": Status.ACCEPTABLE,
    "Maximum_Iterations_Exceeded": Status.MAX_ITERATIONS,
    "Maximum_CpuTime_Exceeded": Status.MAX_ITERATIONS,
    "Maximum_WallTime_Exceeded": Status.MAX_ITERATIONS,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
    "Restoration_Failed": Status.INFEASIBLE,
    "Search_Direction_Becomes_Too_Small": Status.RESIDUAL_TOO_LARGE,
    "Feasible_Point_Found": Status.ACCEPTABLE,
}
