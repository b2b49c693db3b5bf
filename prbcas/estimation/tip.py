"""Tip wrench from a measured tip pose [x, y, θ] with its covariance (electromagnetic tracker, camera).

Three observations for three unknowns: the weighted least-squares problem of :mod:`.shape` becomes
the square system tip(z(w)) = tip_obs, solved by the same damped Gauss-Newton iteration (here
Newton's method, :mod:`.gauss_newton`) with the same continuation from the unloaded shape. The
residual is whitened by the Cholesky factor of the pose covariance Σ = L Lᵀ, r = L⁻¹(tip_obs − tip),
so the estimate's covariance is J⁻¹ Σ J⁻ᵀ with J = d tip/dw along the equilibrium, the Cramér-Rao
bound of a tip sensor. The rule of :mod:`.prior` applies as for the other estimators: when the pose
does not resolve every component within the load range (a straight member's axial force), the
estimate is the MAP one with the Gaussian prior over the load range and its posterior covariance.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from ..planar.chain import PRBModel, chain_functions
from .gauss_newton import fit_by_rule
from .observations import SIGMA_MAX, SIGMA_MIN, as_array
from .prior import check_load_range, resolved, rule_note
from .prior import covariance as estimate_covariance
from .result import WrenchEstimate
from .shape import ContinuumEstimator, check_guess


@dataclasses.dataclass(frozen=True)
class _TipObservation:
    """The measured pose and the whitening factor, shaped like :class:`Observations` for the fit."""

    pose: np.ndarray
    L_inv: np.ndarray
    noise_given: bool = True
    points: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2)))
    point_s: None = None


class TipEstimator(ContinuumEstimator):
    """:class:`ContinuumEstimator` with the tip pose as the only observation."""

    def __init__(self, beam, mesh=None):
        super().__init__(beam, mesh)
        z = self.col.z_sym
        tip = self.col.tip(z)
        self._tip = ca.Function("tip_and_jacobian", [z], [tip, ca.jacobian(tip, z)])

    def linearise(self, obs, sol, point_s=None):
        tip, Jz = (np.asarray(v) for v in self._tip(sol.z))
        H, Gw = (np.asarray(v) for v in self._equilibrium(sol.z, sol.wrench))
        dtip_dw = Jz @ -np.linalg.solve(H, Gw)
        return obs.L_inv @ (obs.pose - tip.ravel()), obs.L_inv @ dtip_dw, np.zeros(0)


def estimate_wrench_from_tip(beam, tip_pose, covariance, *, method="continuum", model=None, guess=None, mesh=None,
                             load_range=None):
    """Estimate the tip wrench from a measured tip pose with its covariance.

    Parameters
    ----------
    beam : Beam
    tip_pose : array_like (3,)
        Measured [x(S), y(S), θ(S)] (mm, mm, rad) in the base frame.
    covariance : array_like (3, 3) or (3,)
        Covariance of the pose measurement (mm², rad²), or its diagonal; symmetric positive definite.
    method : {"continuum", "prb"}
        The continuum model, or the PRB chain's equilibrium K(φ − φ0) = J(φ)ᵀw with ``model``
        (tip(φ(w)) = pose solved for w by Newton, dtip/dw = J (K − ∂(Jᵀw)/∂φ)⁻¹ Jᵀ).
    model : PRBModel, optional
        Required with ``method="prb"``.
    guess : array_like (3,), optional
        Starting wrench (default zero: continuation from the unloaded shape).
    mesh : Mesh, optional
    load_range : array_like (3,), optional
        The load range of the rule of :mod:`.prior` (N, N, N·mm); default π²/4·(EI/S², EI/S², EI/S)
        (for ``method="prb"``, the chain's natural scales).

    Returns
    -------
    WrenchEstimate
        ``method == "tip"`` (continuum) or ``"tip-prb"``; ``.covariance`` = J⁻¹ Σ J⁻ᵀ, or the
        posterior covariance when ``.prior`` is set.
    """
    pose = as_array(tip_pose, "tip_pose", "of shape (3,)").ravel()
    if pose.shape != (3,):
        raise ValueError(f"tip_pose must be [x, y, theta] (3 values), got shape {pose.shape}")
    C = as_array(covariance, "covariance", "of shape (3, 3) or (3,)")
    if C.shape == (3,):
        C = np.diag(C)
    if C.shape != (3, 3) or not np.allclose(C, C.T, rtol=1e-12, atol=0):
        raise ValueError(f"covariance must be a symmetric 3×3 matrix or a diagonal of 3, got shape {C.shape}")
    try:
        L = np.linalg.cholesky(C)
    except np.linalg.LinAlgError:
        raise ValueError("covariance must be positive definite") from None
    lam = np.linalg.eigvalsh(C)
    if lam[0] < SIGMA_MIN**2 or lam[-1] > SIGMA_MAX**2:
        raise ValueError(f"covariance eigenvalues {lam[0]:g} … {lam[-1]:g} must lie in [{SIGMA_MIN**2:g}, "
                         f"{SIGMA_MAX**2:g}] (standard deviations in [{SIGMA_MIN:g}, {SIGMA_MAX:g}]): beyond, the "
                         "covariance of the estimate would not be a normal floating-point number")
    obs = _TipObservation(pose, np.linalg.inv(L))
    w0 = check_guess(guess)
    if method == "prb":
        if not isinstance(model, PRBModel):
            raise ValueError("method='prb' needs a fitted PRBModel as model")
        return _prb_tip(model, obs, w0, load_range)
    if method != "continuum":
        raise ValueError(f"method must be 'continuum' or 'prb', got {method!r}")
    est = TipEstimator(beam, mesh).fit(obs, w0, load_range=load_range)  # tip Functions are small: not cached
    return dataclasses.replace(est, method="tip", arc_lengths=None)


@dataclasses.dataclass
class _ChainState:
    """A chain equilibrium as the state of :func:`.gauss_newton.gauss_newton`."""

    eq: object
    wrench: np.ndarray
    success: bool
    status: object
    message: str = "the chain's equilibrium did not solve"


class _ChainTipProblem:
    """tip(φ(w)) = pose over the chain's equilibrium K(φ − φ0) = J(φ)ᵀw, as a Gauss-Newton problem."""

    def __init__(self, model: PRBModel, obs: _TipObservation):
        from .prb import wrench_scales_of_chain

        self.model, self.obs = model, obs
        self.fns, self.par = chain_functions(model.dof), model.parameters
        self.scales = wrench_scales_of_chain(model)

    def solve(self, w, state):
        eq = self.model.equilibrium(w, guess=None if state is None else state.eq.phi)
        return _ChainState(eq, np.asarray(w, dtype=float), bool(eq.success), eq.status)

    def linearise(self, state, aux):
        eq = state.eq
        J = np.asarray(self.fns["jacobian"](eq.phi, self.par))
        A = np.asarray(self.fns["residual_jacobian"](eq.phi, state.wrench, self.par))  # K − ∂(Jᵀw)/∂φ
        L_inv = self.obs.L_inv
        return L_inv @ (self.obs.pose - eq.tip), L_inv @ (J @ np.linalg.solve(A, J.T)), None


def _prb_tip(model: PRBModel, obs: _TipObservation, w, load_range, max_iter: int = 50) -> WrenchEstimate:
    """Gauss-Newton (Newton: square system) on L⁻¹(pose − tip(φ(w))) = 0 by the rule of :mod:`.prior`."""
    problem = _ChainTipProblem(model, obs)
    R = check_load_range(load_range, problem.scales)
    fit, prior = fit_by_rule(problem, w, R, 1.0, max_iter)
    if fit.state is None:
        return WrenchEstimate(np.asarray(w, float), np.full((3, 3), np.nan), np.nan, False, fit.code, 0,
                              np.zeros(3, bool), "tip-prb", message=fit.status, load_range=R)
    cov = estimate_covariance(fit.J, problem.scales, prior)
    observable = resolved(np.sqrt(np.diag(cov)), R)
    r = fit.r
    return WrenchEstimate(fit.w, cov, float(np.sqrt(r @ r / 3)), fit.ok, fit.code, fit.iterations, observable,
                          "tip-prb", None, False, fit.state.eq.phi,
                          message=fit.status + rule_note(prior, observable, R), prior=prior, load_range=R)
