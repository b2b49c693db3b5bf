"""Collocation of the spatial rod with loads along it: point wrenches at arcs and a distributed force.

With dead loads along the rod (all in the base frame) the internal force is known in closed form,

    n(s) = F + Σ_{s_j > s} f_j + ∫_s^S q(σ) dσ = A(s) p          (:meth:`LoadLayout.force_operator`),

p the load's parameter vector [tip wrench, point wrenches in arc order, distributed coefficients], but the
internal moment no longer is (m′ = −p′ × n with n varying along s), so it is a state beside the
quaternion q and the position p:

    q′ = ½ q ⊗ (0, u),  p′ = d3,  m′ = −d3 × n(s),  u = K⁻¹ Rᵀ m + u0,
    q(0) = q_base, p(0) = 0, m(0) unknown,   m(S⁻) = M + m_S,   m(s_j⁺) = m(s_j⁻) − m_j at each s_j < S,

(m_S a point moment at the tip). The mesh has a knot at every load arc (:meth:`prbcas.Mesh.knots`), so
the jumps of m (point moments) and of m′ (point forces) fall on interval ends and every interval's
solution is smooth: the accuracy of the tip-only mesh is kept. The transcription is that of
:mod:`prbcas.spatial.collocation` (Gauss-Legendre, degree d, interval k of width h_k): per interval the
states at its d collocation points and its end (10 each), then m(0) as the last 3 unknowns; the equations
are the collocation and continuity rows (with the jump of m at a load knot) and the 3 rows of the tip
moment. Rows are scaled to be rotations: q rows by 1, p rows by 1/h_k, m rows by h_k/EI_min. The system
is square: 10·K(d + 1) + 3 unknowns and equations. It is solved by CasADi's sparse Newton rootfinder or
IPOPT (:mod:`prbcas.spatial.solvers`), with the same acceptance and a-posteriori checks as the tip-only
rod.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.polynomial import legendre as npleg

from ..core.caching import LAYOUTS_KEPT, DerivedCache
from ..core.member_loads import LoadLayout
from ..core.mesh import Mesh
from .collocation import collocation_coefficients, lagrange_basis
from .frame_check import FrameCheck
from .member import Rod
from .rotations import BASE_QUATERNION, quat_times_pure, quat_to_matrix

N_LOADED = 10  # quaternion (4), position (3), internal moment (3)


class LoadedRodCollocation(DerivedCache):
    """The discrete equilibrium equations of one (rod, mesh, load layout), the load's parameters as parameter.

    Attributes
    ----------
    layout : LoadLayout
    knots : ndarray (K + 1,)
        Interval ends, with a knot at every load arc.
    n_unknowns, n_params : int
    residual : casadi.Function
        (z, p) → G(z; p).
    z_sym, w_sym, G_sym : casadi.SX
    """

    def __init__(self, rod: Rod, mesh: Mesh, layout: LoadLayout):
        self.rod, self.mesh, self.layout = rod, mesh, layout
        d, S = mesh.degree, rod.length
        self.knots = knots = mesh.knots(S, layout.breakpoints)
        self.widths = h = np.diff(knots)
        self.K = K = h.size
        self.tau = np.sort((npleg.leggauss(d)[0] + 1.0) / 2.0)
        self.nodes = np.concatenate([[0.0], self.tau])
        C, D = collocation_coefficients(self.nodes)
        self.block = N_LOADED * (d + 1)
        self.n_unknowns = K * self.block + 3
        self.n_params = layout.n_params
        s_col = knots[:-1, None] + h[:, None] * self.tau[None, :]
        stiff = rod.stiffness(s_col.ravel()).reshape(K, d, 3)
        u0 = rod.curvature(s_col.ravel()).reshape(K, d, 3)
        A = layout.force_operator(s_col.ravel()).reshape(K, d, 3, self.n_params)
        ei = float(rod.stiffness(np.linspace(0.0, S, 65))[:, :2].min())
        jumps = self._jump_operators()  # knot index → (3, n_params) point moment there

        z = ca.SX.sym("z", self.n_unknowns)
        p = ca.SX.sym("p", self.n_params)
        X = ca.reshape(z[:-3], N_LOADED, K * (d + 1))
        x_start = ca.vertcat(ca.DM(BASE_QUATERNION), ca.DM.zeros(3), z[-3:])
        rows = []
        for k in range(K):
            scale = ca.DM([1.0] * 4 + [1.0 / h[k]] * 3 + [h[k] / ei] * 3)
            if k == 0:
                start = x_start
            else:
                start = X[:, k * (d + 1) - 1]
                if k in jumps:
                    start = start - ca.vertcat(ca.DM.zeros(7), ca.mtimes(ca.DM(jumps[k]), p))
            cols = [start] + [X[:, k * (d + 1) + j] for j in range(d)]
            for j in range(d):
                xq = cols[j + 1]
                q, m = xq[0:4], xq[7:10]
                R = quat_to_matrix(q)
                n = ca.mtimes(ca.DM(A[k, j]), p)
                u = ca.mtimes(R.T, m) / ca.DM(stiff[k, j]) + ca.DM(u0[k, j])
                f = ca.vertcat(0.5 * quat_times_pure(q, u), R[:, 2], -ca.cross(R[:, 2], n))
                slope = sum(C[r, j] * cols[r] for r in range(d + 1))
                rows.append((slope - h[k] * f) * scale)
            end = sum(D[r] * cols[r] for r in range(d + 1))
            rows.append((X[:, k * (d + 1) + d] - end) * scale)
        tip_moment = ca.mtimes(ca.DM(self._tip_moment_operator()), p)
        rows.append((X[7:10, -1] - tip_moment) * (h[-1] / ei))
        G = ca.vertcat(*rows)
        self.z_sym, self.w_sym, self.G_sym = z, p, G
        self.residual = ca.Function("loaded_rod_residual", [z, p], [G], ["z", "p"], ["G"])
        gx, gw = npleg.leggauss(d + 3)
        self._gap_basis, self._gap_weights = lagrange_basis(self.nodes, (gx + 1.0) / 2.0), 0.5 * gw
        self._jumps = jumps

    # -- the loads' operators --------------------------------------------------------------------
    def _jump_operators(self) -> dict:
        """{knot index k (0 < k < K): (3, n_params) selecting the point moments acting at knots[k]}."""
        out = {}
        S = self.rod.length
        for arc, sl in self.layout.moment_parameters()[1:]:
            if arc >= S:
                continue
            k = int(np.argmin(np.abs(self.knots - arc)))
            if not np.isclose(self.knots[k], arc, rtol=0.0, atol=1e-9 * S):  # pragma: no cover - Mesh.knots
                raise RuntimeError(f"no mesh knot at the load arc {arc:g} mm")
            E = out.setdefault(k, np.zeros((3, self.n_params)))
            E[:, sl] += np.eye(3)
        return out

    def _tip_moment_operator(self) -> np.ndarray:
        """(3, n_params): M plus a point moment at s = S."""
        E = np.zeros((3, self.n_params))
        for arc, sl in self.layout.moment_parameters():
            if arc >= self.rod.length:
                E[:, sl] += np.eye(3)
        return E

    # -- guesses and layout of the unknowns --------------------------------------------------------
    @property
    def x_start_fixed(self) -> np.ndarray:
        """q and p at the clamp (7,)."""
        return np.concatenate([BASE_QUATERNION, np.zeros(3)])

    def straight_guess(self) -> np.ndarray:
        """The straight, untwisted, unstressed rod along +x."""
        d = self.mesh.degree
        s = self.node_arclengths()[1:]
        X = np.zeros((N_LOADED, self.K * (d + 1)))
        X[0:4] = BASE_QUATERNION[:, None]
        X[4] = s
        return np.concatenate([X.T.ravel(), np.zeros(3)])

    def node_arclengths(self) -> np.ndarray:
        """Arc length of s = 0 and of each state column (collocation points, then interval end)."""
        per = [(self.knots[k] + self.widths[k] * self.tau).tolist() + [self.knots[k + 1]] for k in range(self.K)]
        return np.concatenate([[0.0], np.array(per).ravel()])

    def states(self, Z: np.ndarray) -> np.ndarray:
        """Z (N, n_unknowns) → the state columns (N, K·(d+1), 10)."""
        Z = np.atleast_2d(Z)
        return Z[:, :-3].reshape(Z.shape[0], -1, N_LOADED)

    def tip_states(self, Z: np.ndarray) -> np.ndarray:
        """(N, 7): quaternion and position at s = S."""
        return self.states(Z)[:, -1, :7]

    def interval_columns(self, Z: np.ndarray, P=None) -> np.ndarray:
        """(N, K, d + 1, 10): each interval's start state (after the jump of m) and its collocation states.

        ``P`` (N, n_params) gives the point moments of the jumps; without it m's start values are wrong
        at the load knots (positions and frames are right)."""
        Z = np.atleast_2d(Z)
        d, N = self.mesh.degree, Z.shape[0]
        Xs = self.states(Z)
        start = np.concatenate([np.repeat(self.x_start_fixed[None], N, axis=0), Z[:, -3:]], axis=1)
        cols = np.empty((N, self.K, d + 1, N_LOADED))
        for k in range(self.K):
            cols[:, k, 0] = start if k == 0 else Xs[:, k * (d + 1) - 1]
            if k in self._jumps and P is not None:
                cols[:, k, 0, 7:10] -= np.atleast_2d(P) @ self._jumps[k].T
            cols[:, k, 1:] = Xs[:, k * (d + 1):k * (d + 1) + d]
        return cols

    def ends(self, Z: np.ndarray) -> np.ndarray:
        """(N, K, 10): the end state of each interval."""
        d = self.mesh.degree
        return self.states(Z)[:, d::d + 1]

    # -- evaluation --------------------------------------------------------------------------------
    def evaluate(self, Z: np.ndarray, s, P=None) -> np.ndarray:
        """States (N, len(s), 10) at arc lengths ``s``; at a load's arc s_j < S the moment is m(s_j⁺), without
        that point moment (as :meth:`LoadLayout.force_operator` leaves the point force out of n(s_j))."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        S = self.rod.length
        if s.ndim != 1 or not np.isfinite(s).all() or (s < 0).any() or (s > S * (1 + 1e-12)).any():
            raise ValueError(f"arc lengths s must be a 1-D array in [0, S] = [0, {S:g}] mm")
        cols, ends = self.interval_columns(Z, P), self.ends(Z)
        k = np.clip(np.searchsorted(self.knots, s, side="right") - 1, 0, self.K - 1)
        tau = (s - self.knots[k]) / self.widths[k]
        out = np.empty((cols.shape[0], s.size, N_LOADED))
        for i in range(s.size):
            if np.isclose(tau[i], 1.0, rtol=0.0, atol=1e-12):
                out[:, i] = ends[:, k[i]]
            else:
                out[:, i] = np.einsum("r,nrx->nx", lagrange_basis(self.nodes, np.array([tau[i]]))[0], cols[:, k[i]])
        return out

    def resolution_gap(self, Z: np.ndarray) -> np.ndarray:
        """|tip by the collocation − tip by a (d + 3)-point Gauss rule on the same q polynomials| (mm)."""
        cols = self.interval_columns(Z)
        q = np.einsum("gr,nkrx->nkgx", self._gap_basis, cols[..., 0:4])
        tip = np.einsum("g,k,nkgx->nx", self._gap_weights, self.widths, quat_to_matrix(q)[..., :, 2])
        return np.abs(tip - self.tip_states(Z)[:, 4:7]).max(axis=1)

    def frame_turn_bound(self, p) -> float:
        """An upper bound of the rotation within any interval under the load ``p`` without solving:
        max h_k·|m|_max/min K + ∫_k |u0|, |m| <= Σ|moments| + S·(|F| + Σ|f_j| + Σ|c_k|∫₀^S|shape_k|)."""
        def build():
            check = self.cached("frame_check", lambda: FrameCheck(self.rod, self.knots, self.nodes))
            weights = (self.widths / check.t.size)[:, None]
            turn0 = (np.linalg.norm(check.u0, axis=-1) * weights).sum(axis=1)
            shapes = np.abs(self.layout.distributed_at(check.arcs.ravel())).reshape(*check.arcs.shape, -1)
            return turn0, float(check.stiffness.min()), (shapes * weights[..., None]).sum(axis=(0, 1))

        turn0, k_min, shape_l1 = self.cached("frame_turn_bound", build)
        tip, points, coeffs = self.layout.unpack(np.asarray(p, dtype=float))
        wrenches = np.vstack([tip[None], points])
        force = np.linalg.norm(wrenches[:, :3], axis=1).sum() + (np.abs(coeffs) @ shape_l1 if coeffs is not None else 0)
        moment = np.linalg.norm(wrenches[:, 3:], axis=1).sum() + self.rod.length * force
        return float(np.max(self.widths * moment / k_min + turn0))

    def frame_measure(self, Z: np.ndarray, P: np.ndarray):
        """(rotation per interval (N, K), frame gap (N,)) (:mod:`prbcas.spatial.frame_check`), m a state."""
        check = self.cached("frame_check", lambda: FrameCheck(self.rod, self.knots, self.nodes))
        cols = self.interval_columns(Z, P)
        at = check.at_points(cols)
        return check.measure(cols, self.ends(Z), at[..., 7:10], at[..., 0:4])


def discretise_loaded_rod(rod: Rod, mesh: Mesh | None, layout: LoadLayout) -> LoadedRodCollocation:
    """The :class:`LoadedRodCollocation` of ``rod`` on ``mesh`` (default ``Mesh()``) for ``layout``, cached."""
    mesh = mesh or Mesh()
    if not isinstance(mesh, Mesh):
        raise ValueError(f"mesh must be a prbcas.Mesh, got {type(mesh).__name__}")
    return rod.cached(("loaded collocation", mesh, layout.key()), lambda: LoadedRodCollocation(rod, mesh, layout),
                      keep=LAYOUTS_KEPT)
