"""Newton on the loaded rod's collocation equations with the block elimination along the rod.

The equations of :mod:`prbcas.spatial.collocation_loads` have the structure of a one-step method with a
two-point boundary condition: the rows of interval k depend on its own d + 1 states (block A_k), on the
end state of interval k − 1 (E_k) and, for k = 0 only, on the unknown base moment m(0) (P_0, the last three
unknowns); three more rows (the tip moment) depend on the last end state (T). A Newton step J Δ = −G is
solved as in :mod:`prbcas.spatial.newton`, with t = Δm(0) in place of the tip position's step:

    Δ_k = u_k − V_k e_{k−1} − Q_k t,   [u_k V_k Q_k] = A_k⁻¹ [−G_k  E_k  P_k],
    e_k = α_k + β_k t,   t from T (α_{K−1} + β_{K−1} t) = −G_tip,

with α linear in the u_k (kept as one matrix Φ so that a kept factorisation serves chord steps). The
iterates are those of exact Newton on the same equations (CasADi's sparse 'newton' up to round-off).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .collocation_loads import N_LOADED, LoadedRodCollocation
from .newton import BlockNewton


class LoadedBlockNewton(BlockNewton):
    """:class:`BlockNewton` for a :class:`LoadedRodCollocation` (module notes); the same stopping rules,
    chord steps and :meth:`solve`."""

    def __init__(self, col: LoadedRodCollocation, abstol: float, abstol_step: float, max_iter: int,
                 chord_rate: float = 0.3):
        self.col = col
        self.abstol, self.abstol_step, self.max_iter = abstol, abstol_step, max_iter
        self.chord_rate = chord_rate
        K, n, S = col.K, col.n_unknowns, N_LOADED
        B = S * (col.mesh.degree + 1)
        self.K, self.B = K, B
        z, w, G = col.z_sym, col.w_sym, col.G_sym
        J = ca.jacobian(G, z)
        r, c = (np.asarray(v) for v in J.sparsity().get_triplet())
        body = r < K * B
        k = np.where(body, r // B, K)
        own = body & (c >= k * B) & (c < (k + 1) * B)
        prev = body & (k > 0) & (c >= k * B - S) & (c < k * B)
        base = body & (k == 0) & (c >= n - 3)
        tip = ~body & (c >= K * B - S) & (c < K * B)
        if not (own | prev | base | tip).all():  # pragma: no cover - a change of the transcription
            raise RuntimeError("the loaded rod's collocation Jacobian is not block-structured as assumed")
        width = B + S + 3
        col_in_m = np.where(own, c - k * B, np.where(prev, B + c - (k * B - S), B + S + c - (n - 3)))
        self._body = body
        self._target = (k[body] * B + r[body] % B) * width + col_in_m[body]
        self._tip_target = (r[~body] - K * B) * S + (c[~body] - (K * B - S))
        self._M = np.zeros((K, B, width))
        self._T = np.zeros((3, S))
        self._z, self._w = np.zeros(n), np.zeros(col.n_params)
        self._g, self._nz = np.zeros(n), np.zeros(r.size)
        self._calls = []
        for fn, out in ((ca.Function("loaded_rod_G", [z, w], [G]), self._g),
                        (ca.Function("loaded_rod_jacobian_nonzeros", [z, w], [J.nz[:]]), self._nz)):
            buf, call = fn.buffer()
            buf.set_arg(0, memoryview(self._z))
            buf.set_arg(1, memoryview(self._w))
            buf.set_res(0, memoryview(out))
            self._calls.append((buf, call))

    def factorise(self, z, w) -> dict:
        """A_k⁻¹, V_k, Q_k, the β recursion, Φ and the 3 × 3 solve of the tip moment."""
        K, B, S = self.K, self.B, N_LOADED
        self._z[:], self._w[:] = z, w
        self._calls[1][1]()
        M, T = self._M, self._T
        M.reshape(-1)[self._target] = self._nz[self._body]
        T.reshape(-1)[self._tip_target] = self._nz[~self._body]
        A_inv = np.linalg.inv(M[:, :, :B])
        VQ = A_inv @ M[:, :, B:]
        V, Q = VQ[:, :, :S], VQ[:, :, S:]
        end = slice(B - S, B)
        beta_prev = np.zeros((K, S, 3))
        beta = np.zeros((S, 3))
        Phi = np.zeros((K, S, K * S))
        row = np.zeros((S, K * S))
        for k in range(K):
            beta_prev[k] = beta
            beta = -Q[k, end] - V[k, end] @ beta
            row = -V[k, end] @ row
            row[:, k * S:(k + 1) * S] += np.eye(S)
            Phi[k] = row
        return {"A_inv": A_inv, "V": V, "Q": Q, "beta_prev": beta_prev, "T": T.copy(),
                "tip": np.linalg.inv(T @ beta), "Phi": Phi.reshape(K * S, K * S)}

    def apply(self, f: dict, g) -> np.ndarray:
        """Δ solving J Δ = −g with the factorisation ``f`` of J."""
        K, B, S = self.K, self.B, N_LOADED
        u = -np.einsum("kab,kb->ka", f["A_inv"], g[:K * B].reshape(K, B))
        alpha = (f["Phi"] @ u[:, B - S:].ravel()).reshape(K, S)
        t = f["tip"] @ (-g[K * B:] - f["T"] @ alpha[-1])
        alpha_prev = np.concatenate([np.zeros((1, S)), alpha[:-1]])
        body = u - np.einsum("kbe,ke->kb", f["V"], alpha_prev + f["beta_prev"] @ t) - f["Q"] @ t
        return np.concatenate([body.ravel(), t])
