"""Solving the spatial rod's collocation equations for one wrench: Newton, IPOPT, acceptance, checks.

Both solvers work on the same discrete equations G(z; w) = 0 of :mod:`prbcas.spatial.collocation`
(the Kirchhoff rod's p′ = d3, q′ = ½ q ⊗ (0, u), u = K⁻¹ Rᵀ m + u0 with m(s) = M + (p(S) − p(s)) × F), or,
with loads along the rod, of :mod:`prbcas.spatial.collocation_loads` (m a state; w is then the load's
parameter vector, the block Newton that of :mod:`prbcas.spatial.newton_loads`, the stability test that of
:mod:`prbcas.spatial.stability_loads`):

* **Newton**: the fast path for sweeps, by the block elimination of :mod:`prbcas.spatial.newton`
  (a factorisation kept along a sweep) or CasADi's 'newton' rootfinder (``RodOptions.newton.engine``);
* **IPOPT** (``casadi.nlpsol``) on the feasibility NLP  min 0  s.t.  G(z; w) = 0: the canonical
  solver and the fallback.

The order in which they are tried (the fallback ladder, then load continuation λ·w with the policy
:data:`ROD_CONTINUATION`) is the core's one ladder, :mod:`prbcas.core.fallback`; this module gives
it the spatial physics (:class:`RodSolvers`). Every solution is accepted by one test, whatever the
solver said (:meth:`RodSolvers.accepted`): finite, and ‖G(z; w)‖∞ <= ``options.residual_tol`` (rows
dimensionless, O(h·|u|)). An accepted solution is then checked a posteriori
(:meth:`RodSolvers.post_check`): the mesh must resolve it (:meth:`RodSolvers.resolution`: the tip position
between Gauss rules, and the frame, by the rotation per interval and a re-integration of each interval's
frame, :mod:`prbcas.spatial.frame_check`), else it fails as :attr:`Status.MESH_TOO_COARSE`; and it must
be stable (:mod:`prbcas.spatial.stability`: the energy Hessian for a pure force, the quasi-static test
with a moment). Past a bifurcation the
solvers (feasibility solvers, with no preference for minima) land on the unstable branch as readily
as on a stable one; such a load is re-solved along the stable branch (:func:`stabilise`:
:attr:`Status.SUCCESS_STABILISED`) or fails as :attr:`Status.UNSTABLE`, so a sweep never seeds from
an unstable state. Outcomes are :class:`prbcas.Status` members with the detail in a message.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..core.checks import check_wrench as _check_wrench
from ..core.continuation import Ramp
from ..core.fallback import (
    SOLVER_CHOICES,
    Attempt,
    ContinuationPolicy,
    Outcome,
    check_solver,
    continuation,
    unloaded_solution,
)
from ..core.mesh import Mesh
from ..core.options import RodOptions
from ..core.status import Status
from .collocation import RodCollocation
from .frame_check import advice, predicted_frame_error
from .newton import BlockNewton
from .newton_c import CompiledBlockNewton, compile_policy, compiled_block_newton
from .newton_loads import LoadedBlockNewton
from .stability import MAX_STABILITY_LINKS, RodStability, Verdict, stability_for
from .stability_loads import loaded_stability_for

__all__ = ["RodSolvers", "solvers_for", "Outcome", "SOLVER_CHOICES", "check_solver", "check_wrench",
           "unloaded_outcome", "ROD_RAMP", "ROD_CONTINUATION", "stabilise", "perturbation", "STABLE_RAMP"]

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
        #: Components of the load's parameter vector: 6 (tip wrench) or those of the collocation's layout.
        self.n_load = getattr(col, "n_params", 6)
        if nw.engine == "block":  # the tip wrench's elimination, or that of the loads along the rod
            engine = BlockNewton if isinstance(col, RodCollocation) else LoadedBlockNewton
            self.block = engine(col, nw.abstol, nw.abstol_step, nw.max_iter, nw.chord_rate)
            policy = compile_policy(nw.compiled)
            if engine is BlockNewton and policy is not False:  # the same iteration in C (newton_c)
                self.block = compiled_block_newton(self.block, build=policy is True) or self.block
            self.newton = None
        else:
            self.block = None
            self.newton = ca.rootfinder("rod_newton", "newton", {"x": col.z_sym, "p": col.w_sym, "g": col.G_sym},
                                        options.rootfinder_options())
        self._ipopt = None
        #: Diagnostic count of Jacobian factorisations by Newton (CasADi's: one per iteration).
        self.factorisations = 0

    def use_compiled(self) -> bool:
        """Compile the block engine's C library now if it is the NumPy engine of the tip-wrench equations and
        ``compiled`` is not False (a sweep of ``compile_from_loads`` loads); True if the C engine runs."""
        if isinstance(self.block, CompiledBlockNewton):
            return True
        if type(self.block) is not BlockNewton or compile_policy(self.options.newton.compiled) is False:
            return False
        self.block = compiled_block_newton(self.block, build=True) or self.block
        return isinstance(self.block, CompiledBlockNewton)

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
        if isinstance(self.block, CompiledBlockNewton):
            return self.block.evaluate(z, w)
        g = self.block.residual(z, w) if self.block is not None else self.col.residual(z, w).full().ravel()
        return float(np.max(np.abs(g))) if np.all(np.isfinite(g)) else np.inf

    def accepted(self, residual: float) -> bool:
        """The one acceptance test on a residual of :meth:`residual`."""
        return bool(math.isfinite(residual) and residual <= self.options.residual_tol)

    def run_newton(self, z0, w, memo: dict | None = None) -> Attempt:
        """Newton from ``z0``, judged by the residual check.

        ``memo`` (a dict carried along a sweep) keeps the block engine's last factorisation.
        """
        if self.block is not None:
            z, it, fact = self.block.solve(z0, w, memo)
            self.factorisations += fact
            if isinstance(self.block, CompiledBlockNewton):  # ‖G(z; w)‖∞ as residual() has it, from the solve
                res = self.block.last_residual  # inf also where z is not finite, as residual() has it
                return self._judge_newton(z, it, res)
        else:
            z = self.newton(z0, w).full().ravel()
            it = int(self.newton.stats().get("iter_count", 0))
            self.factorisations += it
        return self._judge_newton(z, it, self.residual(z, w))

    def _judge_newton(self, z, it: int, res: float) -> Attempt:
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

    def resolution(self, z, w=None) -> tuple[bool, str]:
        """Whether the mesh resolves the solution ``z`` under the load ``w`` (the a-posteriori check),
        and why not: the tip-position gap between Gauss rules, then (with ``w``) the rotation per interval
        and the frame gap of :mod:`prbcas.spatial.frame_check`."""
        col, tol = self.col, self.options.resolution_tol
        S = col.rod.length
        if isinstance(self.block, CompiledBlockNewton):  # the same quadrature, compiled
            gap = self.block.resolution_gap(z)
        else:
            gap = float(col.resolution_gap(z[None])[0])
        if gap > tol * S:
            return False, (f"mesh too coarse: the tip moves by {gap / S:.2g}·S between Gauss rules (tolerance "
                           f"{tol:g}·S); refine the mesh (more intervals than {col.mesh.intervals})")
        if w is None:
            return True, ""
        if self._frame_settled(w):
            return True, ""
        return frame_resolution(col, z, w, tol)

    def _frame_settled(self, w) -> bool:
        """True where :func:`frame_resolution`'s shortcut surely holds for the tip wrench ``w``: its bound
        h·(|M| + S·|F|)/min K + turn0 (:meth:`RodCollocation.frame_turn_bound`), computed with scalars, lies
        1e-9 (relative; far above the round-off between the two evaluations) below the largest bound both of
        the shortcut's tests pass (the predicted error grows with the bound). Elsewhere (and for loads along
        the rod) :func:`frame_resolution` decides, as before."""
        col = self.col
        if not isinstance(col, RodCollocation) or len(w) != 6:
            return False
        if not hasattr(self, "_frame_terms"):
            col.frame_turn_bound(np.zeros(6))  # builds (turn0, min K) once
            turn0, k_min = col.cached("frame_turn_bound", lambda: None)
            K, d = col.mesh.intervals, col.mesh.degree
            unit = predicted_frame_error(K, d, 2.0)  # = K·c: the error model is K·c·(bound/2)^(2d+1)
            largest = min(Mesh.MAX_TURN_PER_DEGREE * d,
                          2.0 * (FRAME_SHORTCUT * self.options.resolution_tol / unit) ** (1.0 / (2 * d + 1)))
            self._frame_terms = (turn0, col.h / k_min, col.rod.length, largest * (1 - 1e-9))
        turn0, slope, S, largest = self._frame_terms
        fx, fy, fz, mx, my, mz = np.asarray(w, dtype=float).tolist()
        return slope * (math.hypot(mx, my, mz) + S * math.hypot(fx, fy, fz)) + turn0 <= largest

    @property
    def stability(self) -> RodStability | None:
        """The stability test of this collocation (:mod:`prbcas.spatial.stability`), built on first use;
        None if no chain of the test follows the unloaded rod."""
        if not hasattr(self, "_stability"):
            find = stability_for if isinstance(self.col, RodCollocation) else loaded_stability_for
            self._stability = find(self.col, unloaded_outcome(self).z, self.options)
        return self._stability

    def assess(self, z, w) -> Verdict:
        """The stability :class:`Verdict` of the solution ``z`` under ``w`` (stable at w = 0: A = K)."""
        w = np.asarray(w, dtype=float)
        if not w.any():
            return Verdict(True)
        test = self.stability
        if test is None:
            return Verdict(False, note="no chain of the stability test follows the unloaded rod (it turns by π "
                                       f"within 1/{MAX_STABILITY_LINKS} of its length)")
        return test.assess(z, w)

    def post_check(self, out: Outcome, w) -> Outcome:
        """The a-posteriori checks of an accepted load: the mesh must resolve it (else
        MESH_TOO_COARSE), and it must be stable; an unstable one is replaced by :func:`stabilise`."""
        resolved, message = self.resolution(out.z, w)
        if not resolved:
            return Outcome(out.z * np.nan, False, Status.MESH_TOO_COARSE, message, out.iterations, out.solver)
        w = np.asarray(w, dtype=float)
        verdict = self.assess(out.z, w)
        if verdict.stable:
            return out
        if verdict.mode is None:
            return Outcome(out.z * np.nan, False, Status.UNSTABLE, f"stability could not be tested: {verdict.note}",
                           out.iterations, out.solver)
        return stabilise(self, out, w, verdict)


#: The frame check is not measured where the error model, at the bound of the rotation per interval, predicts
#: less than this fraction of the tolerance (:meth:`RodCollocation.frame_turn_bound`).
FRAME_SHORTCUT = 1e-3


def frame_resolution(col, z, w, tol: float) -> tuple[bool, str]:
    """The frame part of the resolution check (:mod:`prbcas.spatial.frame_check`): the rotation per interval
    within :attr:`Mesh.MAX_TURN_PER_DEGREE`·d and the frame gap within ``tol`` rad. For a load whose
    bound of the rotation per interval makes the predicted frame error negligible (:data:`FRAME_SHORTCUT`),
    nothing is measured."""
    d = col.mesh.degree
    bound = col.frame_turn_bound(w)  # skip the measurement where a bound settles it
    intervals = len(col.knots) - 1 if hasattr(col, "knots") else col.mesh.intervals
    if bound <= Mesh.MAX_TURN_PER_DEGREE * d and predicted_frame_error(intervals, d, bound) <= FRAME_SHORTCUT * tol:
        return True, ""
    turn, gap = col.frame_measure(np.asarray(z, dtype=float)[None], np.asarray(w, dtype=float)[None])
    turn, gap = turn[0], float(gap[0])
    if np.all(np.isfinite(turn)) and turn.max() <= Mesh.MAX_TURN_PER_DEGREE * d and gap <= tol:
        return True, ""
    return False, advice(turn.size, d, turn, gap, tol, float(np.sum(turn)), Mesh.MAX_TURN_PER_DEGREE,
                         Mesh.SUGGESTED_TURN_PER_DEGREE)


def solvers_for(col: RodCollocation, options: RodOptions | None = None) -> RodSolvers:
    """The :class:`RodSolvers` of ``col`` for ``options`` (default options), built once and cached."""
    options = options or RodOptions()
    return col.cached(("solvers", options), lambda: RodSolvers(col, options))


def check_wrench(wrench) -> np.ndarray:
    """A finite spatial tip wrench [fx, fy, fz, mx, my, mz] as a float array, else ValueError."""
    return _check_wrench(wrench, ("fx", "fy", "fz", "mx", "my", "mz"), "(N, N·mm)")


def unloaded_outcome(sv: RodSolvers) -> Outcome:
    """The solution for w = 0 from the straight rod, solved once per (collocation, options)."""

    return unloaded_solution(sv, sv.n_load, sv.col.straight_guess(), "rod")


#: Steps of the stable-branch continuation of :func:`stabilise`: smaller than :data:`ROD_RAMP`'s, so
#: that a step does not jump across a bifurcation; a step that lands on an unstable state is halved.
STABLE_RAMP = Ramp(first_step=0.1, max_step=0.2, grow=1.5, min_step=1e-4, max_steps=200, predict=True)
#: Size of the symmetry-breaking wrench of :func:`stabilise`, relative to the load (|F| + |M|/S).
PERTURBATION = 0.05


class _StableBranch:
    """The rod's solvers at the loads ``offset + w``, accepting stable states only (for :func:`stabilise`)."""

    continuation = ContinuationPolicy(ramp=STABLE_RAMP, solvers=None, retry_from="prediction")

    def __init__(self, sv: RodSolvers, offset):
        self.sv, self.offset = sv, np.asarray(offset, dtype=float)

    def run(self, solver, z0, w, memo=None) -> Attempt:
        load = self.offset + w
        a = self.sv.run(solver, z0, load)
        if a.ok and not self.sv.assess(a.z, load).stable:
            return Attempt(a.z, False, Status.UNSTABLE, f"{a.message}: unstable", a.iterations)
        return a


