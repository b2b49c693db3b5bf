"""Checks of a function of arc length over a whole interval, not only at sample points.

A property of the member (EI(s), κ0(s), or a sub-expression of one, such as a denominator) is
sampled on a dense grid, and every local minimum of the samples is then refined by a golden-section
search inside its bracket of neighbouring samples. This finds a zero of a denominator such as
``(s - 2.0013)`` or ``(s - 2.0013)**2`` that falls between two samples, or a dip of EI below zero
narrower than the grid spacing, which plain sampling misses: a wrong number that looks right is
worse than an error (issue 8).

The functions here are pure NumPy; :mod:`prbcas.expressions` and :mod:`prbcas.beam` use them.
"""

from __future__ import annotations

import numpy as np

#: Default number of samples on [lo, hi] before refinement.
SAMPLES = 2001
#: Golden-section iterations per bracket: 0.618**90 ≈ 1.6e-19, below the spacing of doubles.
_GOLDEN_ITERATIONS = 90
#: At most this many local minima of the samples are refined (the smallest ones).
_MAX_BRACKETS = 64
_INV_PHI = (np.sqrt(5.0) - 1.0) / 2.0


def _values(fn, s: np.ndarray) -> np.ndarray:
    with np.errstate(all="ignore"):
        v = np.asarray(fn(s), dtype=float)
    if v.shape != s.shape:
        v = np.broadcast_to(v, s.shape).astype(float)
    return v


def refined_minimum(fn, lo: float, hi: float, samples: int = SAMPLES) -> tuple[float, float]:
    """Smallest value of ``fn`` on [lo, hi], with each local minimum of the samples refined.

    Parameters
    ----------
    fn : callable
        Vectorised function of a float array ``s`` returning an array of the same shape. NaN values
        are ignored (they are reported by the finiteness checks of the callers).
    lo, hi : float
        The interval (``lo <= hi``).
    samples : int
        Grid points before refinement (>= 3).

    Returns
    -------
    (s_min, f_min) : tuple of float
        Where the smallest value found lies and that value; ``(lo, nan)`` if every value is NaN.

    Notes
    -----
    Each local minimum i of the samples (endpoints included) is bracketed by [s_{i-1}, s_{i+1}]
    (clipped to [lo, hi]) and refined by golden-section search, which converges to the bracket's
    minimum for a function unimodal in the bracket, as |d(s)| is near a simple or double zero of a
    smooth d(s). The result is an upper bound of the true minimum, exact up to round-off when the
    minimum lies in a refined bracket. A feature narrower than the sample spacing that leaves no
    trace in the samples (no local minimum there) cannot be found by this or any sampling method.
    """
    if hi < lo:
        raise ValueError(f"need lo <= hi, got [{lo!r}, {hi!r}]")
    s = np.linspace(lo, hi, max(int(samples), 3)) if hi > lo else np.array([float(lo)])
    v = _values(fn, s)
    if np.isnan(v).all():
        return float(lo), float("nan")
    w = np.where(np.isnan(v), np.inf, v)
    best = int(np.argmin(w))
    s_best, v_best = float(s[best]), float(w[best])
    if s.size < 3 or v_best == -np.inf:
        return s_best, v_best
    left = np.concatenate([[np.inf], w[:-1]])
    right = np.concatenate([w[1:], [np.inf]])
    # local minima, strict on at least one side (a flat stretch has nothing to refine)
    idx = np.flatnonzero((w <= left) & (w <= right) & ((w < left) | (w < right)) & np.isfinite(w))
    if idx.size == 0:
        return s_best, v_best
    if idx.size > _MAX_BRACKETS:
        idx = idx[np.argsort(w[idx], kind="stable")[:_MAX_BRACKETS]]
    a = s[np.maximum(idx - 1, 0)].copy()
    b = s[np.minimum(idx + 1, s.size - 1)].copy()
    c = b - _INV_PHI * (b - a)
    d = a + _INV_PHI * (b - a)
    fc, fd = _values(fn, c), _values(fn, d)
    for _ in range(_GOLDEN_ITERATIONS):
        fc_ = np.where(np.isnan(fc), np.inf, fc)
        fd_ = np.where(np.isnan(fd), np.inf, fd)
        go_left = fc_ < fd_
        # keep [a, d] where f(c) < f(d), else [c, b]
        b = np.where(go_left, d, b)
        a = np.where(go_left, a, c)
        new_c = b - _INV_PHI * (b - a)
        new_d = a + _INV_PHI * (b - a)
        # one of the two interior points is reused; re-evaluating both keeps the code simple and
        # costs a few hundred vectorised evaluations at most
        c, d = new_c, new_d
        fc, fd = _values(fn, c), _values(fn, d)
        if np.all(b - a <= 4 * np.finfo(float).eps * np.maximum(np.abs(a), np.abs(b)) + 1e-300):
            break
    cand_s = np.concatenate([c, d])
    cand_v = np.concatenate([fc, fd])
    cand_v = np.where(np.isnan(cand_v), np.inf, cand_v)
    j = int(np.argmin(cand_v))
    if cand_v[j] < v_best:
        return float(cand_s[j]), float(cand_v[j])
    return s_best, v_best


def finite_scale(values: np.ndarray) -> float:
    """Largest finite |value| (1.0 if there is none or it is 0): the scale of a relative test."""
    v = np.abs(np.asarray(values, dtype=float))
    v = v[np.isfinite(v)]
    m = float(v.max()) if v.size else 0.0
    return m if m > 0 else 1.0
