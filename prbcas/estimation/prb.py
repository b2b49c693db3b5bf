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

The covariance is the delta method, G Σ Gᵀ with G = dŵ/dy by CasADi AD of the two stages (the chain
fit differentiated through its optimality condition, exact at the fitted φ̂). It describes the
noise of this estimator, not its bias: the chain is an approximation of the member, so its estimate
has a model error that no noise level removes (the study measures both). Directions of the wrench
with a standard deviation above :data:`.result.UNOBSERVABLE_STD` natural scales are held at zero and
flagged, as in the continuum estimator.

Points with known arc lengths only: a chain has no curvature to compare with a fibre's, and no
continuous arc length along which to project a point of unknown s without the continuum model.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..core.status import Status
from ..planar.chain import PRBModel, chain_functions
from .observations import Observations
from .result import RCOND, UNOBSERVABLE_STD, WrenchEstimate, misfit_note, unobservable_note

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
        Point noise (mm) weighting the chain fit (default 1: unweighted).

    Attributes
    ----------
    function : casadi.Function
        ``prb_wrench_estimator(y) → (w, phi, step)``: observations y = [x_1..x_m, y_1..y_m] (mm) →
        wrench (3), fitted joint angles (n) and the size of the last Gauss-Newton step (rad), with
        :data:`EXPORT_ITERATIONS` iterations from φ0: what :func:`export_estimator` writes as C.
        With one marker at the end of each segment (``at_joints``) the chain fit is the closed-form
        inverse kinematics of Eq. (10) and ``step`` is 0.
    """

    def __init__(self, model: PRBModel, point_s, sigma=None):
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
        sig = np.ones(m) if sigma is None else np.broadcast_to(np.asarray(sigma, float), (m,))
        self.sigma = np.concatenate([sig, sig])
        q = ca.SX.sym("q", 2 * n)  # [φ (n), chord lengths (n)]
        phi = q[:n]
        y = ca.SX.sym("y", 2 * m)
        pts = chain_points(model, phi, q[n:], self.point_s)
        pred = ca.vertcat(pts[0, :].T, pts[1, :].T)
        res = (y - pred) / ca.DM(self.sigma)
        A = ca.jacobian(res, q)
        normal = ca.Function("prb_fit_normal", [q, y], [ca.mtimes(A.T, A), ca.mtimes(A.T, res)])
        self._normal = normal
        cost = 0.5 * ca.dot(res, res)
        grad = ca.gradient(cost, q)
        # Implicit derivative of the fitted angles: dq̂/dy = −(∂²Φ/∂q²)⁻¹ ∂²Φ/∂q∂y.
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
            self.function = ca.Function("prb_wrench_estimator", [y], [self._wrench(q_ik[:n])[0], q_ik[:n], 0],
                                        ["y"], ["w", "phi", "step"])
            return
        # Otherwise, the frozen estimator: unrolled Gauss-Newton from the no-load angles, then the wrench.
        # MX with a QR solve per step keeps the generated C small (an SX solve expands O(n³) terms).
        y_mx = ca.MX.sym("y", 2 * m)
        q_k, last = ca.MX(ca.DM(self.q0)), None
        for _ in range(EXPORT_ITERATIONS):
            M, g = normal(q_k, y_mx)
            last = -ca.solve(M, g, "qr")
            q_k = q_k + last
        self.function = ca.Function("prb_wrench_estimator", [y_mx],
                                    [self._wrench(q_k[:n])[0], q_k[:n], ca.norm_inf(last)],
                                    ["y"], ["w", "phi", "step"])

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

    def estimate(self, y, noise_given: bool = True) -> WrenchEstimate:
        """The wrench from observations y = [x (m), y (m)] with the delta-method covariance."""
        y = np.asarray(y, dtype=float).ravel()
        q, it, ok = self.fit_chain(y)
        phi = q[:self.model.dof]
        w, dw_dphi, J = (np.asarray(v) for v in self._wrench(phi))
        w = w.ravel()
        dphi_dy = np.asarray(self._dphi_dy(q, y))
        D = wrench_scales_of_chain(self.model)
        res = np.asarray(self._fit_residual(q, y)).ravel()
        dof = res.size - 2 * self.model.dof
        sigma = self.sigma
        unknown_noise = not noise_given and dof <= 0  # an exact fit leaves nothing to estimate σ from
        if not noise_given and dof > 0:
            sigma = sigma * np.sqrt(float(res @ res) / dof)  # σ̂² = RSS/(m − 2n) in units of the weights
        # Directions of the wrench kept: those J determines (rank) and whose std is within
        # UNOBSERVABLE_STD natural scales (the rule of .result, as for the continuum estimator).
        sv, Vt = np.linalg.svd((J * D[:, None]).T)[1:]
        basis = Vt[sv > RCOND * sv[0]]
        if basis.shape[0] == 3 and not unknown_noise:
            G = dw_dphi @ dphi_dy
            Cs = ((G * sigma[None, :] ** 2) @ G.T) / np.outer(D, D)
            lam, V = np.linalg.eigh(Cs)
            basis = V[:, np.sqrt(np.maximum(lam, 0.0)) <= UNOBSERVABLE_STD].T
        dropped = _orthogonal_complement(basis)
        observable = (dropped ** 2).sum(axis=0) < 0.1
        if basis.shape[0] < 3:  # least squares for the kept directions only, the others held at zero
            w_fn = self._reduced_wrench(D[:, None] * basis.T) if basis.shape[0] else None
            w, dw_dphi = ((np.asarray(v) for v in w_fn(phi)) if w_fn is not None
                          else (np.zeros(3), np.zeros((3, self.model.dof))))
            w = w.ravel()
        G = dw_dphi @ dphi_dy
        cov = (G * sigma[None, :] ** 2) @ G.T if not unknown_noise else np.full((3, 3), np.inf)
        cov[~observable, :] = np.nan
        cov[:, ~observable] = np.nan
        cov[~observable, ~observable] = np.inf
        residual = float(np.sqrt(res @ res / res.size)) * (float(self.sigma[0] / sigma[0]) if res.size else 1.0)
        status = ("chain fit converged" if ok else "chain fit did not converge") + f" in {it} iterations"
        if unknown_noise:
            status += "; no noise level given and no redundant marker: covariance unknown (inf)"
        if noise_given:
            status += misfit_note(float(res @ res), dof)
        success = bool(ok and np.isfinite(w).all())
        return WrenchEstimate(w, cov, residual, success, Status.SUCCESS if success else Status.MAX_ITERATIONS,
                              it, observable, "prb", self.point_s.copy(), not noise_given, phi,
                              message=status + unobservable_note(observable))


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


def estimate_prb(model, obs: Observations, beam=None) -> WrenchEstimate:
    """``method="prb"`` of :func:`prbcas.estimate_wrench_from_shape`."""
    if model is None:
        raise ValueError("method='prb' needs a fitted PRB model: model=prbcas.fit_prb(beam, loads, dof=n)")
    if len(obs.curvatures) or obs.point_s is None or not len(obs.points):
        raise ValueError("method='prb' estimates from points with known arc lengths s only; use "
                         "method='continuum' for curvatures or points of unknown s")
    if beam is not None and abs(model.total_length - beam.length) > 1e-6 * beam.length:
        raise ValueError(f"the model's length {model.total_length:g} mm differs from the member's {beam.length:g} mm")
    est = PRBEstimator(model, obs.point_s, obs.sigma)
    return est.estimate(obs.vector(), noise_given=obs.noise_given)


def export_estimator(model: PRBModel, point_s, out_dir, sigma=None, name: str = "prb_wrench_estimator") -> dict:
    """Write the frozen PRB estimator of a sensor layout as ``NAME.casadi`` and C code ``NAME.c``/``.h``.

    The C function takes y = [x_1..x_m, y_1..y_m] (mm) and returns w (3), φ (n) and the last chain-fit
    step (rad; check it is small) with :data:`EXPORT_ITERATIONS` Gauss-Newton iterations from φ0.
    The frozen function solves for all three components: it has no unobservable-direction rule, so
    check offline with :meth:`PRBEstimator.estimate` that ``.observable`` is all true for the layout,
    the noise and the loads the controller will see. Returns the paths written.
    """
    from pathlib import Path

    est = PRBEstimator(model, point_s, sigma)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    y = ca.MX.sym("y", 2 * est.point_s.size)
    f = ca.Function(name, [y], est.function.call([y]), ["y"], ["w", "phi", "step"])
    paths = {"casadi": out / f"{name}.casadi"}
    f.save(str(paths["casadi"]))
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": True})
    gen.add(f)
    gen.generate(str(out) + "/")
    paths["c"], paths["h"] = out / f"{name}.c", out / f"{name}.h"
    return {k: str(v) for k, v in paths.items()}