def perturbation(verdict, w, S: float) -> np.ndarray:
    """The symmetry-breaking wrench along the unstable mode v: a force along its tip displacement
    J_p v, or a moment along its tip rotation J_ω v where the tip does not move (|J_p v| < 0.1·S·|J_ω v|),
    of size :data:`PERTURBATION`·(|F| + |M|/S) (times S for a moment)."""
    dp, dth = verdict.tip_motion()
    size = PERTURBATION * (np.linalg.norm(w[:3]) + np.linalg.norm(w[3:6]) / S)
    if np.linalg.norm(dp) >= 0.1 * S * np.linalg.norm(dth):
        return np.concatenate([size * dp / np.linalg.norm(dp), np.zeros(3)])
    return np.concatenate([np.zeros(3), size * S * dth / np.linalg.norm(dth)])


def equivalent_wrench(layout, p) -> np.ndarray:
    """[base reaction force n(0), sum of the point moments] of a load along the rod: the size of a load."""
    moments = sum(np.asarray(p, dtype=float)[sl] for _, sl in layout.moment_parameters())
    return np.concatenate([layout.total_force(p), moments])


def stabilise(sv: RodSolvers, out: Outcome, w, verdict) -> Outcome:
    """A stable equilibrium for a load where the solver reached an unstable one (past a bifurcation).

    A feasibility solver has no preference for minima, so the stable branch is followed instead:
    load continuation from the unloaded state to the load perturbed by a small symmetry-breaking
    wrench along the unstable mode (:func:`perturbation`), then continuation of the perturbation
    back to zero, each step accepted only where stable (:class:`_StableBranch`); if that branch ends
    before the perturbation is gone, the same with the opposite perturbation. The outcome is
    :attr:`Status.SUCCESS_STABILISED`, or :attr:`Status.UNSTABLE` (z all NaN) if no stable
    equilibrium is found.
    """
    S, it = sv.col.rod.length, out.iterations
    moments = w[3:6] if sv.n_load == 6 else equivalent_wrench(sv.col.layout, w)[3:6]
    test = "energy Hessian" if not moments.any() else "tangent stiffness (quasi-static test)"
    found = (f"{out.solver} reached an unstable equilibrium: the {test} of the {verdict.mode.size // 3}-link "
             f"chain at the rod's shape has the eigenvalue {verdict.margin:.3g}·max k")
    z_unloaded = unloaded_outcome(sv).z
    tip = np.zeros(sv.n_load)  # the perturbation acts at the tip, sized by the whole load
    tip[:6] = perturbation(verdict, w if sv.n_load == 6 else equivalent_wrench(sv.col.layout, w), S)
    for dw in (tip, -tip):
        there = continuation(_StableBranch(sv, np.zeros(sv.n_load)), w + dw, z_unloaded, "newton", it, found)
        it = there.iterations
        if not there.success:
            continue
        back = continuation(_StableBranch(sv, w + dw), -dw, there.z, "newton", it, found)
        it = back.iterations
        if back.success and sv.resolution(back.z, w)[0]:
            return Outcome(back.z, True, Status.SUCCESS_STABILISED,
                           f"stable equilibrium by continuation along a symmetry-breaking perturbation; {found}",
                           it, "continuation")
    return Outcome(out.z * np.nan, False, Status.UNSTABLE, f"only an unstable equilibrium was found; {found}", it,
                   out.solver)
