"""The Lagrange basis of the collocation and the sparse operators built from it.

Within an interval θ is the polynomial of degree d through its values at the d+1 Gauss-Lobatto
nodes (:func:`lobatto_nodes`); :func:`lagrange_basis` gives that basis and its derivative at any
points. Every operator of :class:`prbcas.planar.collocation.Collocation` is one (points × (d+1))
block of it shared by all intervals (:func:`block_operator`, O(K) storage), and
:func:`load_hessian_operator` maps the load coefficients c to the nonzeros of Bᵀ diag(c) B, the
load part of the Hessian ∇²Π_h used by the Newton engine (:mod:`prbcas.planar.newton_system`).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.polynomial import legendre as npleg


def lobatto_nodes(d: int) -> np.ndarray:
    """d+1 Gauss-Lobatto nodes on [0, 1] (the ends and the roots of P_d′)."""
    if d == 1:
        return np.array([0.0, 1.0])
    inner = np.sort(npleg.Legendre.basis(d).deriv().roots().real)
    return np.concatenate([[0.0], (inner + 1.0) / 2.0, [1.0]])


def lagrange_basis(nodes: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Values and derivatives of the Lagrange basis on ``nodes`` at points ``t``: (len(t), len(nodes))."""
    t = np.asarray(t, dtype=float)
    n = len(nodes)
    L = np.ones((t.size, n))
    dL = np.zeros((t.size, n))
    for a in range(n):
        others = [b for b in range(n) if b != a]
        denom = np.prod([nodes[a] - nodes[b] for b in others])
        for b in others:
            L[:, a] *= (t - nodes[b])
        L[:, a] /= denom
        for c in others:
            term = np.ones(t.size)
            for b in others:
                if b != c:
                    term *= (t - nodes[b])
            dL[:, a] += term
        dL[:, a] /= denom
    return L, dL


def block_operator(L: np.ndarray, node_index: np.ndarray, scale: np.ndarray | None = None) -> ca.DM:
    """The block-diagonal operator θ_full → values at p points per interval, as a sparse CasADi
    matrix (K·p × (K·d + 1), K·p·(d+1) nonzeros).

    ``L`` (p × (d+1)) is the block of every interval; ``node_index`` (K × (d+1)) the indices of
    each interval's nodes in θ_full (θ(0) = 0 first); ``scale`` (K,), if given, multiplies block k
    (e.g. 1/h_k for θ′ on intervals of different widths).
    """
    K, d = node_index.shape[0], node_index.shape[1] - 1
    p = L.shape[0]
    rows = (np.arange(K)[:, None, None] * p + np.arange(p)[None, :, None]) + 0 * np.arange(d + 1)
    cols = node_index[:, None, :] + 0 * rows
    vals = np.broadcast_to(L[None], rows.shape)
    if scale is not None:
        vals = vals * np.asarray(scale, dtype=float)[:, None, None]
    return ca.DM.triplet(rows.ravel().tolist(), cols.ravel().tolist(), ca.DM(vals.ravel()), K * p, K * d + 1)


def load_hessian_operator(B: ca.DM, Hsp: ca.Sparsity) -> ca.DM:
    """M (nnz(H) × Gauss points, sparse) with nonzeros(Bᵀ diag(c) B) = M·c on the sparsity Hsp.

    Entry (ij, q) is B_qi·B_qj; Gauss point q sees only the d+1 nodes of its interval, so M has
    (d+1)² nonzeros per point: O(K) storage (a dense M would be nnz(H) × K·d).
    """
    n_rows, n = B.shape
    Bs = B.sparsity()
    q_of, i_of = (np.asarray(v) for v in Bs.get_triplet())  # nonzeros of B, column-major
    vals = np.asarray(B.nonzeros())
    order = np.argsort(q_of, kind="stable")  # group the nonzeros by Gauss point (row of B)
    q_sorted, i_sorted, v_sorted = q_of[order], i_of[order], vals[order]
    starts = np.searchsorted(q_sorted, np.arange(n_rows + 1))
    rows_h, cols_h = (np.asarray(v) for v in Hsp.get_triplet())
    key_h = cols_h.astype(np.int64) * n + rows_h  # sorted: column-major order of the nonzeros
    trip_r, trip_c, trip_v = [], [], []
    width = int(np.diff(starts).max()) if n_rows else 0
    for k in range(width):  # vectorised over Gauss points: pairs (a, b) of each point's nodes
        for m in range(width):
            has = (np.diff(starts) > max(k, m))
            q = np.flatnonzero(has)
            ia, ib = i_sorted[starts[q] + k], i_sorted[starts[q] + m]
            nz = np.searchsorted(key_h, ib.astype(np.int64) * n + ia)
            if not (np.all(nz < key_h.size) and np.array_equal(key_h[nz], ib.astype(np.int64) * n + ia)):
                raise ValueError("the Hessian sparsity does not contain the structure Bᵀ diag(c) B")
            trip_r.append(nz)
            trip_c.append(q)
            trip_v.append(v_sorted[starts[q] + k] * v_sorted[starts[q] + m])
    r, c, v = (np.concatenate(x) for x in (trip_r, trip_c, trip_v))
    return ca.DM.triplet(r.tolist(), c.tolist(), ca.DM(v), Hsp.nnz(), n_rows)
