"""Batch Newton on the chain equilibrium, a descent variant, and batch load continuation, O(n) per load
and iteration.

The equilibrium K(φ − φ0) = J(φ)ᵀw (Eq. 7 with the springs of Section III) is the stationary point
of V; in the absolute angles θ its Hessian is tridiagonal (:mod:`prbcas.planar.chain.closed_form`), so a
Newton step is one Thomas sweep. All loads of a batch iterate together in NumPy; a load leaves the
batch when it has converged or failed.

:func:`newton` takes the Newton step (clipped to ``MAX_STEP`` rad per angle, so that a far guess
does not jump across branches) and backtracks, halving it, until ‖K(φ − φ0) − Jᵀw‖∞ decreases by
the factor (1 − α/2), α the fraction of the Newton step taken. A load stops when its relative
residual reaches ``options.abstol``, when it is within ``options.residual_tol`` and a full step no
longer halves the residual (round-off), when the step vanishes (``options.abstol_step``) or after
``options.max_iter`` iterations. It converges to whatever stationary point is near, stable or not.

:func:`descend` is the same iteration made a descent method of V (the Hessian shifted where it is
not positive definite, the step accepted on V's decrease): the state the member settles into from
where it starts. :func:`continuation` ramps the load with either as its step solver; the history
rule of :mod:`prbcas.planar.chain.equilibrium` uses :func:`descend`, which follows a stable branch
through an imperfect bifurcation on the side the load favours and, where the branch ends at a fold,
snaps to the stable state it settles into, as a quasi-static load history does.
"""

from __future__ import annotations

import numpy as np

from ...core.continuation import Ramp, follow_batch
from ...core.options import ChainOptions
from .closed_form import ChainArrays, tridiagonal_solve

#: Largest change of any absolute angle in one Newton step (rad).
MAX_STEP = 1.0
#: Step halvings tried per iteration (down to α = 2⁻¹²; a smaller step is a failed iteration).
HALVINGS = 12
#: Newton iterations per continuation step: a step close to the last solution converges in a few,
#: one that does not is better halved than iterated.
STEP_ITERATIONS = 12
#: Step policy of the chain's load continuation: Δλ from 1/4, ×1.5 after a stable step, halved after a
#: failed one, stalled below 1e-5, at most 400 rounds; no predictor (each step starts from the last).
CHAIN_RAMP = Ramp(first_step=0.25, max_step=np.inf, grow=1.5, min_step=1e-5, max_steps=400, predict=False)


def newton(chain: ChainArrays, Theta0: np.ndarray, W: np.ndarray, options: ChainOptions,
           max_iter: int | None = None):
    """Newton from Θ0 (N×n absolute angles) under wrenches W (N×3), at most ``max_iter``
    (default ``options.max_iter``) iterations.

    Returns
    -------
    Theta (N×n), relative residual (N,), iterations (N,)
    """
    Theta = np.array(Theta0, dtype=float)
    N = Theta.shape[0]
    its = np.zeros(N, dtype=int)
    C, S = chain.trig(Theta)
    r, scale = chain.residual(Theta, W, (C, S))
    rnorm = np.abs(r).max(axis=1)
    with np.errstate(invalid="ignore"):
        active = np.isfinite(rnorm) & ~(rnorm <= options.abstol * scale)
    for _ in range(options.max_iter if max_iter is None else max_iter):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        T, Wa, r0, cs = Theta[idx], W[idx], rnorm[idx], (C[idx], S[idx])
        g = chain.gradient_theta(T, Wa, cs)
        step, _ = tridiagonal_solve(chain.hessian_diagonal(T, Wa, cs), chain.hess_off, g)
        big = np.abs(step).max(axis=1)
        finite = np.isfinite(big)
        step[~finite] = 0.0
        clip = np.minimum(1.0, MAX_STEP / np.where(big > 0, big, 1.0))
        step *= clip[:, None]
        alpha = np.ones(idx.size)
        accepted = np.zeros(idx.size, dtype=bool)
        full_halves = np.zeros(idx.size, dtype=bool)
        todo = finite.copy()
        for h in range(HALVINGS):
            t = np.flatnonzero(todo)
            if t.size == 0:
                break
            trial = T[t] - alpha[t, None] * step[t]
            cs_t = chain.trig(trial)
            rt, st = chain.residual(trial, Wa[t], cs_t)
            rn = np.abs(rt).max(axis=1)
            with np.errstate(invalid="ignore"):
                good = rn <= (1.0 - 0.5 * alpha[t] * clip[t]) * r0[t]
                if h == 0:
                    full_halves[t] = (rn <= 0.5 * r0[t]) | (clip[t] < 1.0)
            acc = idx[t[good]]
            Theta[acc], rnorm[acc], scale[acc] = trial[good], rn[good], st[good]
            C[acc], S[acc] = cs_t[0][good], cs_t[1][good]
            accepted[t[good]] = True
            todo[t[good]] = False
            alpha[t[~good]] *= 0.5
        its[idx] += 1
        with np.errstate(invalid="ignore"):
            rel = rnorm[idx] / scale[idx]
            done = (rel <= options.abstol) | ((rel <= options.residual_tol) & ~full_halves)
            vanished = (alpha * np.abs(step).max(axis=1) <= options.abstol_step) | ~accepted | ~finite
        active[idx[done | vanished]] = False
    res = chain.relative_residual(Theta, W, (C, S))
    return Theta, res, its


