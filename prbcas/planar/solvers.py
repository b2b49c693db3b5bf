"""Solving the discretised planar elastica for one load: Newton, IPOPT, acceptance, stability.

Two solvers share the discrete equations of :mod:`prbcas.planar.collocation` (Eq. 3/9 by direct
collocation, energy form):

* **Newton** on ∇Π_h(z; w) = 0, the batch engine of :mod:`prbcas.planar.newton`: the fast path;
* **IPOPT** (``casadi.nlpsol``) minimising Π_h(z; w): the canonical solver and the fallback. Being a
  minimiser with inertia correction it prefers stable equilibria.

The order in which they are tried (the fallback ladder, then load continuation) is the core's one
ladder, :mod:`prbcas.core.fallback`; this module gives it the planar physics (:class:`Solvers`).
Every solution is accepted by one test (:meth:`Solvers.accepted`: finite, and ‖∇Π_h‖∞ relative to
the problem's one residual scale :meth:`~prbcas.planar.collocation.Collocation.residual_scale` within
``residual_tol``), whatever the solver said, and then checked a posteriori: the equilibrium must be
stable (:meth:`Solvers.post_check`) and the mesh must resolve it (:func:`check_accepted`). Outcomes
are :class:`prbcas.Status` members.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..core.checks import check_wrench as _check_wrench
from ..core.fallback import (
    SOLVER_CHOICES,
    Attempt,
    ContinuationPolicy,
    Outcome,
    check_solver,
    unloaded_solution,
)
from ..core.options import ContinuumOptions
from ..core.status import Status
from .collocation import Collocation
from .newton import NewtonEngine

__all__ = ["Solvers", "solvers_for", "Outcome", "SOLVER_CHOICES", "check_solver", "check_wrench",
           "unloaded_outcome", "check_accepted", "stabilise", "PLANAR_CONTINUATION"]

#: Planar load continuation: the default :class:`prbcas.core.continuation.Ramp`, Newton at each
#: step and IPOPT from the last solution on the path where Newton fails.
PLANAR_CONTINUATION = ContinuationPolicy(solvers=("newton", "ipopt"), retry_from="solution")


class Solvers:
    """Newton and IPOPT Functions of one collocation and one set of options, built once: the planar
    physics of the core's fallback ladder (:class:`prbcas.core.fallback.KindSolvers`).

    Obtain it with :func:`solvers_for`, which caches it on the collocation under its options.
    """

    continuation = PLANAR_CONTINUATION

    def __init__(self, col: Collocation, options: ContinuumOptions):
        self.col, self.options = col, options
        self.engine = NewtonEngine(col, options.newton)
        self._ipopt = None

    @property
    def ipopt(self) -> ca.Function:
        """IPOPT minimising Π_h(z; w) (``casadi.nlpsol``), built on first use (most sweeps never need it)."""
        if self._ipopt is None:
            self._ipopt = ca.nlpsol("elastica_ipopt", "ipopt", {"x": self.col.z_sym, "p": self.col.w_sym,
                                                                 "f": self.col.energy_expr},
                                    self.options.ipopt.nlpsol_options())
        return self._ipopt

    def accepted(self, Z: np.ndarray, W: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """The one acceptance test: finite, and relative residual <= ``options.residual_tol``.

        ``residual`` is ‖∇Π_h(z; w)‖∞ / residual_scale(w) per row of Z, W, as the batch sweep
        computes it in-graph and :meth:`residual` computes it for one load.
        """
        Z = np.atleast_2d(Z)
        residual = np.atleast_1d(residual)
        return np.isfinite(Z).all(axis=1) & np.isfinite(residual) & (residual <= self.options.residual_tol)

    def residual(self, z: np.ndarray, w: np.ndarray) -> float:
        """‖∇Π_h(z; w)‖∞ / residual_scale(w) on the collocation's own gradient (inf if not finite)."""
        if not np.all(np.isfinite(z)):
            return np.inf
        g = np.asarray(self.col.gradient(z, w)).ravel()
        if not np.all(np.isfinite(g)):
            return np.inf
        return float(np.max(np.abs(g))) / float(self.col.parameter_scale(w))

    def residual_ok(self, z: np.ndarray, w: np.ndarray) -> bool:
        """:meth:`accepted` for one load."""
        w = np.asarray(w, dtype=float)
        return bool(self.accepted(np.asarray(z)[None, :], w[None, :], np.array([self.residual(z, w)]))[0])

    def newton_failure(self, iterations: int, residual: float) -> tuple[Status, str]:
        """Status and message of a Newton solve that was not accepted."""
        status = Status.MAX_ITERATIONS if iterations >= self.options.newton.max_iter else Status.RESIDUAL_TOO_LARGE
        return status, f"newton: {status.value} (relative residual {residual:.3g})"

    def run(self, solver: str, z0, w, memo: dict | None = None) -> Attempt:
        """``solver`` from ``z0`` under ``w`` (``memo`` is unused: the batch engine keeps no state)."""
        return self.run_newton(z0, w) if solver == "newton" else self.run_ipopt(z0, w)

    def run_newton(self, z0, w) -> Attempt:
        """Newton from ``z0``, judged by the residual check."""
        w = np.asarray(w, dtype=float)
        z, it, res = self.engine.solve(np.asarray(z0, dtype=float), w)
        if self.residual_ok(z, w):
            return Attempt(z, True, Status.SUCCESS, "newton", it)
        return Attempt(z, False, *self.newton_failure(it, res), it)

    def run_ipopt(self, z0, w) -> Attempt:
        """IPOPT from ``z0``, judged by the residual check (not by IPOPT's own word)."""
        w = np.asarray(w, dtype=float)
        sol = self.ipopt(x0=z0, p=w)
        z = np.asarray(sol["x"]).ravel()
        st = self.ipopt.stats()
        raw = str(st.get("return_status", "unknown"))
        it = int(st.get("iter_count", 0))
        if self.residual_ok(z, w):
            return Attempt(z, True, Status.SUCCESS, f"ipopt: {raw}", it)
        status = Status.from_ipopt(raw)
        status = Status.RESIDUAL_TOO_LARGE if status.ok or status is Status.ACCEPTABLE else status
        return Attempt(z, False, status, f"ipopt: {raw} (relative residual {self.residual(z, w):.3g})", it)

    def post_check(self, out: Outcome, w) -> Outcome:
        """Stability of an accepted load: ``out``, or :func:`stabilise` where ∇²Π_h is not positive
        definite (Newton converges to whatever stationary point is near: beyond buckling, a saddle)."""
        w = np.asarray(w, dtype=float)
        if self.col.unstable(out.z[None], w[None])[0]:
            return stabilise(self, w)
        return out


