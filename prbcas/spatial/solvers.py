"""Solving the spatial rod's collocation equations for one wrench: Newton, IPOPT, fallback, acceptance.

Both solvers work on the same discrete equations G(z; w) = 0 of :mod:`prbcas.spatial.collocation`
(the Kirchhoff rod's p′ = d3, q′ = ½ q ⊗ (0, u), u = K⁻¹ Rᵀ m + u0 with m(s) = M + (p(S) − p(s)) × F):

* **Newton**: the fast path for sweeps, by the block elimination of :mod:`prbcas.spatial.newton`
  (a factorisation kept along a sweep) or CasADi's 'newton' rootfinder (``RodOptions.newton_engine``);
* **IPOPT** (``casadi.nlpsol``) on the feasibility NLP  min 0  s.t.  G(z; w) = 0: the canonical
  solver and the fallback. A dead moment in 3D has no potential, so unlike the planar model there
  is no energy to minimise; the branch is fixed by starting from the unloaded shape and, if no
  solver reaches the load from its guess, by the one load continuation λ·w of
  :mod:`prbcas.core.continuation` (policy :data:`ROD_RAMP`).

Every solution is accepted by one test, whatever the solver said (:meth:`RodSolvers.accepted`):
finite, and ‖G(z; w)‖∞ <= ``options.residual_tol`` (rows dimensionless, O(h·|u|)). An accepted
solution is then checked a posteriori: the mesh must resolve it (:meth:`RodSolvers.resolution`),
else it fails as :attr:`Status.MESH_TOO_COARSE`. Outcomes are :class:`prbcas.core.status.Status` members
with the detail in a message. No stability check is made: with a non-conservative load there is no
energy Hessian, and the physically relevant equilibrium is the one continued from the unloaded state.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..core.continuation import Ramp, follow
from ..core.options import RodOptions
from ..core.status import Status
from ..planar.solvers import Outcome  # one load's result, the same for the planar and the spatial solvers
from .collocation import RodCollocation
from .newton import BlockNewton

SOLVER_CHOICES = ("ipopt", "newton")

#: Continuation policy of the rod: Δλ from 1/4, doubled after a success up to 1/2, halved after a
#: failure down to 1e-6, at most 400 steps, each from the secant prediction of the last two.
ROD_RAMP = Ramp(first_step=0.25, max_step=0.5, grow=2.0, min_step=1e-6, max_steps=400, predict=True)


class RodSolvers:
    """Newton and IPOPT Functions of one collocation and one :class:`RodOptions`, built once.

    Obtain it with :func:`solvers_for`, which caches it on the collocation under its options.
    """

    def __init__(self, col: RodCollocation, options: RodOptions):
        self.col, self.options = col, options
        if options.newton_engine == "block":
            self.block = BlockNewton(col, options.newton_abstol, options.newton_abstol_step, options.newton_max_iter,
                                     options.chord_rate)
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

    def run_newton(self, z0, w, memo: dict | None = None):
        """Newton from ``z0``: (z, ok, status, message, iterations); ok is the residual check.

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
            return z, True, Status.SUCCESS, "newton", it
        status = Status.MAX_ITERATIONS if it >= self.options.newton_max_iter else Status.RESIDUAL_TOO_LARGE
        return z, False, status, f"newton: {status.value} (residual {res:.3g})", it

    def run_ipopt(self, z0, w):
        """IPOPT from ``z0``: (z, ok, status, message, iterations); ok is the residual check."""
        sol = self.ipopt(x0=z0, p=w, lbg=0, ubg=0)
        st = self.ipopt.stats()
        raw, it = str(st.get("return_status", "unknown")), int(st.get("iter_count", 0))
        z = sol["x"].full().ravel()
        res = self.residual(z, w)
        if self.accepted(res):
            return z, True, Status.SUCCESS, f"ipopt: {raw}", it
        status = Status.from_ipopt(raw)
        status = Status.RESIDUAL_TOO_LARGE if status.ok or status is Status.ACCEPTABLE else status
        return z, False, status, f"ipopt: {raw} (residual {res:.3g})", it

    def run(self, solver: str, z0, w, memo: dict | None = None):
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


