"""Tip wrench from an observed shape: weighted least squares on the continuum model.

The unknowns are the wrench w = [fx, fy, m] of the collocation problem of Eq. (3)/(9); the shape
z(w) is the solution of the collocation equations ∇Π_h(z; w) = 0. The estimate minimises

    Φ(w) = Σ_i ((y_i − ŷ_i(z(w), w)) / σ_i)²

over the observations y (points and/or curvatures, :mod:`.sensors`) by Gauss-Newton
(:mod:`.gauss_newton`): the Jacobian dŷ/dw comes from the implicit-function theorem on the
collocation equations (exact, by CasADi AD), each step re-solves the shape warm-started from the
previous one (:func:`prbcas.solve_beam`, Newton with IPOPT and load continuation as fallbacks), so
the iteration is a continuation from the unloaded shape towards the fitted one; a step that does not
lower Φ or whose shape fails is halved. All three components are estimated, none is held: by the
rule of :mod:`.prior`, the maximum-likelihood estimate when the data resolve every component within
the load range, otherwise the MAP estimate with the Gaussian prior over the load range, which says so.

Points with unknown arc lengths: s_i are unknowns too. For fixed w the best s_i is the foot of the
normal from the point to the curve, and eliminating s_i from the normal equations leaves only the
normal component n_iᵀ(p_i − p(s_i)) as residual, with Jacobian n_iᵀ ∂p/∂w (variable projection).
Its covariance is the Schur complement of the joint (w, s) problem, i.e. exactly the Cramér-Rao bound
with the arc lengths as nuisance parameters.
"""

from __future__ import annotations

import dataclasses
import weakref

import numpy as np

from ..core.checks import real_array
from ..planar.collocation import discretise
from ..planar.solve import solve_beam
from .gauss_newton import MAX_ITER, Fit, fit_by_rule, fit_noise_unknown
from .observations import Observations
from .prior import check_load_range, covariance, resolved, rule_note
from .result import WrenchEstimate, misfit_note, wrench_scales
from .sensors import MeasurementModel, MovingPointModel, equilibrium_sensitivity

_METHODS = ("continuum", "prb")

#: One ContinuumEstimator per (beam, mesh), dropped with the beam: its CasADi Functions are built once,
#: so repeated calls of estimate_wrench_from_shape cost only the fit (results do not depend on it).
_ESTIMATORS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def continuum_estimator(beam, mesh=None) -> ContinuumEstimator:
    """The cached :class:`ContinuumEstimator` of ``(beam, mesh)``."""
    per_beam = _ESTIMATORS.setdefault(beam, {})
    est = per_beam.get(mesh)
    if est is None:
        est = per_beam[mesh] = ContinuumEstimator(beam, mesh)
    return est


def estimate_wrench_from_shape(beam, points=None, s=None, sigma=None, *, curvatures=None, curvature_s=None,
                               sigma_curvature=None, method="continuum", model=None, guess=None, mesh=None,
                               load_range=None):
    """Estimate the tip wrench of a member from observed centreline points and/or curvatures.

    Parameters
    ----------
    beam : Beam
    points : array_like (m, 2), optional
        Observed centreline points [x, y] in the base frame (mm).
    s : array_like (m,), optional
        Their arc lengths (mm) if known (sensor positions); ``None``: estimated with the wrench.
    sigma : float or array_like (m,), optional
        Point noise standard deviation (mm, isotropic). ``None``: unit weights, and the noise level is
        estimated from the residual (``noise_estimated`` is then True).
    curvatures : array_like (mc,), optional
        Total curvatures θ′ (1/mm) measured at ``curvature_s`` (shape-sensing fibre).
    curvature_s : array_like (mc,), optional
    sigma_curvature : float or array_like (mc,), optional
        Curvature noise standard deviation (1/mm).
    method : {"continuum", "prb"}
        ``"continuum"``: weighted least squares on the collocation model (this module).
        ``"prb"``: the fast PRB estimator of :mod:`.prb` with the fitted ``model``.
    model : PRBModel, optional
        Required with ``method="prb"``.
    guess : array_like (3,), optional
        Starting wrench (default zero: start from the unloaded shape).
    mesh : Mesh, optional
        Collocation mesh of the continuum model (default ``Mesh()``).
    load_range : array_like (3,), optional
        The largest magnitudes of [fx, fy, m] the member carries (N, N, N·mm). It decides what the
        data resolve (std_j <= :data:`.prior.RESOLVED_FRACTION`·R_j) and, when they do not resolve
        every component, is the standard deviation of the Gaussian prior of the MAP estimate
        (:mod:`.prior`). Default: π²/4·(EI/S², EI/S², EI/S), the member's buckling-load scale.

    Returns
    -------
    WrenchEstimate
        ``.wrench``, ``.covariance`` (the Cramér-Rao bound, or the posterior covariance when
        ``.prior`` is set), ``.residual`` (weighted RMS), ``.success``, ``.status``, ``.iterations``,
        ``.observable`` (what the data resolve), ``.prior``, ``.load_range``, ``.sigma_hat``.
    """
    if method not in _METHODS:
        raise ValueError(f"method must be one of {_METHODS}, got {method!r}")
    obs = Observations.build(beam.length, points, s, sigma, curvatures, curvature_s, sigma_curvature)
    w0 = check_guess(guess)
    if method == "prb":
        from .prb import estimate_prb

        return estimate_prb(model, obs, beam=beam, load_range=load_range)
    if model is not None:
        raise ValueError("model is only used with method='prb'")
    return continuum_estimator(beam, mesh).fit(obs, w0, load_range=load_range)


