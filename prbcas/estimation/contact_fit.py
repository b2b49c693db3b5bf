"""Levenberg-Marquardt over the contact unknowns, from several starts along the member.

The whitened residual |r(θ)|² of :class:`.contact_problem.ContactProblem` is not convex in the
contact arcs (a force at one arc and a different force at another bend the proximal member alike),
so the fit starts from several arcs: every k-subset of :data:`START_FRACTIONS`·S. For each, the
forces (and a free tip wrench) come from the linear least-squares fit at the unloaded member (one
Gauss-Newton step from zero force, where the Jacobian in the forces is well defined and the one in
the arcs vanishes); the starts are then refined, lowest residual first (at most :data:`REFINED`), by
Levenberg-Marquardt in natural scales (S for arcs, EI/S² for forces, EI/S for a moment), each trial
step projected onto the feasible arcs (:meth:`ContactProblem.clip`) and accepted when the shape
solves stably and the residual does not grow. The best refined fit is the estimate.

The covariance is the Gauss-Newton normal matrix's inverse at the optimum, C = σ̂²(JᵀJ)⁻¹, with
σ̂ = 1 when the noise is given (the residual is whitened by it) and σ̂² = |r|²/(m − n) otherwise:
the Cramér-Rao bound of the estimate, including the uncertainty of the arcs in that of the forces
(marginal variances). The normal matrix is inverted in natural scales by the SVD; a direction with
a singular value below RCOND times the largest carries no information and makes the components it
touches unresolved (infinite variance).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ..core.status import Status
from .prior import LOAD_RANGE_SCALE
from .result import RCOND

#: Start arcs, as fractions of S: every k-subset of these.
START_FRACTIONS = (0.1, 0.3, 0.5, 0.7, 0.9)
#: The linear start's forces are cut to at most TRUST natural scales (the linearisation's reach).
TRUST = 1.0
#: How many of the starts (lowest residual first) are refined by Levenberg-Marquardt; with a noise level the
#: refinement stops at the first fit whose χ² the noise explains (below its 1 − 1e-4 quantile).
REFINED = 10
#: Converged when the step is below XTOL in natural scales, or the residual stops falling by RTOL.
XTOL, RTOL, MAX_ITER = 1e-9, 1e-10, 100
#: Levenberg-Marquardt damping increases (×4 each) tried per iteration before the fit stops; it has then
#: converged if the undamped Gauss-Newton step's predicted decrease of |r|² is below STATIONARY·|r|², or
#: the step itself below 1e3·XTOL natural scales (the rounding floor of noise-free data).
STEP_TRIALS, STATIONARY = 12, 1e-8


@dataclass
class ContactFit:
    theta: np.ndarray
    state: object
    r: np.ndarray
    J: np.ndarray
    feet: object
    code: Status
    message: str
    iterations: int

    prior_cost: float = 0.0

    @property
    def cost(self) -> float:
        """|r|² of the data plus the prior's term (MAP fits)."""
        return float(self.r @ self.r) + self.prior_cost if self.r.size else np.inf


def _objective(problem, theta, r, J=None):
    """(cost, stacked r, stacked J) with the prior's rows of a MAP fit."""
    pr, pJ = problem.prior_rows(theta)
    rr = np.concatenate([r, pr])
    return float(rr @ rr), rr, (None if J is None else np.vstack([J, pJ]))


def levenberg_marquardt(problem, theta0, state=None, feet=None, max_iter: int = MAX_ITER) -> ContactFit:
    """Minimise |r(θ)|² from θ0 (see the module notes)."""
    theta = problem.clip(theta0)
    state = problem.solve(theta, state)
    if not state.success:
        return ContactFit(theta, None, np.zeros(0), np.zeros((0, theta.size)), None, Status.SOLVER_ERROR,
                          "the starting shape did not solve", 0)
    r, J, feet = problem.linearise(state, feet)
    cost, rr, JJ = _objective(problem, theta, r, J)
    lam, D = 1e-3, problem.scales
    for it in range(1, max_iter + 1):
        Js = JJ * D[None, :]
        A, g = Js.T @ Js, Js.T @ rr
        accepted = False
        for _ in range(STEP_TRIALS):
            M = A + lam * np.diag(np.maximum(np.diag(A), 1e-12 * max(np.trace(A), 1e-300)))
            try:
                step = np.linalg.solve(M, g)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            trial_theta = problem.clip(theta + step * D)
            trial = problem.solve(trial_theta, state)
            if trial.success:
                r_t, _, feet_t = problem.linearise(trial, feet, derivatives=False)  # values first: cheaper
                cost_t = _objective(problem, trial_theta, r_t)[0]
                if cost_t <= cost * (1 + 1e-13) + 1e-300:
                    r_t, J_t, feet_t = problem.linearise(trial, feet_t)
                    cost_t, rr_t, JJ_t = _objective(problem, trial_theta, r_t, J_t)
                    accepted = True
                    break
            lam *= 4.0
        if not accepted:  # stationary (the Gauss-Newton step would lower the cost by a rounding amount) or stuck
            size = float(np.max(np.abs(step)))
            full = np.linalg.lstsq(Js, rr, rcond=None)[0]  # the undamped Gauss-Newton step (natural scales)
            gain = float(rr @ (Js @ full))  # its predicted decrease of |r|²
            ok = gain <= STATIONARY * max(cost, 1e-300) or float(np.max(np.abs(full))) <= 1e3 * XTOL
            return _done(problem, theta, state, r, J, feet, Status.SUCCESS if ok else Status.RESIDUAL_TOO_LARGE,
                         f"stopped after {it - 1} iterations: no step lowered the residual (last step {size:.2g} in "
                         f"natural scales, predicted decrease {gain:.2g} of {cost:.4g})", it - 1)
        moved = float(np.max(np.abs((trial_theta - theta) / D)))
        drop = cost - cost_t
        theta, state, r, J, feet, cost, rr, JJ = trial_theta, trial, r_t, J_t, feet_t, cost_t, rr_t, JJ_t
        lam = max(lam / 3.0, 1e-12)
        if moved <= XTOL or drop <= RTOL * max(cost, 1e-300):
            return _done(problem, theta, state, r, J, feet, Status.SUCCESS,
                         f"converged in {it} Levenberg-Marquardt iterations", it)
    return _done(problem, theta, state, r, J, feet, Status.MAX_ITERATIONS, f"max_iter ({max_iter}) reached", max_iter)


