"""The fast estimator: a fitted PRB chain fitted to the observed points, then the wrench from its springs.

Two stages, both small and smooth, so that a fixed sensor layout freezes into one CasADi Function
(and C code) a controller can call:

1. **chain fit**: the joint angles φ̂ (and the chord length of each segment, a nuisance parameter:
   Algorithm 2 puts the joints *on* the curve, so a segment's chord is shorter than its arc l_i)
   minimising Σ_i |(p_i − p̂(s_i; φ, c))/σ_i|², with p̂(s) the point at the fraction (s − s_i)/l_i of
   segment i's chord, direction θ̂_i = φ_1 + … + φ_i (Eq. 5); Gauss-Newton from (φ0, l). With one
   marker at the end of each segment this is exactly the inverse kinematics of Eq. (10);
2. **wrench**: the least-squares solution of the chain's equilibrium K(φ̂ − φ0) = J(φ̂)ᵀw (Eq. 7),
   ŵ = (J Jᵀ)⁻¹ J K (φ̂ − φ0), exact for n = 3 (J square) and the 2-norm fit for n > 3, as
   :meth:`PRBModel.estimate_wrench`.

The data-only covariance is the delta method, C0 = G Σ Gᵀ with G = dŵ/dy by CasADi AD of the two
stages (the chain fit differentiated through its optimality condition, exact at the fitted φ̂). It
describes the noise of this estimator, not its bias: the chain is an approximation of the member, so
its estimate has a model error that no noise level removes (the study measures both). What is
reported follows the rule of :mod:`.prior`, as for the continuum estimator: (ŵ, C0) when the data
resolve every component within the load range, otherwise the MAP combination of ŵ ~ N(w, C0) with
the prior N(0, diag(R)²) (:func:`.prior.combine_with_prior`) and its posterior covariance. No
component is held. The exported C function (:func:`export_estimator`) evaluates the same rule.

Points with known arc lengths only: a chain has no curvature to compare with a fibre's, and no
continuous arc length along which to project a point of unknown s without the continuum model.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..core.status import Status
from ..planar.chain import PRBModel, chain_functions
from .observations import Observations, check_sigma
from .prior import check_load_range, combine_with_prior, prior_of, resolved, rule_note
from .result import RCOND, WrenchEstimate, misfit_note

#: Gauss-Newton iterations of the chain fit unrolled into the exported Function.
EXPORT_ITERATIONS = 8
#: Chain fit converged when the joint-angle step is below this (rad).
PHI_TOL = 1e-13


def chain_points(model: PRBModel, phi, chords, s: np.ndarray):
    """Points (2×m, SX/MX) at arc lengths ``s`` on the chain's polyline with chord lengths ``chords``.

    Segment i starts at joint i with direction θ̂_i = φ_1 + … + φ_i (Eq. 5); a point at arc length s
    in segment i (arc lengths l_i of the model) sits at the fraction (s − s_i)/l_i of its chord c_i.
    The chords are fitted with the angles: Algorithm 2 places the joints *on* the continuum curve and
    takes only the chord directions (Eq. 10), so the chord lengths (shorter than the arcs l_i) are
    nuisance parameters of the fit; with one point per joint the fit is exactly that inverse kinematics.
    """
    n = model.dof
    theta = ca.cumsum(phi)
    starts = model.base_length + np.concatenate([[0.0], np.cumsum(model.lengths)[:-1]])
    joints = [ca.DM([model.base_length, 0.0])]
    for i in range(n - 1):
        joints.append(joints[-1] + chords[i] * ca.vertcat(ca.cos(theta[i]), ca.sin(theta[i])))
    cols = []
    for si in np.asarray(s, float):
        if si <= model.base_length:
            cols.append(ca.DM([si, 0.0]))
            continue
        i = int(np.clip(np.searchsorted(starts, si, side="right") - 1, 0, n - 1))
        frac = (si - starts[i]) / model.lengths[i]
        cols.append(joints[i] + frac * chords[i] * ca.vertcat(ca.cos(theta[i]), ca.sin(theta[i])))
    return ca.horzcat(*cols)


class PRBEstimator:
    """The two-stage PRB estimator for one fitted model and one layout of point sensors (s known).

    Parameters
    ----------
    model : PRBModel
    point_s : array_like (m,)
        Arc lengths of the observed points (mm).
    sigma : float or array_like (m,), optional
        Point noise (mm) weighting the chain fit. None: unit weights, and the noise level is
        estimated from the fit residual (possible with more markers than one per segment).
    load_range : array_like (3,), optional
        The load range R of the rule of :mod:`.prior` (N, N, N·mm); default π²/4 times the chain's
        natural wrench scales (:func:`wrench_scales_of_chain`).

    Attributes
    ----------
    function : casadi.Function
        ``prb_wrench_estimator(y) → (w, phi, step)``: observations y = [x_1..x_m, y_1..y_m] (mm) →
        wrench (3) by the rule of :mod:`.prior`, fitted joint angles (n) and the size of the last
        Gauss-Newton step (rad), with :data:`EXPORT_ITERATIONS` iterations from φ0: what
        :func:`export_estimator` writes as C. With one marker at the end of each segment
        (``at_joints``) the chain fit is the closed-form inverse kinematics of Eq. (10) and ``step`` is 0.
    function_full : casadi.Function
        ``prb_wrench_estimator_full(y) → (w, phi, step, cov, observable, prior, w_data)``: the same with
        the covariance (3×3), the resolved flags (1/0), whether the prior was used (1/0) and the
        data-only estimate.
    """

    def __init__(self, model: PRBModel, point_s, sigma=None, load_range=None):
        if not isinstance(model, PRBModel):
            raise ValueError(f"method='prb' needs a fitted PRBModel as model, got {type(model).__name__}")
        self.model = model
        self.q0 = np.concatenate([model.phi0, model.lengths])  # start: no-load angles, chords = arcs
        self.point_s = np.asarray(point_s, dtype=float).ravel()
        m, n = self.point_s.size, model.dof
        starts = model.base_length + np.concatenate([[0.0], np.cumsum(model.lengths)])
        tol = 1e-9 * model.total_length  # a point at a joint ends the segment before it
        inside = self.point_s[self.point_s > model.base_length + tol]
        seen = np.unique(np.clip(np.searchsorted(starts, inside - tol, side="left") - 1, 0, n - 1))
        if seen.size < n:
            raise ValueError(f"the PRB chain fit needs a point sensor in every one of the {n} segments "
                             f"(arc lengths ({', '.join(f'{v:g}' for v in starts[1:])}] mm); "
                             f"segments {sorted(set(range(1, n + 1)) - set((seen + 1).tolist()))} have none")
        self.noise_given = sigma is not None
        sig = np.ones(m) if sigma is None else check_sigma(sigma, m, "sigma")
        self.sigma = np.concatenate([sig, sig])
        self.scales = wrench_scales_of_chain(model)
        self.load_range = check_load_range(load_range, self.scales)
        q = ca.SX.sym("q", 2 * n)  # [φ (n), chord lengths (n)]
        phi = q[:n]
        y = ca.SX.sym("y", 2 * m)
        pts = chain_points(model, phi, q[n:], self.point_s)
        pred = ca.vertcat(pts[0, :].T, pts[1, :].T)
        res = (y - pred) / ca.DM(self.sigma)
        A = ca.jacobian(res, q)
        self._normal = ca.Function("prb_fit_normal", [q, y], [ca.mtimes(A.T, A), ca.mtimes(A.T, res)])
        grad = ca.gradient(0.5 * ca.dot(res, res), q)
        # Implicit derivative of the fitted angles: dq̂/dy = −(∂²Φ/∂q²)⁻¹ ∂²Φ/∂q∂y.
        self._fit_hessians = ca.Function("prb_fit_hessians", [q, y], [ca.jacobian(grad, q), ca.jacobian(grad, y)])
        dq_dy = -ca.solve(ca.jacobian(grad, q), ca.jacobian(grad, y))
        self._dphi_dy = ca.Function("prb_fit_sensitivity", [q, y], [dq_dy[:n, :]])
        self._fit_residual = ca.Function("prb_fit_residual", [q, y], [res])
        phi = ca.SX.sym("phi", n)
        J = chain_functions(n)["jacobian"](phi, model.parameters)
        torque = ca.DM(model.stiffness) * (phi - ca.DM(model.phi0))
        w = ca.solve(ca.mtimes(J, J.T), ca.mtimes(J, torque))  # least squares of Jᵀw = K(φ − φ0)
        self._wrench = ca.Function("prb_wrench", [phi], [w, ca.jacobian(w, phi), J])
        # One marker at the end of each segment: the fit is exact and in closed form, the inverse
        # kinematics of Eq. (10) (atan2 of each chord), so nothing is iterated.
        self.at_joints = m == n and np.allclose(self.point_s, starts[1:], rtol=0, atol=tol)
        if self.at_joints:
            q_ik = self._inverse_kinematics(y)
            self._ik = ca.Function("prb_inverse_kinematics", [y], [q_ik])
            self._dphi_dy = ca.Function("prb_fit_sensitivity", [q, y], [ca.jacobian(q_ik[:n], y)])
        from .export import frozen_functions

        self.function, self.function_full = frozen_functions(self)

    def _inverse_kinematics(self, y):
        """[φ; chords] from markers at the segment ends: θ̂_i = atan2 of chord i, φ_i = θ̂_i − θ̂_{i−1}."""
        m = self.point_s.size
        xs = ca.vertcat(self.model.base_length, y[:m])
        ys = ca.vertcat(0, y[m:])
        dx, dy = xs[1:] - xs[:-1], ys[1:] - ys[:-1]
        theta = ca.atan2(dy, dx)
        d = theta[1:] - theta[:-1]
        phi = ca.vertcat(theta[0], ca.atan2(ca.sin(d), ca.cos(d)))  # relative angles, wrapped to (−π, π]
        return ca.vertcat(phi, ca.sqrt(dx**2 + dy**2))

    def _reduced_wrench(self, basis: np.ndarray):
        """w(φ) = B c with c the least-squares solution of Jᵀ B c = K(φ − φ0): B spans the observable wrenches."""
        phi = ca.SX.sym("phi", self.model.dof)
        J = chain_functions(self.model.dof)["jacobian"](phi, self.model.parameters)
        M = ca.mtimes(J.T, ca.DM(basis))
        torque = ca.DM(self.model.stiffness) * (phi - ca.DM(self.model.phi0))
        w = ca.mtimes(ca.DM(basis), ca.solve(ca.mtimes(M.T, M), ca.mtimes(M.T, torque)))
        return ca.Function("prb_wrench_reduced", [phi], [w, ca.jacobian(w, phi)])

    def fit_chain(self, y, max_iter: int = 50):
        """Fitted joint angles, iterations and convergence of the chain fit to observations y (2m,)."""
        if self.at_joints:
            return np.asarray(self._ik(y)).ravel(), 1, True
        q = self.q0.copy()
        for it in range(1, max_iter + 1):
            M, g = (np.asarray(v) for v in self._normal(q, y))
            step = -np.linalg.solve(M, g.ravel()) if np.isfinite(M).all() else np.full(q.size, np.nan)
            if not np.isfinite(step).all():
                return q, it, False
            q = q + step
            if np.max(np.abs(step[:self.model.dof])) <= PHI_TOL:
                return q, it, True
        return q, max_iter, False

    def data_estimate(self, q, y, noise_given: bool):
        """The two-stage estimate at the fitted q: (w0, C0, informed rows, σ̂ factor or None, dof, residual).

        ``informed`` spans the wrench directions J(φ̂) determines (rank); w0 and C0 are zero along
        the others. C0 is inf when no noise level was given and no marker is redundant.
        """
        n = self.model.dof
        phi = q[:n]
        w0, dw_dphi, J = (np.asarray(v) for v in self._wrench(phi))
        D = self.scales
        sv, Vt = np.linalg.svd((J * D[:, None]).T)[1:]
        informed = Vt[sv > RCOND * sv[0]] if np.isfinite(sv).all() and sv[0] > 0 else np.zeros((0, 3))
        if informed.shape[0] < 3:  # least squares for the informed directions only, zero along the others
            w_fn = self._reduced_wrench(D[:, None] * informed.T) if informed.shape[0] else None
            w0, dw_dphi = ((np.asarray(v) for v in w_fn(phi)) if w_fn is not None
                           else (np.zeros(3), np.zeros((3, n))))
        res = np.asarray(self._fit_residual(q, y)).ravel()
        dof = res.size - 2 * n
        factor = None
        if not noise_given and dof > 0:
            factor = float(np.sqrt(res @ res / dof))  # σ̂² = RSS/(2m − 2n) in units of the weights
        G = dw_dphi @ np.asarray(self._dphi_dy(q, y))
        if not noise_given and factor is None:
            C0 = np.full((3, 3), np.inf)
        else:
            sigma = self.sigma * (1.0 if factor is None else factor)
            C0 = (G * sigma[None, :] ** 2) @ G.T
        return w0.ravel(), C0, informed, factor, dof, res

    def estimate(self, y, noise_given: bool | None = None, load_range=None) -> WrenchEstimate:
        """The wrench from observations y = [x (m), y (m)] by the rule of :mod:`.prior`.

        ``noise_given`` (default: whether ``sigma`` was given) says whether the weights are the noise
        level; ``load_range`` overrides the estimator's.
        """
        noise_given = self.noise_given if noise_given is None else bool(noise_given)
        R = self.load_range if load_range is None else check_load_range(load_range, self.scales)
        y = np.asarray(y, dtype=float).ravel()
        q, it, ok = self.fit_chain(y)
        w0, C0, informed, factor, dof, res = self.data_estimate(q, y, noise_given)
        unknown_noise = not noise_given and factor is None  # an exact fit leaves nothing to estimate σ from
        prior = None
        null = _orthogonal_complement(informed)
        data_cov = C0.copy()
        moved = (null ** 2).sum(axis=0) >= 0.1
        data_cov[moved, :] = np.nan
        data_cov[:, moved] = np.nan
        data_cov[moved, moved] = np.inf
        if unknown_noise:
            w, cov = w0, np.full((3, 3), np.inf)
        elif resolved(np.sqrt(np.diag(data_cov)), R).all():
            w, cov = w0, C0
        else:
            prior = prior_of(R)
            w, cov = combine_with_prior(w0, C0, R, self.scales, informed)
        observable = resolved(np.sqrt(np.diag(cov)), R)
        scale = 1.0 if factor is None else factor
        residual = float(np.sqrt(res @ res / res.size)) / scale if res.size else np.nan
        status = ("chain fit converged" if ok else "chain fit did not converge") + f" in {it} iterations"
        if unknown_noise:
            status += "; no noise level given and no redundant marker: covariance unknown (inf)"
        else:
            status += rule_note(prior, observable, R)
        if noise_given:
            status += misfit_note(float(res @ res), dof)
        sigma_hat = None if factor is None else factor * float(self.sigma[0])
        success = bool(ok and np.isfinite(w).all())
        return WrenchEstimate(np.asarray(w, float), cov, residual, success,
                              Status.SUCCESS if success else Status.MAX_ITERATIONS, it, observable, "prb",
                              self.point_s.copy(), not noise_given, q[:self.model.dof], message=status,
                              prior=prior, load_range=R, sigma_hat=sigma_hat)


def _orthogonal_complement(basis: np.ndarray) -> np.ndarray:
    """Rows spanning the complement in R³ of the rows of ``basis`` (k×3, orthonormal)."""
    if basis.shape[0] == 0:
        return np.eye(3)
    _, s, Vt = np.linalg.svd(basis)
    return Vt[basis.shape[0]:]


def wrench_scales_of_chain(model: PRBModel) -> np.ndarray:
    """Natural wrench scales of a chain: (k̄/L², k̄/L², k̄/L) with k̄ the mean joint stiffness·l."""
    L = model.total_length
    EI = float(np.mean(model.stiffness * model.lengths))
    return np.array([EI / L**2, EI / L**2, EI / L])


def estimate_prb(model, obs: Observations, beam=None, load_range=None) -> WrenchEstimate:
    """``method="prb"`` of :func:`prbcas.estimate_wrench_from_shape`."""
    if model is None:
        raise ValueError("method='prb' needs a fitted PRB model: model=prbcas.fit_prb(beam, loads, dof=n)")
    if len(obs.curvatures) or obs.point_s is None or not len(obs.points):
        raise ValueError("method='prb' estimates from points with known arc lengths s only; use "
                         "method='continuum' for curvatures or points of unknown s")
    if beam is not None and abs(model.total_length - beam.length) > 1e-6 * beam.length:
        raise ValueError(f"the model's length {model.total_length:g} mm differs from the member's {beam.length:g} mm")
    est = PRBEstimator(model, obs.point_s, obs.sigma, load_range=load_range)
    return est.estimate(obs.vector(), noise_given=obs.noise_given)


def export_estimator(model: PRBModel, point_s, out_dir, sigma=None, name: str = "prb_wrench_estimator",
                     load_range=None) -> dict:
    """Write the frozen PRB estimator of a sensor layout as CasADi and C: see :func:`.export.export_estimator`."""
    from .export import export_estimator as _export

    return _export(model, point_s, out_dir, sigma=sigma, name=name, load_range=load_range)
