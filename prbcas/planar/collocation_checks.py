"""A-posteriori checks of accepted collocation solutions: resolution and stability (NumPy).

:class:`PosterioriChecks` is part of :class:`prbcas.planar.collocation.Collocation`. The resolution
gap compares the d-point tip quadrature with a finer rule on the same θ polynomial; the stability
test asks whether the discrete energy's Hessian ∇²Π_h = H0 + Bᵀ diag(c) B is positive definite, by a
bound on the compressive part max(−c) first and a factorisation only where the bound does not decide.
The Newton engine computes the same compression and gap inside its graph (:mod:`prbcas.planar.newton_system`).
"""

from __future__ import annotations

import casadi as ca
import numpy as np


class PosterioriChecks:
    """Checks of solutions Z (N × K·d) of a :class:`~prbcas.planar.collocation.Collocation`.

    Uses the collocation's ``hessian``, ``theta_operator``, ``quad_w``, the blocks ``_Lq``, ``_L_hi``
    and weights ``_w_hi``, :meth:`tips` and ``_at_points`` (:class:`~.collocation_shape.ShapeEvaluation`),
    :attr:`DENSE_LIMIT`, ``cached`` and ``_stability_bound``.
    """

    def resolution_gap(self, Z: np.ndarray) -> np.ndarray:
        """|tip by the d-point Gauss rule − tip by a (d+3)-point rule| (mm), per solution row of ``Z``.

        Both integrate cos θ and sin θ of the same θ polynomial, so the gap estimates the quadrature
        error of the discrete tip; it grows without bound when the rotation per interval is too large
        for the mesh (many radians), where the discrete solution no longer represents the elastica.
        """
        Z = np.atleast_2d(Z)
        lo = self.tips(Z)[:, :2]
        ang = self._at_points(Z, self._L_hi)
        hi = np.column_stack([np.cos(ang) @ self._w_hi, np.sin(ang) @ self._w_hi])
        return np.abs(lo - hi).max(axis=1)

    def compression(self, Z: np.ndarray, W: np.ndarray) -> np.ndarray:
        """max_j(−c_j), c_j = ω_j (fx cos θ_j + fy sin θ_j), per row of Z, W: the compressive part of
        ∇²Π_h = H0 + Bᵀ diag(c) B (:meth:`unstable`)."""
        Z, W = np.atleast_2d(Z), np.atleast_2d(W)
        theta_q = self._at_points(Z, self._Lq)
        c = self.quad_w[None, :] * (W[:, :1] * np.cos(theta_q) + W[:, 1:2] * np.sin(theta_q))
        return np.max(-c, axis=1)

    def unstable(self, Z: np.ndarray, W: np.ndarray, compression: np.ndarray | None = None) -> np.ndarray:
        """True where the discrete energy's Hessian ∇²Π_h is not positive definite (a saddle or maximum).

        ∇²Π_h = H0 + Bᵀ diag(c) B with c_j = ω_j (fx cos θ_j + fy sin θ_j): when the compressive part
        max(−c) (:meth:`compression`, or as given, e.g. by the Newton engine) is below half of
        λ_min(H0)/λ_max(BᵀB), positive definiteness is guaranteed and nothing is factorised; the other
        loads get a Cholesky factorisation of the exact Hessian.
        """
        Z, W = np.atleast_2d(Z), np.atleast_2d(W)
        if compression is None:
            compression = self.compression(Z, W)
        out = np.zeros(Z.shape[0], dtype=bool)
        for q in np.flatnonzero(np.asarray(compression) >= 0.5 * self._bound()):
            out[q] = not self._positive_definite(self.hessian(Z[q], W[q]))
        return out

    def _bound(self) -> float:
        """λ_min(H0)/λ_max(BᵀB), the compression below which ∇²Π_h is surely positive definite
        (dense, computed once, up to :attr:`DENSE_LIMIT` unknowns; 0 above: every load with any
        compression is then factorised)."""
        if self._stability_bound is None:
            n = self.n_unknowns
            if n > self.DENSE_LIMIT:
                self._stability_bound = 0.0
            else:
                H0 = np.asarray(self.hessian(np.zeros(n), np.zeros(self.n_params)))
                B = np.asarray(ca.DM(self.theta_operator).full())[:, 1:]
                self._stability_bound = np.linalg.eigvalsh(H0)[0] / np.linalg.eigvalsh(B.T @ B)[-1]
        return self._stability_bound

    def _positive_definite(self, H) -> bool:
        """Whether the sparse Hessian H is positive definite: a Cholesky factorisation (dense, small
        meshes) or the inertia of CasADi's sparse LDLᵀ (Sylvester's law; banded, O(K))."""
        if self.n_unknowns <= self.DENSE_LIMIT:
            try:
                np.linalg.cholesky(np.asarray(ca.DM(H).full()))
                return True
            except np.linalg.LinAlgError:
                return False
        H = ca.DM(H)
        solver = self.cached("ldl", lambda: ca.Linsol("stability_ldl", "ldl", H.sparsity()))
        solver.sfact(H)
        solver.nfact(H)
        return solver.neig(H) == 0
