"""Solving the discretised elastica for one load: Newton, IPOPT, their fallback policy, acceptance.

Two solvers share the discrete equations of :mod:`prbcas.planar.collocation` (Eq. 3/9 by direct
collocation, energy form):

* **Newton** on ∇Π_h(z; w) = 0, the batch engine of :mod:`prbcas.planar.newton`: the fast path;
* **IPOPT** (``casadi.nlpsol``) minimising Π_h(z; w): the canonical solver and the fallback. Being a
  minimiser with inertia correction it prefers stable equilibria.

A load that neither solves from its guess is ramped from the unloaded state by the one load
continuation of :mod:`prbcas.core.continuation`. Every solution is accepted by one test
(:meth:`Solvers.accepted`: finite, and ‖∇Π_h‖∞ relative to the problem's one residual scale
:meth:`~prbcas.planar.collocation.Collocation.residual_scale` within ``residual_tol``), whatever
the solver said, and then checked a posteriori (:func:`check_accepted`: the mesh resolves it, and
the equilibrium is stable). Outcomes are :class:`prbcas.core.status.Status` members.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..core.continuation import Ramp, follow
from ..core.options import ContinuumOptions
from ..core.status import Status
from .collocation import Collocation
from .newton import NewtonEngine

SOLVER_CHOICES = ("newton", "ipopt")


class Solvers:
    """Newton and IPOPT Functions of one collocation and one set of options, built once.

    Obtain it with :func:`solvers_for`, which caches it on the collocation under its options.
    """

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
        return float(np.max(np.abs(g))) / float(self.col.residual_scale(w[0], w[1], w[2]))

    def residual_ok(self, z: np.ndarray, w: np.ndarray) -> bool:
        """:meth:`accepted` for one load."""
        w = np.asarray(w, dtype=float)
        return bool(self.accepted(np.asarray(z)[None, :], w[None, :], np.array([self.residual(z, w)]))[0])

    def newton_failure(self, iterations: int, residual: float) -> tuple[Status, str]:
        """Status and message of a Newton solve that was not accepted."""
        status = Status.MAX_ITERATIONS if iterations >= self.options.newton.max_iter else Status.RESIDUAL_TOO_LARGE
        return status, f"newton: {status.value} (relative residual {residual:.3g})"

    def run_newton(self, z0, w):
        """Newton from ``z0``: (z, ok, status, message, iterations); ok is the residual check."""
        w = np.asarray(w, dtype=float)
        z, it, res = self.engine.solve(np.asarray(z0, dtype=float), w)
        if self.residual_ok(z, w):
            return z, True, Status.SUCCESS, "newton", it
        return (z, False, *self.newton_failure(it, res), it)

    def run_ipopt(self, z0, w):
        """IPOPT from ``z0``: (z, ok, status, message, iterations); ok is the residual check."""
        w = np.asarray(w, dtype=float)
        sol = self.ipopt(x0=z0, p=w)
        z = np.asarray(sol["x"]).ravel()
        st = self.ipopt.stats()
        raw = str(st.get("return_status", "unknown"))
        it = int(st.get("iter_count", 0))
        if self.residual_ok(z, w):
            return z, True, Status.SUCCESS, f"ipopt: {raw}", it
        status = Status.from_ipopt(raw)
        status = Status.RESIDUAL_TOO_LARGE if status.ok or status is Status.ACCEPTABLE else status
        return z, False, status, f"ipopt: {raw} (relative residual {self.residual(z, w):.3g})", it


def solvers_for(col: Collocation, options: ContinuumOptions | None = None) -> Solvers:
    """The :class:`Solvers` of ``col`` for ``options`` (default options), built once and cached."""
    options = options or ContinuumOptions()
    return col.cached(("solvers", options), lambda: Solvers(col, options))


@dataclass
class Outcome:
    """One load's result: the collocation unknowns (nodal θ for the elastica; the rod's for
    :mod:`prbcas.spatial`), whether accepted, its Status and message, work spent, solver."""

    z: np.ndarray
    success: bool
    status: Status
    message: str
    iterations: int
    solver: str


def check_solver(solver: str) -> str:
    """``solver`` if it is one of :data:`SOLVER_CHOICES`, else ValueError."""
    if solver not in SOLVER_CHOICES:
        raise ValueError(f"solver must be one of {SOLVER_CHOICES}, got {solver!r}")
    return solver


def check_wrench(wrench) -> np.ndarray:
    """A finite planar tip wrench [fx, fy, m] as a float array, else ValueError."""
    try:
        w = np.asarray(wrench, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("wrench must be three numbers [fx, fy, m] (N, N, N·mm)") from None
    if w.shape != (3,):
        raise ValueError(f"wrench must be three numbers [fx, fy, m] (N, N, N·mm), got shape {w.shape}")
    if not np.isfinite(w).all():
        raise ValueError(f"wrench must be finite, got {w.tolist()}")
    return w


def solve_one(sv: Solvers, w: np.ndarray, guess: np.ndarray, z_unloaded: np.ndarray, solver: str) -> Outcome:
    """Solve one load: the chosen solver from ``guess``, then :func:`rescue`."""
    first = sv.run_newton if solver == "newton" else sv.run_ipopt
    z, ok, status, message, it = first(guess, w)
    if ok:
        return Outcome(z, True, status, message, it, solver)
    return rescue(sv, w, guess, z_unloaded, solver, message, it)


def rescue(sv: Solvers, w, guess, z_unloaded, solver: str, why: str, total_it: int) -> Outcome:
    """After the first solver failed from ``guess``: it again from the unloaded shape, the other
    solver from ``guess``, then load continuation (:func:`prbcas.core.continuation.follow`)."""
    first, second = (sv.run_newton, sv.run_ipopt) if solver == "newton" else (sv.run_ipopt, sv.run_newton)
    names = ("newton", "ipopt") if solver == "newton" else ("ipopt", "newton")
    if guess is not z_unloaded:
        z, ok, status, message, it = first(z_unloaded, w)
        total_it += it
        if ok:
            return Outcome(z, True, status, message, total_it, names[0])
        why = message
    z, ok, status, message2, it = second(guess, w)
    total_it += it
    if ok:
        return Outcome(z, True, status, message2, total_it, names[1])
    return continuation(sv, w, z_unloaded, total_it, f"{why}; {message2}")


def continuation(sv: Solvers, w: np.ndarray, z0: np.ndarray, iterations: int, why: str) -> Outcome:
    """Ramp λ·w from the unloaded state: Newton at each step, IPOPT from the last solution if it fails."""

    def step(guess, z, w_lam):
        zt, ok, _, _, it = sv.run_newton(guess, w_lam)
        if not ok:
            zt, ok, _, _, it2 = sv.run_ipopt(z, w_lam)
            it += it2
        return zt, ok, it

    path = follow(step, w, z0, Ramp())
    iterations += path.iterations
    if not path.reached:
        return Outcome(z0 * np.nan, False, Status.CONTINUATION_STALLED,
                       f"continuation stalled at lambda={path.lam:.4g} after {path.steps} steps ({why})",
                       iterations, "continuation")
    return Outcome(path.z, True, Status.SUCCESS_BY_CONTINUATION, f"continuation in {path.steps} steps",
                   iterations, "continuation")


def unloaded_outcome(sv: Solvers) -> Outcome:
    """The solution for w = 0 (Algorithm 2, step 3), solved once per (collocation, options)."""

    def build():
        out = solve_one(sv, np.zeros(3), sv.col.z_unloaded, sv.col.z_unloaded, "newton")
        if not out.success:
            raise RuntimeError(f"the unloaded shape could not be solved: {out.status.value} ({out.message})")
        return out

    return sv.col.cached(("unloaded", sv.options), build)


def check_accepted(sv: Solvers, Z, W, success, status, messages, used, stability: bool = True,
                   gap: np.ndarray | None = None) -> None:
    """A-posteriori checks of the converged loads, in place: resolution, then stability.

    * The mesh must resolve the deformation (:meth:`Collocation.resolution_gap` <=
      ``resolution_tol``·S); otherwise the load fails as :attr:`Status.MESH_TOO_COARSE`.
    * The equilibrium must be stable (∇²Π_h positive definite, :meth:`Collocation.unstable`).
      Newton converges to whatever stationary point is near (beyond buckling, a saddle); such a load
      is re-solved by IPOPT, a minimiser (:func:`stabilise`), and fails as :attr:`Status.UNSTABLE`
      if no stable equilibrium is found. ``stability=False`` skips this check, for callers that
      made it already (the sweep checks each load before it seeds the next).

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
    z, ok, _, message, it = sv.run_ipopt(unloaded_outcome(sv).z, w)
    if ok and not sv.col.unstable(z[None], w[None])[0]:
        return Outcome(z, True, Status.SUCCESS_STABILISED,
                       f"stable equilibrium by IPOPT ({message}); Newton had found an unstable one", it, "ipopt")
    return Outcome(np.full_like(z, np.nan), False, Status.UNSTABLE,
                   "only an unstable equilibrium was found (energy Hessian not positive definite)", it, "ipopt")
