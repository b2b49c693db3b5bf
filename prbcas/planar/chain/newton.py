"""Batch Newton on the chain equilibrium, and batch load continuation, O(n) per load and iteration.

The equilibrium K(φ − φ0) = J(φ)ᵀw (Eq. 7 with the springs of Section III) is the stationary point
of V; in the absolute angles θ its Hessian is tridiagonal (:mod:`prbcas.planar.chain.closed_form`), so a
Newton step is one Thomas sweep. All loads of a batch iterate together in NumPy; a load leaves the
batch when it has converged or failed.

Each iteration takes the Newton step (clipped to ``MAX_STEP`` rad per angle, so that a far guess
does not jump across branches) and backtracks, halving it, until ‖K(φ − φ0) − Jᵀw‖∞ decreases by
the factor (1 − α/2), α the fraction of the Newton step taken. A load stops when its relative
residual reaches ``options.abstol``, when it is within ``options.residual_tol`` and a full step no
longer halves the residual (round-off), when the step vanishes (``options.abstol_step``) or after
``options.max_iter`` iterations.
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


def continuation(chain: ChainArrays, W: np.ndarray, options: ChainOptions, ramp: Ramp = CHAIN_RAMP):
    """Load continuation λ·w, λ: 0 → 1 from the no-load pose, for every load of W at once.

    The one homotopy of :func:`prbcas.core.continuation.follow_batch`: each load keeps its own λ and Δλ;
    a step is accepted when Newton converges there (relative residual <= ``options.residual_tol``)
    to a *stable* equilibrium, so the path follows the stable branch through φ0. A load whose Δλ
    falls below ``ramp.min_step`` (a fold of the stable branch: past it no nearby stable
    equilibrium exists) has stalled.

    Returns
    -------
    Theta (N×n, at the λ reached), reached (N,) bool, lam (N,)
    """
    def solve(guess, Theta, Wt):
        T, res, _ = newton(chain, guess, Wt, options, min(options.max_iter, STEP_ITERATIONS))
        return T, (res <= options.residual_tol) & chain.stable(T, Wt)

    return follow_batch(solve, W, np.cumsum(chain.phi0), ramp)
