"""Least squares for stacks of small tall systems, vectorised over the stack (Householder QR).

The wrench estimate ŵ = J⁻ᵀKΔφ (below Eq. 16) is, for n >= 3 joints, the least-squares solution of
Jᵀŵ = KΔφ, one n×3 system per load. ``numpy.linalg.pinv`` solves each by an SVD in its own LAPACK
call, which for thousands of small systems costs far more than the arithmetic; three Householder
reflections applied to the whole stack at once cost a few NumPy operations on N×n arrays. QR is
backward stable like the SVD, and for a full-column-rank system both give the one least-squares
solution (to rounding); rank-deficient systems are the caller's to route to ``pinv`` (its
minimum-norm solution).
"""

from __future__ import annotations

import numpy as np


def tall_least_squares(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x minimising ‖A x − b‖₂ for each system of a stack, A of full column rank.

    Parameters
    ----------
    A : ndarray (N, m, k), m >= k
        The systems' matrices, each of rank k (not checked: a zero pivot gives inf or NaN).
    b : ndarray (N, m)

    Returns
    -------
    ndarray (N, k)
    """
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    if A.ndim != 3 or b.shape != A.shape[:2] or A.shape[1] < A.shape[2]:
        raise ValueError(f"A must be (N, m, k) with m >= k and b (N, m); got {A.shape} and {b.shape}")
    k = A.shape[2]
    # Columns as separate (m, N) arrays, the stack last: every operation below is on contiguous
    # rows of length N, and the reductions run down the m rows.
    cols = [np.ascontiguousarray(A[:, :, j].T) for j in range(k)]
    rhs = np.ascontiguousarray(b.T)
    for j in range(k):  # reflection j zeroes column j below the diagonal, in every system at once
        x = cols[j][j:]
        norm = np.sqrt(np.einsum("mn,mn->n", x, x))
        v = x.copy()
        v[0] += np.where(x[0] >= 0, norm, -norm)  # v = x − α e₁, α = −sign(x₁)‖x‖ (no cancellation)
        vv = np.einsum("mn,mn->n", v, v)
        beta = np.divide(2.0, vv, out=np.zeros_like(vv), where=vv > 0)
        for c in [*cols[j:], rhs]:
            tail = c[j:]
            tail -= v * (beta * np.einsum("mn,mn->n", v, tail))
    x = np.empty((k, A.shape[0]))
    for i in reversed(range(k)):  # R x = Qᵀb, R the upper k×k block
        acc = rhs[i].copy()
        for l in range(i + 1, k):
            acc -= cols[l][i] * x[l]
        x[i] = acc / cols[i][i]
    return x.T
