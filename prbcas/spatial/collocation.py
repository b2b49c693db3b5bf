"""Gauss-Legendre collocation of the spatial Kirchhoff rod's equilibrium equations.

The equations (dead tip force F and moment M in the base frame; conventions in docs/guide.md):

    p′ = d3,  R′ = R û,  n′ = 0,  m′ = −p′ × n,  m = R K (u − u0),  p(0) = 0, R(0) = R_base,
    n(S) = F,  m(S) = M.

With dead loads n ≡ F, and integrating m′ from s to S gives m(s) = M + (p(S) − p(s)) × F, so the
internal force and moment are eliminated: u = K⁻¹ Rᵀ (M + (p(S) − p) × F) + u0 is algebraic, and
the unknowns are the states x = (q, p) only, with the rotation as a quaternion q and
q′ = ½ q ⊗ (0, u).

Why quaternions without a norm constraint: the quaternion kinematics preserve |q|² (a quadratic
invariant), and Gauss-Legendre collocation preserves quadratic invariants exactly, so |q| = 1 holds
at every mesh node to round-off without a constraint; R(q) is evaluated by the degree-0
homogeneous formula R(q) = (…)/|q|², so it is a proper rotation at the collocation points too. The
parametrisation has no singular rotation (unlike Euler angles or a global rotation vector).

Transcription on K equal intervals with polynomials of degree d (Legendre points τ_1..τ_d): the
unknowns of interval k are the states at its d collocation points and at its end; the equations are
the collocation conditions Σ_r C_rj x_kr = h f(x_kj) and the continuity x_{k+1} = Σ_r D_r x_kr. The
system is square (K·7·(d+1) unknowns and equations); p(S), which the moment needs everywhere, is the
last unknown. Node values converge with order 2d (superconvergence of Gauss collocation), values
between nodes with order d + 1. The position rows are divided by h so every row is O(h·|u|).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.polynomial import legendre as npleg

from ..core.caching import DerivedCache
from ..core.mesh import Mesh
from .member import Rod
from .rotations import BASE_QUATERNION, quat_times_pure, quat_to_matrix

N_STATE = 7  # quaternion (4) and position (3)


def lagrange_basis(nodes: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Values of the Lagrange polynomials on ``nodes`` at points ``t``: (len(t), len(nodes))."""
    t = np.asarray(t, dtype=float)[:, None]
    out = np.ones((t.shape[0], nodes.size))
    for a in range(nodes.size):
        for b in range(nodes.size):
            if b != a:
                out[:, a] *= (t[:, 0] - nodes[b]) / (nodes[a] - nodes[b])
    return out