def solvers_for(col: RodCollocation, options: RodOptions | None = None) -> RodSolvers:
    """The :class:`RodSolvers` of ``col`` for ``options`` (default options), built once and cached."""
    options = options or RodOptions()
    return col.cached(("solvers", options), lambda: RodSolvers(col, options))


def check_solver(solver) -> str:
    """``solver`` if it is one of :data:`SOLVER_CHOICES`, else ValueError."""
    if solver not in SOLVER_CHOICES:
        raise ValueError(f"solver must be one of {SOLVER_CHOICES}, got {solver!r}")
    return solver


def check_wrench(wrench) -> np.ndarray:
    """A finite spatial tip wrench [fx, fy, fz, mx, my, mz] as a float array, else ValueError."""
    try:
        w = np.asarray(wrench, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("wrench must be six numbers [fx, fy, fz, mx, my, mz] (N, N·mm)") from None
    if w.shape != (6,):
        raise ValueError(f"wrench must be six numbers [fx, fy, fz, mx, my, mz] (N, N·mm), got shape {w.shape}")
    if not np.isfinite(w).all():
        raise ValueError(f"wrench must be finite, got {w.tolist()}")
    return w


def solve_one(sv: RodSolvers, w, guess, z_unloaded, solver: str, previous=None, memo=None) -> Outcome:
    """One load, then the a-posteriori resolution check.

    ``solver`` from ``guess``; from ``previous`` (the unpredicted start of a sweep, if given); from
    the unloaded shape; the other solver from ``guess``; then load continuation from the unloaded
    shape (:func:`continuation`). ``memo`` is the sweep's Newton memory (:meth:`RodSolvers.run_newton`).
    """
    other = "newton" if solver == "ipopt" else "ipopt"
    starts = [(solver, guess)]
    if previous is not None and previous is not guess:
        starts.append((solver, previous))
    if guess is not z_unloaded and previous is not z_unloaded:
        starts.append((solver, z_unloaded))
    starts.append((other, guess))
    total, why = 0, []
    out = None
    for name, z0 in starts:
        z, ok, status, message, it = sv.run(name, z0, w, memo)
        total += it
        if ok:
            out = Outcome(z, True, status, message, total, name)
            break
        why.append(message)
    if out is None:
        out = continuation(sv, w, z_unloaded, solver, total, "; ".join(why))
    if out.success:
        resolved, message = sv.resolution(out.z)
        if not resolved:
            return Outcome(out.z * np.nan, False, Status.MESH_TOO_COARSE, message, out.iterations, out.solver)
    return out


def continuation(sv: RodSolvers, w, z0, solver: str, iterations: int, why: str) -> Outcome:
    """Ramp λ·w from the unloaded state ``z0`` (:data:`ROD_RAMP`): ``solver`` at each step, the
    other one from the same predicted guess if it fails."""
    other = "newton" if solver == "ipopt" else "ipopt"

    def step(guess, z, w_lam):
        zt, ok, _, _, it = sv.run(solver, guess, w_lam)
        if not ok:
            zt, ok, _, _, it2 = sv.run(other, guess, w_lam)
            it += it2
        return zt, ok, it

    path = follow(step, np.asarray(w, dtype=float), z0, ROD_RAMP)
    iterations += path.iterations
    if not path.reached:
        return Outcome(z0 * np.nan, False, Status.CONTINUATION_STALLED,
                       f"continuation stalled at lambda={path.lam:.4g} after {path.steps} steps ({why})",
                       iterations, "continuation")
    return Outcome(path.z, True, Status.SUCCESS_BY_CONTINUATION, f"continuation in {path.steps} steps",
                   iterations, "continuation")


def unloaded_outcome(sv: RodSolvers) -> Outcome:
    """The solution for w = 0 from the straight rod, solved once per (collocation, options)."""

    def build():
        z_straight = sv.col.straight_guess()
        out = solve_one(sv, np.zeros(6), z_straight, z_straight, "newton")
        if not out.success:
            raise RuntimeError(f"the unloaded rod could not be solved: {out.status.value} ({out.message})")
        return out

    return sv.col.cached(("unloaded", sv.options), build)
