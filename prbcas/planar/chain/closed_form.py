"""The PRB chain in closed form, in NumPy, batched over loads: O(n) per configuration.

With the absolute segment angles θ_j = φ_1 + … + φ_j (θ = Lφ, L the lower-triangular matrix of
ones, φ = Dθ with D its bidiagonal inverse), the tip pose of Eq. (5)-(6) and its Jacobian are

    x̂ = l0 + Σ l_j cos θ_j,   ŷ = Σ l_j sin θ_j,   θ̂ = θ_n + φ_{n+1},
    ∂x̂/∂φ_i = −Σ_{j≥i} l_j sin θ_j,   ∂ŷ/∂φ_i = Σ_{j≥i} l_j cos θ_j,   ∂θ̂/∂φ_i = 1,

so J and the joint torques τ = Jᵀw of Eq. (7), τ_i = m + Σ_{j≥i} l_j (fy cos θ_j − fx sin θ_j), are
reverse cumulative sums. The chain's potential V = ½(φ − φ0)ᵀK(φ − φ0) − wᵀp̂ has, in θ, the gradient
Dᵀ K (Dθ − φ0) + l∘(fx sin θ − fy cos θ) − m e_n and the *tridiagonal* Hessian

    ∇²_θ V = DᵀKD + diag(l_j (fx cos θ_j + fy sin θ_j)),

congruent (by the invertible D) to the Hessian in φ, K − ∂(Jᵀw)/∂φ: its LDLᵀ pivots are positive
exactly when the equilibrium is stable (Sylvester's law of inertia). Newton on this system costs
O(n) per load (:mod:`prbcas.planar.chain.newton`).

The CasADi Functions of :mod:`prbcas.planar.chain.symbolic` stay the symbolic reference (and what is
exported); the tests compare these closed forms with them.
"""

from __future__ import annotations

import numpy as np