def descend(chain: ChainArrays, Theta0: np.ndarray, W: np.ndarray, options: ChainOptions,
            max_iter: int | None = None):
    """Newton's method on V that only goes down: from Θ0 (N×n absolute angles) to a minimum of V
    under W (N×3) whose basin holds Θ0, at most ``max_iter`` (default ``options.max_iter``) iterations.

    Where ∇²_θV is positive definite the step is Newton's; where it is not, the tridiagonal Hessian
    is shifted by μI (μ = 1e-6·max k, ×4 until its LDLᵀ pivots are all positive), which makes the step
    a descent direction of V. The step is clipped to ``MAX_STEP`` rad per angle and halved until V
    decreases by the Armijo fraction 1e-4 of the predicted decrease, or, with the unshifted Hessian,
    until V does not increase beyond round-off and the residual decreases as in :func:`newton`
    (near the minimum V changes below round-off). Every accepted iterate has lower energy than the
    last, so the iteration cannot cross a ridge of V to another branch, as Newton on the residual
    (which converges to whatever stationary point is near) can: it is the quasi-static settling of
    the member from Θ0 under the load. Stopping rules as :func:`newton`'s.

    Returns
    -------
    Theta (N×n), relative residual (N,), iterations (N,)
    """
    Theta = np.array(Theta0, dtype=float)
    N = Theta.shape[0]
    its = np.zeros(N, dtype=int)
    r, scale = chain.residual(Theta, W)
    rnorm = np.abs(r).max(axis=1)
    V = chain.energy(Theta, W)
    with np.errstate(invalid="ignore"):
        active = np.isfinite(rnorm) & ~(rnorm <= options.abstol * scale)
    for _ in range(options.max_iter if max_iter is None else max_iter):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        T, Wa, r0, V0 = Theta[idx], W[idx], rnorm[idx], V[idx]
        cs = chain.trig(T)
        g = chain.gradient_theta(T, Wa, cs)
        step, shifted = _descent_step(chain, chain.hessian_diagonal(T, Wa, cs), g)
        big = np.abs(step).max(axis=1)
        finite = np.isfinite(big)
        step[~finite] = 0.0
        step *= np.minimum(1.0, MAX_STEP / np.where(big > 0, big, 1.0))[:, None]
        slope = np.einsum("ij,ij->i", g, step)  # > 0: −step is a descent direction
        alpha = np.ones(idx.size)
        accepted = np.zeros(idx.size, dtype=bool)
        todo = finite.copy()
        for _h in range(HALVINGS):
            t = np.flatnonzero(todo)
            if t.size == 0:
                break
            trial = T[t] - alpha[t, None] * step[t]
            rt, st = chain.residual(trial, Wa[t])
            rn, Vt = np.abs(rt).max(axis=1), chain.energy(trial, Wa[t])
            with np.errstate(invalid="ignore"):
                armijo = Vt <= V0[t] - 1e-4 * alpha[t] * slope[t]
                flat = (~shifted[t] & (Vt <= V0[t] + 1e-12 * (np.abs(V0[t]) + chain.k_max))
                        & (rn <= (1.0 - 0.5 * alpha[t]) * r0[t]))
            good = armijo | flat
            acc = idx[t[good]]
            Theta[acc], rnorm[acc], scale[acc], V[acc] = trial[good], rn[good], st[good], Vt[good]
            accepted[t[good]] = True
            todo[t[good]] = False
            alpha[t[~good]] *= 0.5
        its[idx] += 1
        with np.errstate(invalid="ignore"):
            rel = rnorm[idx] / scale[idx]
            done = (rel <= options.abstol) | ((rel <= options.residual_tol) & ~(accepted & (alpha == 1.0)))
            vanished = (alpha * np.abs(step).max(axis=1) <= options.abstol_step) | ~accepted | ~finite
        active[idx[done | vanished]] = False
    return Theta, chain.relative_residual(Theta, W), its


