"""Load continuation: the one homotopy λ·w, λ: 0 → 1, used by the continuum and by the chain.

A load that a solver cannot reach from its guess is ramped from the unloaded state: solve at λ·w
for growing λ, each step from the previous solution (or its secant extrapolation), halving the step
after a failure and growing it after a success. The continuum (:mod:`prbcas.planar.solvers`) and
the chain equilibrium (:mod:`prbcas.planar.chain.equilibrium`) differ only in the solve they plug in and in
the step policy (:class:`Ramp`).

:func:`follow_batch` is the same homotopy for many loads at once, each with its own λ and step
(the chain's equilibria, solved by a vectorised Newton, :mod:`prbcas.planar.chain.newton`).

The load sweep of the batch Newton engine (:mod:`prbcas.planar.newton`) uses the same secant
predictor from one load of the continuation order to the next, written into its CasADi graph so that
no Python runs between loads.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Ramp:
    """Step policy of :func:`follow`.

    Attributes
    ----------
    first_step : float
        Initial Δλ.
    max_step : float
        Largest Δλ (``inf`` for none).
    grow : float
        Δλ is multiplied by this after a successful step, halved after a failed one.
    min_step : float
        Stop (stalled) when Δλ falls below this.
    max_steps : int
        Stop (stalled) after this many attempted steps.
    predict : bool
        Start each step from the secant extrapolation of the last two solutions.
    """

    first_step: float = 0.125
    max_step: float = 0.5
    grow: float = 1.5
    min_step: float = 1e-7
    max_steps: int = 4000
    predict: bool = True


@dataclass
class Path:
    """Where :func:`follow` ended: ``z`` at ``lam`` (1.0 when it reached the full load)."""

    z: np.ndarray
    reached: bool
    lam: float
    steps: int
    iterations: int


def follow(solve: Callable, w: np.ndarray, z0: np.ndarray, ramp: Ramp = Ramp()) -> Path:
    """Follow the equilibria of λ·w from λ = 0 (solution ``z0``) to λ = 1.

    Parameters
    ----------
    solve : callable
        ``solve(guess, z, w_lambda) -> (z_new, ok, iterations)``: the solution at the wrench
        ``w_lambda`` from ``guess`` (the predicted point), with ``z`` the last accepted solution
        (for a fallback solver that prefers to start there).
    w : ndarray
        The full wrench.
    z0 : ndarray
        The solution at λ = 0.
    ramp : Ramp

    Returns
    -------
    Path
    """
    lam, step, z, z_prev, lam_prev = 0.0, ramp.first_step, np.array(z0, dtype=float), None, None
    steps = iterations = 0
    while lam < 1.0:
        if steps >= ramp.max_steps or step < ramp.min_step:
            return Path(z, False, lam, steps, iterations)
        steps += 1
        target = min(1.0, lam + step)
        if ramp.predict and z_prev is not None:
            guess = z + (z - z_prev) * ((target - lam) / (lam - lam_prev))
        else:
            guess = z
        z_new, ok, it = solve(guess, z, target * w)
        iterations += it
        if ok:
            z_prev, lam_prev, z, lam = z, lam, np.asarray(z_new, dtype=float), target
            step = min(step * ramp.grow, ramp.max_step)
        else:
            step *= 0.5
    return Path(z, True, 1.0, steps, iterations)


def follow_batch(solve, W: np.ndarray, Z0: np.ndarray, ramp: Ramp = Ramp()):
    """:func:`follow` for every load of W at once, each with its own λ and Δλ (same step policy).

    Parameters
    ----------
    solve : callable
        ``solve(guess, Z, W_lambda) -> (Z_new, ok)`` for the rows given (a subset of the loads):
        the solutions at the wrenches ``W_lambda`` from ``guess`` (the predicted rows), ``Z`` the last
        accepted ones, ``ok`` a bool per row.
    W : ndarray (N, m)
        The full wrenches.
    Z0 : ndarray (N, n) or (n,)
        The solution at λ = 0 (one row for all loads, or one per load).
    ramp : Ramp
        ``max_steps`` bounds the rounds (every active load attempts one step per round).

    Returns
    -------
    Z (N, n) at the λ reached, reached (N,) bool, lam (N,)
    """
    W = np.atleast_2d(np.asarray(W, dtype=float))
    N = W.shape[0]
    Z = np.array(np.broadcast_to(Z0, (N, np.shape(Z0)[-1])), dtype=float)
    Z_prev = Z.copy()
    lam, lam_prev = np.zeros(N), np.zeros(N)
    has_prev = np.zeros(N, dtype=bool)
    step = np.full(N, float(ramp.first_step))
    active = np.ones(N, dtype=bool)
    for _ in range(ramp.max_steps):
        active &= step >= ramp.min_step
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        target = np.minimum(1.0, lam[idx] + step[idx])
        guess = Z[idx]
        if ramp.predict:
            p = has_prev[idx]
            if p.any():
                r = idx[p]
                frac = ((target[p] - lam[r]) / (lam[r] - lam_prev[r]))[:, None]
                guess = guess.copy()
                guess[p] = Z[r] + (Z[r] - Z_prev[r]) * frac
        Z_new, ok = solve(guess, Z[idx], W[idx] * target[:, None])
        ok = np.asarray(ok, dtype=bool)
        good, bad = idx[ok], idx[~ok]
        Z_prev[good], lam_prev[good], has_prev[good] = Z[good], lam[good], True
        Z[good], lam[good] = np.asarray(Z_new)[ok], target[ok]
        step[good] = np.minimum(step[good] * ramp.grow, ramp.max_step)
        step[bad] *= 0.5
        active[good[lam[good] >= 1.0]] = False
    return Z, lam >= 1.0, lam