class ChainArrays:
    """The parameters of one chain as arrays, and its closed-form functions over batches.

    Parameters
    ----------
    lengths, stiffness, phi0 : ndarray (n,)
    tip_offset, base_length : float
    """

    def __init__(self, lengths, stiffness, phi0, tip_offset: float, base_length: float):
        self.l = np.asarray(lengths, dtype=float)
        self.k = np.asarray(stiffness, dtype=float)
        self.phi0 = np.asarray(phi0, dtype=float)
        self.offset, self.l0 = float(tip_offset), float(base_length)
        self.n = self.l.size
        # DᵀKD: diagonal k_j + k_{j+1} (k_{n+1} = 0), off-diagonal −k_{j+1}; the same for every load
        self.hess_diag0 = self.k + np.append(self.k[1:], 0.0)
        self.hess_off = -self.k[1:]
        self.k_max = float(self.k.max())

    # -- kinematics (Eq. 5-7) -----------------------------------------------------------------------
    @staticmethod
    def angles(Phi: np.ndarray) -> np.ndarray:
        """θ = cumsum(φ) per row (N×n)."""
        return np.cumsum(Phi, axis=1)

    @staticmethod
    def relative(Theta: np.ndarray) -> np.ndarray:
        """φ = Dθ per row (N×n)."""
        Phi = Theta.copy()
        Phi[:, 1:] -= Theta[:, :-1]
        return Phi

    @staticmethod
    def trig(Theta: np.ndarray):
        """(cos θ, sin θ): computed once per configuration and passed to the functions below."""
        return np.cos(Theta), np.sin(Theta)

    def tip(self, Theta: np.ndarray, cs=None) -> np.ndarray:
        """p̂ = [x̂, ŷ, θ̂] (N×3) from absolute angles (Eq. 6)."""
        c, s = cs or self.trig(Theta)
        return np.column_stack([self.l0 + c @ self.l, s @ self.l, Theta[:, -1] + self.offset])

    def jacobian(self, Theta: np.ndarray, cs=None) -> np.ndarray:
        """J = ∂p̂/∂φ (N×3×n) from absolute angles: reverse cumulative sums."""
        c, s = cs or self.trig(Theta)
        J = np.empty((Theta.shape[0], 3, self.n))
        J[:, 0] = -reverse_cumsum(self.l * s)
        J[:, 1] = reverse_cumsum(self.l * c)
        J[:, 2] = 1.0
        return J

    def torques(self, Theta: np.ndarray, W: np.ndarray, cs=None) -> np.ndarray:
        """τ = J(φ)ᵀw (N×n), Eq. (7), from absolute angles and wrenches W (N×3)."""
        c, s = cs or self.trig(Theta)
        lever = (W[:, 1:2] * c - W[:, 0:1] * s) * self.l
        return reverse_cumsum(lever) + W[:, 2:3]

    def torques_from_chords(self, dx: np.ndarray, dy: np.ndarray, W: np.ndarray) -> np.ndarray:
        """τ = J(φ)ᵀw (N×n), Eq. (7), with each link's direction given by a vector (dx_j, dy_j) along it
        (any length): cos θ_j = dx_j/r_j, sin θ_j = dy_j/r_j, r_j = √(dx_j² + dy_j²), so
        τ_i = m + Σ_{j≥i} (l_j/r_j)(fy dx_j − fx dy_j), with no trigonometric call. The chords of
        Eq. (10) between consecutive joints on a shape are such vectors for the chain placed on it."""
        lever = W[:, 1:2] * dx
        lever -= W[:, 0:1] * dy
        lever *= self.l
        r = dx * dx
        r += dy * dy
        lever /= np.sqrt(r, out=r)  # not hypot, whose care for overflow costs ten times as much
        return reverse_cumsum(lever) + W[:, 2:3]

    # -- potential, its gradient and Hessian in θ -----------------------------------------------
    def energy(self, Theta: np.ndarray, W: np.ndarray, cs=None) -> np.ndarray:
        """V = ½(φ − φ0)ᵀK(φ − φ0) − wᵀp̂ per row (N,)."""
        dphi = self.relative(Theta) - self.phi0
        return 0.5 * (dphi**2) @ self.k - np.einsum("ij,ij->i", W, self.tip(Theta, cs))

    def residual(self, Theta: np.ndarray, W: np.ndarray, cs=None):
        """(r, scale): r = K(φ − φ0) − Jᵀw (N×n) and the scale max k·(1 + ‖φ − φ0‖∞) + ‖Jᵀw‖∞ (N,)."""
        dphi = self.relative(Theta) - self.phi0
        tau = self.torques(Theta, W, cs)
        scale = self.k_max * (1.0 + np.abs(dphi).max(axis=1)) + np.abs(tau).max(axis=1)
        return self.k * dphi - tau, scale

    def relative_residual(self, Theta: np.ndarray, W: np.ndarray, cs=None) -> np.ndarray:
        """‖K(φ − φ0) − Jᵀw‖∞ / scale per row (inf where not finite)."""
        r, scale = self.residual(Theta, W, cs)
        with np.errstate(invalid="ignore"):
            out = np.abs(r).max(axis=1) / scale
        return np.where(np.isfinite(out), out, np.inf)

    def gradient_theta(self, Theta: np.ndarray, W: np.ndarray, cs=None) -> np.ndarray:
        """∇_θ V = DᵀK(Dθ − φ0) + l∘(fx sin θ − fy cos θ) − m e_n (N×n)."""
        c, s = cs or self.trig(Theta)
        v = self.k * (self.relative(Theta) - self.phi0)
        g = v.copy()
        g[:, :-1] -= v[:, 1:]
        g += (W[:, 0:1] * s - W[:, 1:2] * c) * self.l
        g[:, -1] -= W[:, 2]
        return g

    def hessian_diagonal(self, Theta: np.ndarray, W: np.ndarray, cs=None) -> np.ndarray:
        """Diagonal of ∇²_θ V (N×n); its off-diagonal is :attr:`hess_off` for every load."""
        c, s = cs or self.trig(Theta)
        return self.hess_diag0 + (W[:, 0:1] * c + W[:, 1:2] * s) * self.l

    def pivots(self, Theta: np.ndarray, W: np.ndarray, cs=None) -> np.ndarray:
        """LDLᵀ pivots of ∇²_θ V (N×n): all positive exactly when the equilibrium is stable."""
        return tridiagonal_ldl(self.hessian_diagonal(Theta, W, cs), self.hess_off)

    def stable(self, Theta: np.ndarray, W: np.ndarray, cs=None) -> np.ndarray:
        """True where every pivot exceeds 1e-12·max k (∇²V positive definite)."""
        return positive_pivots(self.pivots(Theta, W, cs), self.k_max)

    def convex(self, W: np.ndarray) -> np.ndarray:
        """True where V is strictly convex in θ for *every* configuration under the wrench.

        ∇²_θ V ⪰ DᵀKD − diag(l_j |f|) (|cos|, |sin| <= 1 in the load term), so when that matrix is
        positive definite V has exactly one stationary point, its global minimum: Newton from any
        guess finds the equilibrium the load continuation would reach, and no other exists.
        """
        f = np.hypot(W[:, 0], W[:, 1])
        return positive_pivots(tridiagonal_ldl(self.hess_diag0 - f[:, None] * self.l, self.hess_off), self.k_max)


def positive_pivots(d: np.ndarray, k_max: float) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return np.isfinite(d).all(axis=1) & (d.min(axis=1) > 1e-12 * k_max)


def reverse_cumsum(A: np.ndarray) -> np.ndarray:
    """Σ_{j≥i} A_j along the rows."""
    return np.cumsum(A[:, ::-1], axis=1)[:, ::-1]


def tridiagonal_ldl(diag: np.ndarray, off: np.ndarray) -> np.ndarray:
    """Pivots d of the LDLᵀ factorisation of symmetric tridiagonal matrices (rows of ``diag``, N×n;
    the off-diagonal ``off`` (n−1,) shared by all)."""
    d = np.array(diag, dtype=float, order="F")
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for j in range(1, d.shape[1]):
            d[:, j] -= off[j - 1] ** 2 / d[:, j - 1]
    return d


def tridiagonal_solve(diag: np.ndarray, off: np.ndarray, rhs: np.ndarray):
    """Solve T x = rhs for symmetric tridiagonal T per row (the Thomas algorithm, LDLᵀ, no pivoting).

    Returns (x, pivots), both N×n. Without pivoting the factorisation exists whenever the leading
    minors are non-zero (always for a positive definite T); a zero pivot gives non-finite entries,
    which the caller treats as a failed step.
    """
    n = diag.shape[1]
    # columns are the loop variable: work on transposed, contiguous rows
    d = np.array(diag.T, dtype=float)
    y = np.array(rhs.T, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for j in range(1, n):
            ratio = off[j - 1] / d[j - 1]
            d[j] -= ratio * off[j - 1]
            y[j] -= ratio * y[j - 1]
        y[n - 1] /= d[n - 1]
        for j in range(n - 2, -1, -1):
            y[j] = (y[j] - off[j] * y[j + 1]) / d[j]
    return y.T, d.T
