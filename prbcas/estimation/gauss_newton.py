"""The damped Gauss-Newton iteration of the estimators, with an optional prior, and the rule driver.

A *problem* maps a wrench w to a model state (a continuum shape, a chain equilibrium) and linearises
the whitened residual r = (y − ŷ)/σ with its Jacobian J = (dŷ/dw)/σ there. It provides

* ``scales``: the natural wrench scales (3,), in which step sizes are measured;
* ``solve(w, state)``: the state under w, warm-started from ``state`` (None: cold); it has
  ``.success`` and, on failure, ``.status`` and ``.message``;
* ``linearise(state, aux)``: ``(r, J, aux)``, ``aux`` being what the next linearisation starts
  from (the feet of the normals for points of unknown arc length).

:func:`gauss_newton` minimises |r|²/noise² + |prior residual|² (Φ of :mod:`.shape`, plus the MAP
term of :mod:`.prior` when a prior is given): the step is the minimum-norm least-squares solution of
the stacked linearisation in natural scales (so it is defined when JᵀJ is singular), limited to
:data:`TRUST` natural scales and halved until the objective does not increase. Each re-solve is
warm-started from the last accepted state, so the iteration is a continuation from the start.

:func:`fit_by_rule` applies the rule of :mod:`.prior`: the MAP fit first (always well posed), then,
if the data alone resolve every component there, the maximum-likelihood fit from it.
:func:`fit_noise_unknown` does the same when no noise level is given, with σ̂ the fixed point of
σ̂² = RSS(ŵ(σ̂))/(m − 3) (unit weights): the MAP fit keeps every iterate within the load range, where
a first unweighted maximum-likelihood fit would wander along a component the data do not resolve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.status import Status
from .prior import GaussianPrior, covariance, prior_of, resolved
from .result import normal_matrix_inverse

#: The noise level σ̂ of an estimate without σ: fixed-point iterations and their relative tolerance.
NOISE_ITER, NOISE_RTOL = 40, 1e-6
#: Converged when the Gauss-Newton step is below XTOL in the member's natural wrench scales.
XTOL = 1e-11
#: Largest step per iteration in natural scales (EI/S² for forces): keeps each re-solve a continuation.
TRUST = 0.5
MAX_ITER = 60


@dataclass
class Fit:
    """The outcome of one :func:`gauss_newton` run (the data part of r and J, whitened by σ·noise)."""

    w: np.ndarray
    state: object
    r: np.ndarray
    J: np.ndarray
    aux: object
    code: Status
    status: str
    iterations: int

    @property
    def ok(self) -> bool:
        return self.state is not None and self.code is Status.SUCCESS


def _objective(r, w, prior):
    """(cost, stacked residual) of |r|² + |prior residual|²."""
    if prior is None:
        return float(r @ r), r
    rr = np.concatenate([r, prior.residual(w)])
    return float(rr @ rr), rr


def gauss_newton(problem, w, max_iter: int, noise: float = 1.0, prior: GaussianPrior | None = None,
                 state=None, aux=None) -> Fit:
    """Damped Gauss-Newton from ``w`` (and its ``state`` if already solved); see the module notes."""
    w = np.asarray(w, dtype=float).copy()
    if state is None:
        state = problem.solve(w, None)
        if not state.success:
            return Fit(w, None, np.zeros(0), np.zeros((0, 3)), None, state.status,
                       f"the starting shape did not solve: {state.status} ({state.message})", 0)

    def linearise(s, a):
        r_, J_, a_ = problem.linearise(s, a)
        return r_ / noise, J_ / noise, a_

    scales = problem.scales
    r, J, aux = linearise(state, aux)
    cost, stacked = _objective(r, w, prior)
    it, status, code = 0, "", Status.MAX_ITERATIONS
    alpha = size = 0.0
    for it in range(1, max_iter + 1):
        J_all = J if prior is None else np.vstack([J, prior.jacobian()])
        step = normal_matrix_inverse(J_all, scales, None)[2](stacked)
        size = float(np.max(np.abs(step / scales)))
        alpha = min(1.0, TRUST / size) if size > 0 else 1.0
        accepted, first = False, True
        while first or (alpha >= 1e-8 and alpha * size > 1e-9):  # halving stops at negligible steps
            first = False
            trial = problem.solve(w + alpha * step, state)
            if trial.success:
                r_t, J_t, aux_t = linearise(trial, aux)
                cost_t, stacked_t = _objective(r_t, w + alpha * step, prior)
                if cost_t <= cost * (1 + 1e-12) + 1e-300:
                    accepted = True
                    break
            alpha *= 0.5
        if not accepted:
            if size <= 1e-7:  # rounding floor of the residual: the step is already negligible
                code, status = Status.SUCCESS, f"converged in {it - 1} Gauss-Newton iterations (step {size:.2g})"
            else:
                code, status = Status.RESIDUAL_TOO_LARGE, "line search failed: no step lowered the weighted residual"
            break
        w, state, r, J, aux, cost, stacked = w + alpha * step, trial, r_t, J_t, aux_t, cost_t, stacked_t
        if alpha * size <= XTOL:
            code, status = Status.SUCCESS, f"converged in {it} Gauss-Newton iterations"
            break
    else:
        status = f"max_iter ({max_iter}) reached, last step {alpha * size:.3g} (natural scales)"
    return Fit(w, state, r, J, aux, code, status, it)


def fit_by_rule(problem, w0, load_range, noise: float = 1.0, max_iter: int = MAX_ITER):
    """The estimate of the rule of :mod:`.prior`: ``(fit, prior)``, ``prior`` None for maximum likelihood.

    The MAP fit with the prior N(0, diag(R)²) runs first from ``w0``; if the data-only covariance
    (JᵀJ)⁻¹ at its estimate resolves every component, the maximum-likelihood fit continues from it
    and is kept if it converges and still resolves every component at its own estimate.
    """
    prior = prior_of(load_range)
    fit = gauss_newton(problem, w0, max_iter, noise, prior)
    if not fit.ok or not resolved(np.sqrt(np.diag(covariance(fit.J, problem.scales))), load_range).all():
        return fit, prior
    ml = gauss_newton(problem, fit.w, max_iter, noise, None, fit.state, fit.aux)
    ml.iterations += fit.iterations
    if ml.ok and resolved(np.sqrt(np.diag(covariance(ml.J, problem.scales))), load_range).all():
        ml.status = f"{ml.status} (after the MAP start: {fit.status})"
        return ml, None
    return fit, prior


def fit_noise_unknown(problem, w0, load_range, floor: float, max_iter: int = MAX_ITER):
    """The rule's estimate without a noise level: ``(fit, prior, sigma_hat)`` (``sigma_hat`` None if m <= 3).

    σ̂ starts at the RMS residual of the start (an upper bound) and is iterated as
    σ̂ ← sqrt(RSS(ŵ(σ̂))/(m − 3)), ŵ(σ) the MAP estimate with weights 1/σ, each fit warm-started from
    the last; ``floor`` bounds σ̂ below (noise-free data). If the rule then picks maximum likelihood
    (whose estimate does not depend on σ), σ̂ is its own sqrt(RSS/(m − 3)).
    """
    state = problem.solve(np.asarray(w0, dtype=float), None)
    if not state.success:
        return gauss_newton(problem, w0, max_iter), None, None
    r, _, aux = problem.linearise(state, None)
    dof = r.size - 3
    if dof <= 0:  # an exact fit: nothing to estimate the noise from
        return gauss_newton(problem, w0, max_iter, 1.0, None, state, aux), None, None
    prior = prior_of(load_range)
    sigma, w, its = max(float(np.sqrt(r @ r / dof)), floor), np.asarray(w0, dtype=float), 0
    for _ in range(NOISE_ITER):
        fit = gauss_newton(problem, w, max_iter, sigma, prior, state, aux)
        its += fit.iterations
        if not fit.ok:
            fit.iterations = its
            return fit, prior, sigma
        new = max(sigma * float(np.sqrt(fit.r @ fit.r / dof)), floor)
        w, state, aux = fit.w, fit.state, fit.aux
        done = abs(new / sigma - 1.0) <= NOISE_RTOL
        sigma = new
        if done:
            break
    fit, used = fit_by_rule(problem, w, load_range, sigma, max_iter)
    fit.iterations += its
    if used is None and fit.ok:  # maximum likelihood: σ̂ from its own residual, the whitening rescaled
        ml = max(sigma * float(np.sqrt(fit.r @ fit.r / dof)), floor)
        fit.r, fit.J, sigma = fit.r * (sigma / ml), fit.J * (sigma / ml), ml
    return fit, used, sigma