def _descent_step(chain: ChainArrays, diag: np.ndarray, g: np.ndarray):
    """(step, shifted): (H + μI)⁻¹g per row with the least μ of 0, 1e-6·max k·4^j that makes the
    tridiagonal H (diagonal ``diag``, off-diagonal ``chain.hess_off``) positive definite."""
    step, piv = tridiagonal_solve(diag, chain.hess_off, g)
    shift = np.zeros(diag.shape[0])
    need = ~_positive_pivots(piv, chain.k_max)
    mu = 1e-6 * chain.k_max
    for _ in range(40):
        q = np.flatnonzero(need)
        if q.size == 0:
            break
        shift[q] = mu
        step[q], piv = tridiagonal_solve(diag[q] + mu, chain.hess_off, g[q])
        need[q] = ~_positive_pivots(piv, chain.k_max)
        mu *= 4.0
    step[need] = np.nan
    return step, shift > 0


def _positive_pivots(piv: np.ndarray, k_max: float) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return np.isfinite(piv).all(axis=1) & (piv.min(axis=1) > 1e-12 * k_max)


def settle(residual, jacobian, energy, Z0: np.ndarray, W: np.ndarray, k_max: float, options: ChainOptions,
           iterations: int) -> np.ndarray:
    """:func:`descend` for a chain with dense Jacobians (the spatial one): each row of Z0 settles under W.

    ``residual(Z, W)`` (N×d) is r = K(z − z0) − Jᵀw, ``jacobian(Z, W)`` (N×d×d) A = ∂r/∂z, and
    ``energy(Z, W)`` (N,) the potential V (NaN where the load has none: a dead moment in 3D). Each
    iterate solves (A + μI)δ = r with μ = 0 where every eigenvalue of A has a positive real part and
    μ = 1.25·(−min Re λ) + 1e-6·k_max otherwise, clips δ to ``MAX_STEP`` and halves it until V drops
    by the Armijo fraction 1e-4 (or, unshifted, V does not rise beyond round-off and ‖r‖∞ drops as
    in :func:`newton`); where V is NaN, until ‖r‖∞ drops by (1 − α/2). A row stops when ‖r‖∞ <=
    ``options.abstol``·k_max or no step is accepted.
    """
    Z = np.array(Z0, dtype=float)
    d = Z.shape[1]
    r = residual(Z, W)
    rn, V = np.abs(r).max(axis=1), energy(Z, W)
    active = np.isfinite(rn) & (rn > options.abstol * k_max)
    for _ in range(iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        A = jacobian(Z[idx], W[idx])
        low = np.linalg.eigvals(A).real.min(axis=1)
        mu = np.where(low > 1e-12 * k_max, 0.0, 1e-6 * k_max - 1.25 * low)
        step = np.linalg.solve(A + mu[:, None, None] * np.eye(d), r[idx][..., None])[..., 0]
        step *= np.minimum(1.0, MAX_STEP / np.maximum(np.abs(step).max(axis=1), 1e-300))[:, None]
        slope = np.einsum("ij,ij->i", r[idx], step)
        alpha, todo = np.ones(idx.size), np.isfinite(step).all(axis=1)
        accepted = np.zeros(idx.size, dtype=bool)
        for _h in range(HALVINGS):
            t = np.flatnonzero(todo)
            if t.size == 0:
                break
            trial = Z[idx[t]] - alpha[t, None] * step[t]
            rt, Vt = residual(trial, W[idx[t]]), energy(trial, W[idx[t]])
            rnt, V0 = np.abs(rt).max(axis=1), V[idx[t]]
            with np.errstate(invalid="ignore"):
                drop = rnt <= (1.0 - 0.5 * alpha[t]) * rn[idx[t]]
                good = np.where(np.isnan(V0), drop, (Vt <= V0 - 1e-4 * alpha[t] * slope[t])
                                | ((mu[t] == 0) & (Vt <= V0 + 1e-12 * (np.abs(V0) + k_max)) & drop))
            q = idx[t[good]]
            Z[q], r[q], rn[q], V[q] = trial[good], rt[good], rnt[good], Vt[good]
            accepted[t[good]], todo[t[good]] = True, False
            alpha[t[~good]] *= 0.5
        active[idx[~accepted]] = False
        active &= rn > options.abstol * k_max
    return Z


def continuation(chain: ChainArrays, W: np.ndarray, options: ChainOptions, ramp: Ramp = CHAIN_RAMP,
                 start: np.ndarray | None = None, W_start: np.ndarray | None = None, settle: bool = False):
    """Load continuation from ``start`` along w_start + λ(w − w_start), λ: 0 → 1, for every load of W at once.

    By default from the no-load pose along λ·w. ``start`` (N×n absolute angles) is an equilibrium under
    ``W_start`` (N×3): the continuation then follows the branch through that state along the straight
    load path from its load to the target (:func:`follow_path`). Each load keeps its own λ and Δλ; a
    step is accepted when the step solver, from the last state, converges there (at most
    ``STEP_ITERATIONS`` iterations, relative residual <= ``options.residual_tol``) to a *stable*
    equilibrium. The step solver is :func:`newton` (``settle`` False), or :func:`descend` (``settle``
    True): each step then settles from the last state, so the path is the quasi-static one, which at
    a fold of the stable branch snaps to the stable state the descent reaches. A load whose Δλ falls
    below ``ramp.min_step`` (no stable equilibrium is reached from the last state, e.g. at the
    bifurcation of a perfectly symmetric member) has stalled.

    Returns
    -------
    Theta (N×n, at the λ reached), reached (N,) bool, lam (N,)
    """
    step_solver = descend if settle else newton

    def solve(guess, Theta, Wt):
        T, res, _ = step_solver(chain, guess, Wt, options, min(options.max_iter, STEP_ITERATIONS))
        return T, (res <= options.residual_tol) & chain.stable(T, Wt)

    Theta0 = np.cumsum(chain.phi0) if start is None else start
    return follow_path(solve, W, Theta0, W_start, ramp)


def follow_path(solve, W: np.ndarray, Z0: np.ndarray, W_start: np.ndarray | None = None, ramp: Ramp = CHAIN_RAMP):
    """:func:`prbcas.core.continuation.follow_batch` along the straight load paths w_start + λ(w − w_start).

    ``solve(guess, Z, W_lambda) -> (Z_new, ok)`` as there; ``W_start`` None is the homotopy λ·w itself.
    follow_batch scales the whole row it carries by λ, so each row carries [w − w_start, w_start, 1]:
    λ times it gives λ(w − w_start), λ·w_start and λ, from which the point w_start + λ(w − w_start) of
    the path is recovered (λ >= ``ramp.min_step`` > 0). Shared by the planar and the spatial chain.

    Returns
    -------
    Z (N, d) at the λ reached, reached (N,) bool, lam (N,)
    """
    if W_start is None:
        return follow_batch(solve, W, Z0, ramp)
    W = np.atleast_2d(np.asarray(W, dtype=float))
    N, m = W.shape
    W0 = np.broadcast_to(np.asarray(W_start, dtype=float), (N, m))
    carried = np.hstack([W - W0, W0, np.ones((N, 1))])

    def on_path(guess, Z, P):
        return solve(guess, Z, P[:, m:2 * m] / P[:, 2 * m:] + P[:, :m])

    return follow_batch(on_path, carried, Z0, ramp)