def solvers_for(col: Collocation, options: ContinuumOptions | None = None) -> Solvers:
    """The :class:`Solvers` of ``col`` for ``options`` (default options), built once and cached."""
    options = options or ContinuumOptions()
    return col.cached(("solvers", options), lambda: Solvers(col, options))


def check_wrench(wrench) -> np.ndarray:
    """A finite planar tip wrench [fx, fy, m] as a float array, else ValueError."""
    return _check_wrench(wrench, ("fx", "fy", "m"), "(N, N, N·mm)")


def unloaded_outcome(sv: Solvers) -> Outcome:
    """The solution for w = 0 (Algorithm 2, step 3), solved once per (collocation, options)."""

    return unloaded_solution(sv, sv.col.n_params, sv.col.z_unloaded, "shape")


def check_accepted(sv: Solvers, Z, W, success, status, messages, used, stability: bool = True,
                   gap: np.ndarray | None = None) -> None:
    """A-posteriori checks of the converged loads, in place: resolution, then stability.

    * The mesh must resolve the deformation (:meth:`Collocation.resolution_gap` <=
      ``resolution_tol``·S); otherwise the load fails as :attr:`Status.MESH_TOO_COARSE`.
    * With ``stability``, the equilibrium must be stable (:meth:`Solvers.post_check`), for callers
      that have not checked it already (the sweep checks each load before it seeds the next).

    ``gap`` (one per row of Z, NaN where unknown) is the resolution gap where already computed (the
    Newton engine reports it); the other converged rows get :meth:`Collocation.resolution_gap`.
    """
    col = sv.col
    idx = np.flatnonzero(success)
    if idx.size == 0:
        return
    S = col.beam.length
    tol = sv.options.resolution_tol
    if gap is None:
        gap = col.resolution_gap(Z[idx])
    else:
        gap = np.asarray(gap, dtype=float)[idx]
        missing = ~np.isfinite(gap)
        if missing.any():
            gap[missing] = col.resolution_gap(Z[idx[missing]])
    for q, g in zip(idx[gap > tol * S], gap[gap > tol * S]):
        success[q] = False
        status[q] = Status.MESH_TOO_COARSE
        messages[q] = (f"mesh too coarse: the tip moves by {g / S:.2g}·S between Gauss rules (tolerance "
                       f"{tol:g}·S); refine the mesh (more intervals than {col.mesh.intervals})")
        Z[q] = np.nan
    if not stability:
        return
    idx = np.flatnonzero(success)
    for q in idx[col.unstable(Z[idx], W[idx])]:
        out = stabilise(sv, W[q])
        success[q], status[q], messages[q], Z[q] = out.success, out.status, out.message, out.z
        if out.success:
            used[q] = out.solver


def stabilise(sv: Solvers, w) -> Outcome:
    """A stable equilibrium for a load where Newton converged to an unstable one (a saddle).

    IPOPT would stop at once at the saddle itself (it is a first-order point): it starts from the
    unloaded shape, from which its inertia-corrected steps descend to a minimum. The outcome is
    :attr:`Status.SUCCESS_STABILISED`, or :attr:`Status.UNSTABLE` (z all NaN) if IPOPT finds no
    stable equilibrium either.
    """
    w = np.asarray(w, dtype=float)
    a = sv.run_ipopt(unloaded_outcome(sv).z, w)
    if a.ok and not sv.col.unstable(a.z[None], w[None])[0]:
        return Outcome(a.z, True, Status.SUCCESS_STABILISED,
                       f"stable equilibrium by IPOPT ({a.message}); Newton had found an unstable one", a.iterations,
                       "ipopt")
    return Outcome(np.full_like(a.z, np.nan), False, Status.UNSTABLE,
                   "only an unstable equilibrium was found (energy Hessian not positive definite)", a.iterations,
                   "ipopt")