def check_guess(guess) -> np.ndarray:
    if guess is None:
        return np.zeros(3)
    w = real_array(guess, "guess must be a wrench [fx, fy, m] (N, N, N·mm)").ravel()
    if w.shape != (3,) or not np.isfinite(w).all():
        raise ValueError(f"guess must be 3 finite numbers [fx, fy, m], got {guess!r}")
    return w


class ContinuumEstimator:
    """Gauss-Newton fit of the continuum model to shape observations, for one (beam, mesh).

    Measurement models are cached per sensor layout, so repeated estimates with the same sensors
    (a tracking loop, a Monte-Carlo study) build their CasADi Functions once.
    """

    def __init__(self, beam, mesh=None):
        self.beam, self.mesh = beam, mesh
        self.col = discretise(beam, mesh)
        self.scales = wrench_scales(beam)
        self._models: dict = {}
        self._equilibrium = equilibrium_sensitivity(self.col)
        self._moving: dict = {}  # MovingPointModel per number of points of unknown s

    def _model(self, point_s, curvature_s) -> MeasurementModel:
        key = (np.asarray(point_s).tobytes(), np.asarray(curvature_s).tobytes())
        m = self._models.get(key)
        if m is None:
            m = MeasurementModel(self.col, point_s, curvature_s, self._equilibrium)
            if len(self._models) >= 16:
                self._models.pop(next(iter(self._models)))
            self._models[key] = m
        return m

    def solve(self, w, guess=None):
        """The shape under ``w`` (:func:`prbcas.solve_beam`), polished by Newton steps on ∇Π_h = 0.

        solve_beam stops at its acceptance tolerance (relative residual 1e-9); the estimator
        differentiates the shape, so two more Newton steps bring z to rounding level when they help.
        """
        sol = solve_beam(self.beam, w, self.mesh, guess=guess)
        if not sol.success:
            return sol
        z, col = sol.z, self.col
        g = np.asarray(col.gradient(z, sol.wrench)).ravel()
        for _ in range(2):
            z_new = z - np.linalg.solve(np.asarray(col.hessian(z, sol.wrench)), g)
            g_new = np.asarray(col.gradient(z_new, sol.wrench)).ravel()
            if not np.max(np.abs(g_new)) < np.max(np.abs(g)):
                break
            z, g = z_new, g_new
        return dataclasses.replace(sol, z=z)

    # -- linearisation --------------------------------------------------------------------------
    def linearise(self, obs: Observations, sol, point_s=None):
        """Whitened residual r = (y − ŷ)/σ, its Jacobian J = (dŷ/dw)/σ and the point arc lengths."""
        known = obs.point_s is not None
        if known or not len(obs.points):
            ps = obs.point_s if known else np.zeros(0)
            pred, dpred, theta = self._model(ps, obs.curvature_s).evaluate(sol.z, sol.wrench)
        else:
            ps = self.project(sol.z, obs.points, point_s)
            mp = len(ps)
            moving = self._moving.get(mp)
            if moving is None:
                moving = self._moving[mp] = MovingPointModel(self.col, mp, self._equilibrium)
            pred, dpred, theta = moving.evaluate(sol.z, sol.wrench, ps)
            if len(obs.curvatures):
                pk, dk, _ = self._model(np.zeros(0), obs.curvature_s).evaluate(sol.z, sol.wrench)
                pred, dpred = np.concatenate([pred, pk]), np.vstack([dpred, dk])
        sig = obs.sigmas()
        r, J = (obs.vector() - pred) / sig, dpred / sig[:, None]
        if len(obs.points) and not known:
            r, J = self._normal_components(r, J, theta, ps, len(obs.points))
        return r, J, ps

    def _normal_components(self, r, J, theta, ps, mp):
        """Keep n_iᵀ(residual) for points whose foot lies inside (0, S); both components at the ends."""
        n = np.column_stack([-np.sin(theta), np.cos(theta)])
        inner = (ps > 0) & (ps < self.beam.length)
        rows_r, rows_J = [], []
        for i in range(mp):
            pair_r, pair_J = np.array([r[i], r[mp + i]]), np.vstack([J[i], J[mp + i]])
            if inner[i]:
                rows_r.append([n[i] @ pair_r])
                rows_J.append(n[i] @ pair_J)
            else:
                rows_r.append(pair_r)
                rows_J.extend(pair_J)
        rest_r, rest_J = r[2 * mp:], J[2 * mp:]
        r_out = np.concatenate([np.concatenate(rows_r), rest_r])
        J_out = np.vstack([np.atleast_2d(np.vstack(rows_J)), rest_J]) if rows_J else rest_J
        return r_out, J_out

    def project(self, z, points, s_prev=None, iterations=30) -> np.ndarray:
        """Arc lengths of the feet of the normals from ``points`` to the curve z (nearest foot)."""
        S = self.beam.length
        col = self.col
        if s_prev is None:  # nearest of a dense sample of the curve, then Newton on the foot condition
            grid = np.linspace(0.0, S, 16 * col.n_unknowns + 1)
            g = col.shape(z, grid)[0]
            s = grid[np.argmin(((g[None, :, :2] - points[:, None, :]) ** 2).sum(axis=2), axis=1)]
        else:  # the previous feet: the curve moved little since
            s = np.asarray(s_prev, dtype=float).copy()
        dh = 1e-6 * S
        for _ in range(iterations):
            sh = col.shape(z, s)[0]
            d = sh[:, :2] - points
            t = np.column_stack([np.cos(sh[:, 2]), np.sin(sh[:, 2])])
            f = (d * t).sum(axis=1)  # d/ds of ½|p(s) − p_i|²
            if np.all(np.abs(f) <= 1e-14 * S):
                break
            th_p = col.shape(z, np.minimum(s + dh, S))[0][:, 2]
            th_m = col.shape(z, np.maximum(s - dh, 0.0))[0][:, 2]
            kappa = (th_p - th_m) / (np.minimum(s + dh, S) - np.maximum(s - dh, 0.0))
            n = np.column_stack([-t[:, 1], t[:, 0]])
            fprime = 1.0 + kappa * (d * n).sum(axis=1)  # second derivative of the squared distance
            step = f / np.where(fprime > 0.1, fprime, 1.0)
            s = np.clip(s - step, 0.0, S)
        return s


    # -- the fit ------------------------------------------------------------------------------------
    def fit(self, obs: Observations, w0=None, max_iter: int = MAX_ITER, load_range=None) -> WrenchEstimate:
        """The estimate by the rule of :mod:`.prior` from ``w0`` (default: the unloaded shape).

        Without a noise level (``obs.noise_given`` false), σ̂² = RSS/(m − 3) of the estimate itself
        (a fixed point, :func:`.gauss_newton.fit_noise_unknown`; ``WrenchEstimate.sigma_hat``), so that
        the rule compares the load range with the data's own noise level.
        """
        w0 = np.zeros(3) if w0 is None else np.asarray(w0, dtype=float)
        R = check_load_range(load_range, self.scales)
        problem = _Problem(self, obs)
        if obs.noise_given:
            return self._result(obs, *fit_by_rule(problem, w0, R, 1.0, max_iter), R, None)
        floor = 1e-15 * max(float(np.max(np.abs(obs.vector()))), 1e-300)  # noise-free data
        fit, prior, sigma_hat = fit_noise_unknown(problem, w0, R, floor, max_iter)
        out = self._result(obs, fit, prior, R, sigma_hat)
        if sigma_hat is None and fit.state is not None:
            out.covariance = np.full((3, 3), np.inf)
            out.observable = np.zeros(3, bool)
            out.message += "; no redundant observation: the noise level cannot be estimated"
        return out

    def _result(self, obs, fit: Fit, prior, R, sigma_hat) -> WrenchEstimate:
        """The estimate from a :class:`.gauss_newton.Fit` (``prior`` None: maximum likelihood)."""
        if fit.state is None:
            nan = np.full((3, 3), np.nan)
            return WrenchEstimate(fit.w.copy(), nan, np.nan, False, fit.code, fit.iterations, np.zeros(3, bool),
                                  "continuum", obs.point_s, not obs.noise_given, message=fit.status,
                                  load_range=R, sigma_hat=sigma_hat)
        cov = covariance(fit.J, self.scales, prior)
        observable = resolved(np.sqrt(np.diag(cov)), R)
        r = fit.r
        residual = float(np.sqrt(r @ r / r.size))
        message = fit.status + rule_note(prior, observable, R)
        if obs.noise_given:
            message += misfit_note(float(r @ r), r.size - 3)
        return WrenchEstimate(
            wrench=np.array(fit.w, dtype=float), covariance=cov, residual=residual, success=fit.ok,
            status=fit.code, message=message, iterations=fit.iterations, observable=observable, method="continuum",
            arc_lengths=None if not len(obs.points) else np.array(fit.aux, dtype=float),
            noise_estimated=not obs.noise_given, solution=fit.state, prior=prior, load_range=R,
            sigma_hat=sigma_hat,
        )


class _Problem:
    """One estimator and one set of observations as the problem of :func:`.gauss_newton.gauss_newton`."""

    def __init__(self, estimator: ContinuumEstimator, obs):
        self.estimator, self.obs, self.scales = estimator, obs, estimator.scales

    def solve(self, w, state):
        return self.estimator.solve(w, guess=None if state is None else state.z)

    def linearise(self, state, aux):
        return self.estimator.linearise(self.obs, state, aux)
