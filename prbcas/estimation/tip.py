"""Tip wrench from a measured tip pose [x, y, θ] with its covariance (electromagnetic tracker, camera).

Three observations for three unknowns: the weighted least-squares problem of :mod:`.shape` becomes
the square system tip(z(w)) = tip_obs, solved by the same damped Gauss-Newton iteration (here
Newton's method) with the same continuation from the unloaded shape. The residual is whitened by the
Cholesky factor of the pose covariance Σ = L Lᵀ, r = L⁻¹(tip_obs − tip), so the estimate's covariance
is J⁻¹ Σ J⁻ᵀ with J = d tip/dw along the equilibrium, the Cramér-Rao bound of a tip sensor.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from ..core.status import Status
from ..planar.chain import PRBModel, chain_functions
from .observations import as_array
from .result import UNOBSERVABLE_STD, WrenchEstimate, normal_matrix_inverse, unobservable_note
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


def estimate_wrench_from_tip(beam, tip_pose, covariance, *, method="continuum", model=None, guess=None, mesh=None):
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

    Returns
    -------
    WrenchEstimate
        ``method == "tip"`` (continuum) or ``"tip-prb"``; ``.covariance`` = J⁻¹ Σ J⁻ᵀ.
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
    obs = _TipObservation(pose, np.linalg.inv(L))
    w0 = check_guess(guess)
    if method == "prb":
        if not isinstance(model, PRBModel):
            raise ValueError("method='prb' needs a fitted PRBModel as model")
        return _prb_tip(model, obs, w0)
    if method != "continuum":
        raise ValueError(f"method must be 'continuum' or 'prb', got {method!r}")
    est = TipEstimator(beam, mesh).fit(obs, w0)  # tip Functions are small: not cached
    return dataclasses.replace(est, method="tip", arc_lengths=None)


def _prb_tip(model: PRBModel, obs: _TipObservation, w, max_iter: int = 50) -> WrenchEstimate:
    """Newton on L⁻¹(pose − tip(φ(w))) = 0 over the chain's equilibrium, with step halving."""
    from .prb import wrench_scales_of_chain

    fns, par = chain_functions(model.dof), model.parameters
    scales = wrench_scales_of_chain(model)

    def linearise(w, guess):
        eq = model.equilibrium(w, guess=guess)
        if not eq.success:
            return None
        J = np.asarray(fns["jacobian"](eq.phi, par))
        A = np.asarray(fns["residual_jacobian"](eq.phi, w, par))  # K − ∂(Jᵀw)/∂φ
        return eq, obs.L_inv @ (obs.pose - eq.tip), obs.L_inv @ (J @ np.linalg.solve(A, J.T))

    lin = linearise(w, None)
    if lin is None:
        return WrenchEstimate(w, np.full((3, 3), np.nan), np.nan, False, Status.SOLVER_ERROR, 0, np.zeros(3, bool),
                              "tip-prb", message="the chain's equilibrium did not solve at the starting wrench")
    eq, r, Jw = lin
    ok, code, status, it = False, Status.MAX_ITERATIONS, f"max_iter ({max_iter}) reached", 0
    for it in range(1, max_iter + 1):
        step = normal_matrix_inverse(Jw, scales, UNOBSERVABLE_STD)[2](r)
        size = float(np.max(np.abs(step / scales)))
        if size <= 1e-11:
            ok, code, status = True, Status.SUCCESS, f"converged in {it - 1} Newton iterations"
            break
        alpha = min(1.0, 0.5 / size)
        while alpha > 1e-8:
            trial = linearise(w + alpha * step, eq.phi)
            if trial is not None and trial[1] @ trial[1] <= (r @ r) * (1 + 1e-12) + 1e-300:
                break
            alpha *= 0.5
        else:
            code, status = Status.RESIDUAL_TOO_LARGE, "line search failed"
            break
        w = w + alpha * step
        eq, r, Jw = trial
    cov, observable, _ = normal_matrix_inverse(Jw, scales, UNOBSERVABLE_STD)
    return WrenchEstimate(w, cov, float(np.sqrt(r @ r / 3)), ok, code, it, observable, "tip-prb", None, False,
                          eq.phi, message=status + unobservable_note(observable))
