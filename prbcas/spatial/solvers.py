"""Solving the spatial rod's collocation equations for one wrench: Newton, IPOPT, acceptance, resolution.

Both solvers work on the same discrete equations G(z; w) = 0 of :mod:`prbcas.spatial.collocation`
(the Kirchhoff rod's p′ = d3, q′ = ½ q ⊗ (0, u), u = K⁻¹ Rᵀ m + u0 with m(s) = M + (p(S) − p(s)) × F):

* **Newton**: the fast path for sweeps, by the block elimination of :mod:`prbcas.spatial.newton`
  (a factorisation kept along a sweep) or CasADi's 'newton' rootfinder (``RodOptions.newton.engine``);
* **IPOPT** (``casadi.nlpsol``) on the feasibility NLP  min 0  s.t.  G(z; w) = 0: the canonical
  solver and the fallback.

The order in which they are tried (the fallback ladder, then load continuation λ·w with the policy
:data:`ROD_CONTINUATION`) is the core's one ladder, :mod:`prbcas.core.fallback`; this module gives
it the spatial physics (:class:`RodSolvers`). Every solution is accepted by one test, whatever the
solver said (:meth:`RodSolvers.accepted`): finite, and ‖G(z; w)‖∞ <= ``options.residual_tol`` (rows
dimensionless, O(h·|u|)). An accepted solution is then checked a posteriori
(:meth:`RodSolvers.post_check`): the mesh must resolve it (:meth:`RodSolvers.resolution`), else it
fails as :attr:`Status.MESH_TOO_COARSE`. Outcomes are :class:`prbcas.Status` members with the detail
in a message.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..core.checks import check_wrench as _check_wrench
from ..core.continuation import Ramp
from ..core.fallback import SOLVER_CHOICES, Attempt, ContinuationPolicy, Outcome, check_solver, solve_load
from ..core.options import RodOptions
from ..core.status import Status
from .collocation import RodCollocation
from .newton import BlockNewton

__all__ = ["RodSolvers", "solvers_for", "Outcome", "SOLVER_CHOICES", "check_solver", "check_wrench",
           "unloaded_outcome", "ROD_RAMP", "ROD_CONTINUATION"]

#: Continuation steps of the rod: Δλ from 1/4, doubled after a success up to 1/2, halved after a
#: failure down to 1e-6, at most 400 steps, each from the secant prediction of the last two.
ROD_RAMP = Ramp(first_step=0.25, max_step=0.5, grow=2.0, min_step=1e-6, max_steps=400, predict=True)
#: The rod's load continuation: :data:`ROD_RAMP`, the load's first solver at each step and the other
#: one from the same predicted guess if it fails.
ROD_CONTINUATION = ContinuationPolicy(ramp=ROD_RAMP, solvers=None, retry_from="prediction")


class RodSolvers:
    """Newton and IPOPT Functions of one collocation and one :class:`RodOptions`, built once: the
    spatial physics of the core's fallback ladder (:class:`prbcas.core.fallback.KindSolvers`).

    Obtain it with :func:`solvers_for`, which caches it on the collocation under its options.
    """

    continuation = ROD_CONTINUATION

    def __init__(self, col: RodCollocation, options: RodOptions):
        self.col, self.options = col, options
        nw = options.newton
        if nw.engine == "block":
            self.block = BlockNewton(col, nw.abstol, nw.abstol_step, nw.max_iter, nw.chord_rate)
            self.newton = None
        else:
            self.block = None
            self.newton = ca.rootfinder("rod_newton", "newton", {"x": col.z_sym, "p": col.w_sym, "g": col.G_sym},
                                        options.rootfinder_options())
        self._ipopt = None
        #: Diagnostic count of Jacobian factorisations by Newton (CasADi's: one per iteration).
        self.factorisations = 0

    @property
    def ipopt(self):
        """The IPOPT solver, built on first use (a sweep that Newton solves never needs it)."""
        if self._ipopt is None:
            col = self.col
            self._ipopt = ca.nlpsol("rod_ipopt", "ipopt", {"x": col.z_sym, "p": col.w_sym, "f": 0, "g": col.G_sym},
                                    self.options.nlpsol_options())
        return self._ipopt

    def residual(self, z, w) -> float:
        """‖G(z; w)‖∞ (inf if anything is not finite)."""
        if not np.all(np.isfinite(z)):
            return np.inf
        g = self.block.residual(z, w) if self.block is not None else self.col.residual(z, w).full().ravel()
        return float(np.max(np.abs(g))) if np.all(np.isfinite(g)) else np.inf

    def accepted(self, residual: float) -> bool:
        """The one acceptance test on a residual of :meth:`residual`."""
        return bool(np.isfinite(residual) and residual <= self.options.residual_tol)

    def run_newton(self, z0, w, memo: dict | None = None) -> Attempt:
        """Newton from ``z0``, judged by the residual check.

        ``memo`` (a dict carried along a sweep) keeps the block engine's last factorisation.
        """
        if self.block is not None:
            z, it, fact = self.block.solve(z0, w, memo)
            self.factorisations += fact
        else:
            z = self.newton(z0, w).full().ravel()
            it = int(self.newton.stats().get("iter_count", 0))
            self.factorisations += it
        res = self.residual(z, w)
        if self.accepted(res):
            return Attempt(z, True, Status.SUCCESS, "newton", it)
        status = Status.MAX_ITERATIONS if it >= self.options.newton.max_iter else Status.RESIDUAL_TOO_LARGE
        return Attempt(z, False, status, f"newton: {status.value} (residual {res:.3g})", it)

    def run_ipopt(self, z0, w) -> Attempt:
        """IPOPT from ``z0``, judged by the residual check (not by IPOPT's own word)."""
        sol = self.ipopt(x0=z0, p=w, lbg=0, ubg=0)
        st = self.ipopt.stats()
        raw, it = str(st.get("return_status", "unknown")), int(st.get("iter_count", 0))
        z = sol["x"].full().ravel()
        res = self.residual(z, w)
        if self.accepted(res):
            return Attempt(z, True, Status.SUCCESS, f"ipopt: {raw}", it)
        status = Status.from_ipopt(raw)
        status = Status.RESIDUAL_TOO_LARGE if status.ok or status is Status.ACCEPTABLE else status
        return Attempt(z, False, status, f"ipopt: {raw} (residual {res:.3g})", it)

    def run(self, solver: str, z0, w, memo: dict | None = None) -> Attempt:
        """:meth:`run_newton` (with ``memo``) or :meth:`run_ipopt`."""
        return self.run_newton(z0, w, memo) if solver == "newton" else self.run_ipopt(z0, w)

    def resolution(self, z) -> tuple[bool, str]:
        """Whether the mesh resolves the solution ``z`` (the a-posteriori check), and why not."""
        col, tol = self.col, self.options.resolution_tol
        S = col.rod.length
        gap = float(col.resolution_gap(z[None])[0])
        if gap <= tol * S:
            return True, ""
        return False, (f"mesh too coarse: the tip moves by {gap / S:.2g}·S between Gauss rules (tolerance "
                       f"{tol:g}·S); refine the mesh (more intervals than {col.mesh.intervals})")

    def post_check(self, out: Outcome, w) -> Outcome:
        """Mesh resolution of an accepted load: ``out``, or its MESH_TOO_COARSE failure."""
        resolved, message = self.resolution(out.z)
        if resolved:
            return out
        return Outcome(out.z * np.nan, False, Status.MESH_TOO_COARSE, message, out.iterations, out.solver)


def solvers_for(col: RodCollocation, options: RodOptions | None = None) -> RodSolvers:
    """The :class:`RodSolvers` of ``col`` for ``options`` (default options), built once and cached."""
    options = options or RodOptions()
    return col.cached(("solvers", options), lambda: RodSolvers(col, options))


def check_wrench(wrench) -> np.ndarray:
    """A finite spatial tip wrench [fx, fy, fz, mx, my, mz] as a float array, else ValueError."""
    return _check_wrench(wrench, ("fx", "fy", "fz", "mx", "my", "mz"), "(N, N·mm)")


def unloaded_outcome(sv: RodSolvers) -> Outcome:
    """The solution for w = 0 from the straight rod, solved once per (collocation, options)."""

    def build():
        z_straight = sv.col.straight_guess()
        out = solve_load(sv, np.zeros(6), z_straight, z_straight, "newton")
        if not out.success:
            raise RuntimeError(f"the unloaded rod could not be solved: {out.status.value} ({out.message})")
        return out

    return sv.col.cached(("unloaded", sv.options), build)