def _done(problem, theta, state, r, J, feet, code, message, iterations) -> ContactFit:
    pr = problem.prior_rows(theta)[0]
    return ContactFit(theta, state, r, J, feet, code, message, iterations, float(pr @ pr))


def starts(problem) -> list:
    """The starting θ of every k-subset of START_FRACTIONS·S, forces by the linear fit at the unloaded member."""
    k, S = problem.k, problem.const[0]
    out = []
    subsets = itertools.combinations(START_FRACTIONS, k) if k else [()]
    for sub in subsets:
        theta = np.zeros(problem.size)
        theta[:k] = np.array(sub) * S
        state = problem.solve(theta)
        if not state.success:
            continue
        r, J, _ = problem.linearise(state)
        D = problem.scales[k:]
        Js = J[:, k:] * D[None, :]
        ridge = np.eye(Js.shape[1]) / LOAD_RANGE_SCALE  # a force at one load range costs one unit of χ²
        step = np.linalg.lstsq(np.vstack([Js, ridge]), np.r_[r, np.zeros(Js.shape[1])], rcond=None)[0]
        step = step * min(1.0, TRUST / max(float(np.max(np.abs(step))), 1e-300)) * D
        for _ in range(20):  # a start whose shape does not solve (beyond buckling, say): smaller forces
            theta[k:] = step
            if problem.solve(theta).success:
                out.append(theta)
                break
            step = step / 2
    return out


def fit_contacts(problem) -> ContactFit:
    """The best of the refined starts (module notes)."""
    if problem.size == 0:  # nothing to estimate: the residual of the known loads
        state = problem.solve(np.zeros(0))
        if not state.success:
            return ContactFit(np.zeros(0), None, np.zeros(0), np.zeros((0, 0)), None, Status.SOLVER_ERROR,
                              "the shape under the known loads did not solve", 0)
        r, J, feet = problem.linearise(state)
        return ContactFit(np.zeros(0), state, r, J, feet, Status.SUCCESS, "no unknowns: the known loads' residual", 0)
    ranked = []
    for theta in starts(problem):
        st = problem.solve(problem.clip(theta))
        if st.success:
            r, _, _ = problem.linearise(st, derivatives=False)
            ranked.append((float(r @ r), theta))
    ranked.sort(key=lambda t: t[0])
    best, total = None, 0
    for _, theta in ranked[:REFINED]:
        fit = levenberg_marquardt(problem, theta)
        total += fit.iterations
        if fit.state is not None and (best is None or fit.cost < best.cost):
            best = fit
        if problem.obs.noise_given and best is not None and best.cost <= _explained(best.r.size - problem.size):
            break  # a residual the noise explains: no better start needed
    if best is None:
        return ContactFit(np.zeros(problem.size), None, np.zeros(0), np.zeros((0, problem.size)), None,
                          Status.SOLVER_ERROR, "no start solved", total)
    best.iterations = total
    return best


def _explained(dof: int) -> float:
    """The χ² the noise explains: its 1 − 1e-4 quantile for ``dof`` degrees of freedom (the early stop)."""
    from scipy.stats import chi2

    return float(chi2.ppf(1 - 1e-4, max(dof, 1)))


def covariance(J: np.ndarray, scales: np.ndarray, sigma2: float, prior_std=None) -> np.ndarray:
    """σ̂²(JᵀJ)⁻¹, or the posterior (JᵀJ/σ̂² + diag(τ)⁻²)⁻¹ with a prior, in natural scales by the SVD;
    inf/NaN where a direction carries no information."""
    n = scales.size
    if n == 0:
        return np.zeros((0, 0))
    if prior_std is not None:
        J = np.vstack([J / np.sqrt(sigma2), np.diag(1.0 / np.asarray(prior_std, float))])
        sigma2 = 1.0
    JD = np.vstack([J * scales[None, :], np.zeros((max(0, n - J.shape[0]), n))])
    _, sv, Vt = np.linalg.svd(JD, full_matrices=False)
    keep = sv > RCOND * max(sv[0], np.finfo(float).tiny)
    V = Vt.T
    inv = np.where(keep, 1.0 / np.where(keep, sv, 1.0), 0.0)
    cov = (V * inv**2) @ V.T * np.outer(scales, scales) * sigma2
    bad = (V[:, ~keep] ** 2).sum(axis=1) >= 0.1
    cov[bad, :] = np.nan
    cov[:, bad] = np.nan
    cov[bad, bad] = np.inf
    return cov