def collocation_coefficients(nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """C[r, j] = L_r′(τ_j) at the collocation nodes 1..d and D[r] = L_r(1), by barycentric formulas.

    Computed here rather than by ``casadi.collocation_coeff``, whose coefficients carry errors of
    ~1e-13 (column sums of C not 0, D not summing to 1) that show up as ~1e-12·S in the tip; the
    barycentric forms with the negative-sum diagonal make both consistencies hold to round-off.
    """
    diff = nodes[:, None] - nodes[None, :]
    np.fill_diagonal(diff, 1.0)
    bary = 1.0 / diff.prod(axis=1)
    Dm = (bary[None, :] / bary[:, None]) / diff  # Dm[i, a] = L_a'(x_i), i != a
    np.fill_diagonal(Dm, 0.0)
    np.fill_diagonal(Dm, -Dm.sum(axis=1))
    C = Dm[1:, :].T  # rows r (basis), columns j (collocation nodes)
    end = bary / (1.0 - nodes)
    return C, end / end.sum()


class RodCollocation(DerivedCache):
    """The discrete equilibrium equations of one (rod, mesh), with the wrench as parameter.

    Attributes
    ----------
    n_unknowns : int
        K·7·(d + 1).
    residual : casadi.Function
        (z, w) → G(z; w), the square system (scaled as in the module notes).
    z_sym, w_sym, G_sym : casadi.SX
        The symbols and the expression of G, for IPOPT and the rootfinder.
    """

    def __init__(self, rod: Rod, mesh: Mesh):
        self.rod, self.mesh = rod, mesh
        K, d, S = mesh.intervals, mesh.degree, rod.length
        self.h = h = S / K
        self.tau = np.sort((npleg.leggauss(d)[0] + 1.0) / 2.0)
        self.nodes = np.concatenate([[0.0], self.tau])
        C, D = collocation_coefficients(self.nodes)
        self.block = N_STATE * (d + 1)
        self.n_unknowns = K * self.block
        s_col = (np.arange(K)[:, None] + self.tau[None, :]) * h  # K×d
        stiff = rod.stiffness(s_col.ravel()).reshape(K, d, 3)
        u0 = rod.curvature(s_col.ravel()).reshape(K, d, 3)

        z = ca.SX.sym("z", self.n_unknowns)
        w = ca.SX.sym("w", 6)
        F, M = w[0:3], w[3:6]
        X = ca.reshape(z, N_STATE, K * (d + 1))  # columns: interval k → d collocation states, then the end
        p_tip = X[4:7, -1]
        x_start = ca.DM(np.concatenate([BASE_QUATERNION, np.zeros(3)]))
        rows = []
        row_scale = ca.DM([1.0] * 4 + [1.0 / h] * 3)
        for k in range(K):
            cols = [x_start if k == 0 else X[:, k * (d + 1) - 1]] + [X[:, k * (d + 1) + j] for j in range(d)]
            for j in range(d):
                xq = cols[j + 1]
                q, p = xq[0:4], xq[4:7]
                R = quat_to_matrix(q)
                m = M + ca.cross(p_tip - p, F)
                u = ca.mtimes(R.T, m) / ca.DM(stiff[k, j]) + ca.DM(u0[k, j])
                f = ca.vertcat(0.5 * quat_times_pure(q, u), R[:, 2])
                slope = sum(C[r, j] * cols[r] for r in range(d + 1))
                rows.append((slope - h * f) * row_scale)
            end = sum(D[r] * cols[r] for r in range(d + 1))
            rows.append((X[:, k * (d + 1) + d] - end) * row_scale)
        G = ca.vertcat(*rows)
        self.z_sym, self.w_sym, self.G_sym = z, w, G
        self.residual = ca.Function("rod_residual", [z, w], [G], ["z", "w"], ["G"])
        self.x_start = np.asarray(x_start).ravel()
        # operators of resolution_gap: each interval's d + 1 state columns, the basis at a finer rule
        gx, gw = npleg.leggauss(d + 3)
        self._gap_cols = np.array([[k * (d + 1)] + [k * (d + 1) + 1 + j for j in range(d)] for k in range(K)])
        self._gap_basis = lagrange_basis(self.nodes, (gx + 1.0) / 2.0)
        self._gap_weights = 0.5 * h * gw


    # -- initial guesses -------------------------------------------------------------------------
    def straight_guess(self) -> np.ndarray:
        """States of the straight, untwisted rod along +x (a guess for the unloaded solve)."""
        K, d = self.mesh.intervals, self.mesh.degree
        s = self.node_arclengths()[1:]
        X = np.zeros((N_STATE, K * (d + 1)))
        X[0:4] = BASE_QUATERNION[:, None]
        X[4] = s
        return X.T.ravel()

    def node_arclengths(self) -> np.ndarray:
        """Arc length of s = 0 and of each unknown state column (collocation points, then interval end)."""
        K, h = self.mesh.intervals, self.h
        per = [(k + self.tau).tolist() + [k + 1.0] for k in range(K)]
        return np.concatenate([[0.0], np.array(per).ravel() * h])

    # -- evaluation ------------------------------------------------------------------------------
    def states(self, Z: np.ndarray) -> np.ndarray:
        """Z (N, n_unknowns) → states (N, K·(d+1), 7)."""
        Z = np.atleast_2d(Z)
        return Z.reshape(Z.shape[0], -1, N_STATE)

    def tip_states(self, Z: np.ndarray) -> np.ndarray:
        """(N, 7): quaternion and position at s = S."""
        return self.states(Z)[:, -1, :]

    def evaluate(self, Z: np.ndarray, s) -> np.ndarray:
        """States (N, len(s), 7) at arc lengths ``s`` from the collocation polynomials.

        Interval ends are returned as stored (they carry the 2d-order accuracy); other points
        interpolate the interval's polynomial (order d + 1).
        """
        s = np.atleast_1d(np.asarray(s, dtype=float))
        S = self.rod.length
        if s.ndim != 1 or not np.isfinite(s).all() or (s < 0).any() or (s > S * (1 + 1e-12)).any():
            raise ValueError(f"arc lengths s must be a 1-D array in [0, S] = [0, {S:g}] mm")
        K, d, h = self.mesh.intervals, self.mesh.degree, self.h
        Xs = self.states(Z)
        N = Xs.shape[0]
        full = np.concatenate([np.repeat(self.x_start[None, None, :], N, axis=0), Xs], axis=1)
        out = np.empty((N, s.size, N_STATE))
        t = s / h
        k = np.clip(np.floor(t).astype(int), 0, K - 1)
        tau = t - k
        at_end = np.isclose(tau, 1.0, rtol=0, atol=1e-12) | np.isclose(tau, 0.0, rtol=0, atol=1e-12)
        for i in range(s.size):
            if at_end[i]:
                node = int(round(t[i]))  # interval end index 0..K
                idx = 0 if node == 0 else node * (d + 1)
                out[:, i] = full[:, idx]
            else:
                start = 0 if k[i] == 0 else k[i] * (d + 1)
                cols = [start] + [k[i] * (d + 1) + 1 + j for j in range(d)]
                L = lagrange_basis(self.nodes, np.array([tau[i]]))[0]
                out[:, i] = np.einsum("r,nrx->nx", L, full[:, cols])
        return out

    def resolution_gap(self, Z: np.ndarray) -> np.ndarray:
        """|tip by the collocation − tip by a (d + 3)-point Gauss rule on the same q polynomials| (mm).

        Per interval, p_{k+1} − p_k is re-integrated from R(q(s)) e3 with a finer rule; the gap
        estimates the quadrature error of the discrete tip and grows without bound when the rotation
        per interval is too large for the mesh.
        """
        cols, L, weights = self._gap_cols, self._gap_basis, self._gap_weights
        Xs = self.states(Z)
        full = np.concatenate([np.repeat(self.x_start[None, None, :], Xs.shape[0], axis=0), Xs], axis=1)
        q = np.einsum("gr,nkrx->nkgx", L, full[:, cols, 0:4])  # q at the finer rule's points
        tip = np.einsum("g,nkgx->nx", weights, quat_to_matrix(q)[..., :, 2])
        return np.abs(tip - self.tip_states(Z)[:, 4:7]).max(axis=1)

    def frame_turn_bound(self, w) -> float:
        """An upper bound of the rotation within any interval under the tip wrench ``w`` without solving:
        h·(|M| + S·|F|)/min K + max_k ∫_k |u0| ds (|m(s)| <= |M| + |p(S) − p(s)|·|F|)."""
        from .frame_check import FrameCheck

        def build():
            check = self.cached("frame_check", lambda: FrameCheck(self.rod, np.arange(self.mesh.intervals + 1) *
                                                                  self.h, self.nodes))
            turn0 = (np.linalg.norm(check.u0, axis=-1) * (0.5 * check.widths / check.t.size * 2)[:, None]).sum(axis=1)
            return float(turn0.max()), float(check.stiffness.min())

        turn0, k_min = self.cached("frame_turn_bound", build)
        w = np.asarray(w, dtype=float)
        return self.h * (np.linalg.norm(w[3:6]) + self.rod.length * np.linalg.norm(w[0:3])) / k_min + turn0

    def frame_measure(self, Z: np.ndarray, W: np.ndarray):
        """(rotation per interval (N, K), frame gap (N,)) of solutions ``Z`` under tip wrenches ``W``
        (:mod:`prbcas.spatial.frame_check`), with m(s) = M + (p(S) − p(s)) × F."""
        from .frame_check import FrameCheck, cross_last  # they use lagrange_basis of this module

        check = self.cached("frame_check", lambda: FrameCheck(self.rod, np.arange(self.mesh.intervals + 1) * self.h,
                                                              self.nodes))
        Xs = self.states(Z)
        W = np.atleast_2d(np.asarray(W, dtype=float))
        full = np.concatenate([np.repeat(self.x_start[None, None, :], Xs.shape[0], axis=0), Xs], axis=1)
        columns = full[:, self._gap_cols]
        at = check.at_points(columns)
        tip = Xs[:, -1, 4:7]
        m = W[:, None, None, 3:6] + cross_last(tip[:, None, None, :] - at[..., 4:7], W[:, None, None, 0:3])
        ends = full[:, self._gap_cols[:, 0] + self.mesh.degree + 1]
        return check.measure(columns, ends, m, at[..., 0:4])


def discretise_rod(rod: Rod, mesh: Mesh | None = None) -> RodCollocation:
    """The :class:`RodCollocation` of ``rod`` on ``mesh`` (default ``Mesh()``), cached on the rod."""
    mesh = mesh or Mesh()
    if not isinstance(mesh, Mesh):
        raise ValueError(f"mesh must be a prbcas.Mesh, got {type(mesh).__name__}")
    return rod.cached(("collocation", mesh), lambda: RodCollocation(rod, mesh))
