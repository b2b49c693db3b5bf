"""LDLᵀ without pivoting on the envelope of a sparse symmetric matrix, written out as scalar code.

The compiled Newton engine (:mod:`prbcas.planar.newton`) factorises the collocation Hessian ∇²Π_h
with this straight-line SX code instead of a general sparse LDLᵀ, whose loops cost most of the
compiled time otherwise.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def envelope_ldl(h_sp: ca.Sparsity) -> tuple[ca.Function, ca.Function]:
    """LDLᵀ without pivoting on the envelope of H, written out as scalar (SX) code: the Functions
    H → F (the factors L and D as one vector) and (F, g) → H⁻¹g.

    Row i of the collocation Hessian is nonzero from the first node of its interval on, and LDLᵀ
    fills in nothing outside that envelope, so the factorisation costs Σᵢ (i − firstᵢ)² ≈ K·d³/3
    operations: straight-line code several times faster, once compiled, than a general sparse
    LDLᵀ. Like CasADi's 'ldl' it does not pivot: a zero pivot gives a non-finite step, which the
    iteration treats as a failure.
    """
    n = h_sp.size1()
    rows, cols = (np.asarray(v) for v in h_sp.get_triplet())
    first = np.arange(n)
    np.minimum.at(first, np.maximum(rows, cols), np.minimum(rows, cols))
    first = np.minimum.accumulate(first[::-1])[::-1]  # an envelope: first is non-decreasing
    entries = [(i, j) for i in range(n) for j in range(first[i], i)]  # L below the diagonal
    H = ca.SX.sym("H", h_sp)
    lower = {(int(r), int(c)): H[int(r), int(c)] for r, c in zip(rows, cols) if r >= c}
    L, D = {}, [None] * n
    for i in range(n):
        for j in range(first[i], i):
            acc = lower.get((i, j), 0)
            for k in range(max(first[i], first[j]), j):
                acc -= L[i, k] * L[j, k] * D[k]
            L[i, j] = acc / D[j]
        acc = lower.get((i, i), 0)
        for k in range(first[i], i):
            acc -= L[i, k] * L[i, k] * D[k]
        D[i] = acc
    factor = ca.Function("prbcas_ldl_factor", [H], [ca.vertcat(*[L[e] for e in entries], *D)])

    F, g = ca.SX.sym("F", len(entries) + n), ca.SX.sym("g", n)
    Ls = {e: F[q] for q, e in enumerate(entries)}
    Ds = [F[len(entries) + i] for i in range(n)]
    y = [None] * n
    for i in range(n):  # L y = g
        acc = g[i]
        for k in range(first[i], i):
            acc -= Ls[i, k] * y[k]
        y[i] = acc
    below = [[] for _ in range(n)]  # rows j > i of column i inside the envelope
    for (i, j) in entries:
        below[j].append(i)
    x = [None] * n
    for i in reversed(range(n)):  # D Lᵀ x = y
        acc = y[i] / Ds[i]
        for j in below[i]:
            acc -= Ls[j, i] * x[j]
        x[i] = acc
    return factor, ca.Function("prbcas_ldl_solve", [F, g], [ca.vertcat(*x)])
