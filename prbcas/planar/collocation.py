"""Direct-collocation transcription of the planar elastica under a tip wrench.

The equilibrium of Eq. (1)-(3) is the minimiser of the potential energy

    Π[θ] = ∫₀^S ½·EI(s)·(θ′ − κ0)² ds − fx·x(S) − fy·y(S) − m·θ(S),
    x′ = cos θ,  y′ = sin θ,  θ(0) = x(0) = y(0) = 0,

an optimal-control problem with state (θ, x, y) and control u = θ′ (DESIGN.md). Its stationarity
conditions are the first-order system θ′ = m/EI + κ0, m′ = fx·sin θ − fy·cos θ, m(S) = m_t, i.e.
Eq. (3) without EI′ or r′.

Transcription (Legendre collocation of degree d on K intervals):

* θ is a continuous piecewise polynomial of degree d; on interval k it is stored by its values at
  the d+1 Gauss-Lobatto nodes of the interval, so continuity between intervals is built into the
  unknowns instead of being an equality constraint. This spans exactly the same polynomial space as
  Legendre collocation with continuity constraints.
* The control u = θ′ is the derivative of that polynomial: the collocation equations θ′(τ_j) = u_j at
  the d Legendre points are satisfied by construction, so u is eliminated.
* The quadrature states x, y, whose collocation equations are linear, are eliminated too: Legendre
  collocation of x′ = cos θ is the d-point Gauss rule, x(S) = Σ h·B_j·cos θ(s_kj).

The unknowns z are the Kd nodal values of θ after θ(0) = 0, with no constraints: the discrete
energy Π_h(z; w) is minimised by IPOPT, and its gradient ∇Π_h = 0 (a square system with a banded,
symmetric Hessian) is what Newton solves. Both paths share every equation, so they agree to solver
tolerance. The tip pose is superconvergent, of order 2d in the interval length.

Storage is O(K): every operator (nodal θ → θ, θ′ at the Gauss points, the finer check rule, shapes
at given arc lengths) is one (points × (d+1)) Lagrange block shared by all intervals, and the CasADi
operators are sparse. Above ``Collocation.DENSE_LIMIT`` unknowns the graphs are MX and the Hessian
is written out from those operators (SX graphs and AD sparsity detection grow faster than K).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.polynomial import legendre as npleg

from ..core.caching import DerivedCache
from ..core.mesh import Mesh  # noqa: F401  (re-exported: Mesh was defined here before issue 15)
from ..core.profiles.profile import check_at_points
from .member import Beam


def _lobatto_nodes(d: int) -> np.ndarray:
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


class Collocation(DerivedCache):
    """The discretised elastica of one (beam, mesh): CasADi Functions and per-interval NumPy operators.

    Built once per (beam, mesh) and cached on the beam (:func:`discretise`); the wrench is a
    parameter, so every load reuses the same Functions.

    Attributes
    ----------
    n_unknowns : int
        K·d, the number of nodal θ values after θ(0) = 0.
    energy, gradient, hessian : casadi.Function
        Π_h(z, w), ∇Π_h(z, w) and ∇²Π_h(z, w) (sparse, banded).
    tip : casadi.Function
        z → [x(S), y(S), θ(S)].
    """

    def __init__(self, beam: Beam, mesh: Mesh):
        mesh.check_member(beam)  # before allocating anything (issue 15)
        self.beam, self.mesh = beam, mesh
        K, d, S = mesh.intervals, mesh.degree, beam.length
        self.h = S / K
        self.nodes_local = _lobatto_nodes(d)
        self.gauss_t = np.array(ca.collocation_points(d, "legendre"))
        gx, gw = npleg.leggauss(d)
        order = np.argsort(gx)
        self.gauss_w = gw[order] / 2.0  # weights B_j on [0, 1]
        self.n_unknowns = K * d
        self.node_s = np.concatenate(
            [k * self.h + self.h * self.nodes_local[:-1] for k in range(K)] + [[S]]
        )

        # Quadrature points (K·d). θ and θ′ there come from the d+1 nodal values of each interval
        # through one reference block per interval (the same for all intervals): O(K) storage.
        Lq, dLq = lagrange_basis(self.nodes_local, self.gauss_t)
        self.quad_s = (np.arange(K)[:, None] * self.h + self.h * self.gauss_t[None, :]).ravel()
        self.quad_w = np.tile(self.h * self.gauss_w, K)
        self._Lq, self._dLq = Lq, dLq / self.h
        self._node_index = np.arange(K)[:, None] * d + np.arange(d + 1)[None, :]  # K×(d+1) into θ_full
        # A finer Gauss rule (d + 3 points) on the same θ polynomial: the a-posteriori check of
        # :meth:`resolution_gap` (an unresolved rotation per interval shows up as a quadrature gap).
        gx_hi, gw_hi = npleg.leggauss(d + 3)
        self._L_hi, _ = lagrange_basis(self.nodes_local, (gx_hi + 1.0) / 2.0)
        self._w_hi = np.tile(self.h * gw_hi / 2.0, K)
        EI_q = beam.EI(self.quad_s)
        kappa_q = beam.curvature(self.quad_s)
        check_at_points(EI_q, self.quad_s, "EI", positive=True)  # the values the solve will use
        check_at_points(kappa_q, self.quad_s, "curvature", positive=False)
        self.EI_quad, self.kappa_quad = EI_q, kappa_q

        # Unloaded shape: θ0(s) = ∫ κ0 projected on the nodes (exact for polynomial κ0 up to degree d−1).
        self.z_unloaded = self._unloaded_nodal_theta()[1:]
        if not np.isfinite(self.z_unloaded).all():
            raise ValueError("curvature: its integral, the unloaded shape θ0(s), is not finite on this mesh")

        # SX (scalar graphs, fastest to evaluate) for the usual meshes; MX (matrix graphs, O(1) nodes
        # for the sparse operators) for large ones, whose SX graphs would take minutes and gigabytes.
        sym = ca.SX if self.n_unknowns <= self.DENSE_LIMIT else ca.MX
        z = sym.sym("z", self.n_unknowns)
        w = sym.sym("w", 3)
        theta_full = ca.vertcat(0, z)
        th_q = ca.mtimes(self.theta_operator, theta_full)
        dth_q = ca.mtimes(self.dtheta_operator, theta_full)
        wq = ca.DM(self.quad_w)
        strain = 0.5 * ca.DM(EI_q) * (dth_q - ca.DM(kappa_q)) ** 2
        x_tip = ca.dot(wq, ca.cos(th_q))
        y_tip = ca.dot(wq, ca.sin(th_q))
        theta_tip = theta_full[-1]
        Pi = ca.dot(wq, strain) - w[0] * x_tip - w[1] * y_tip - w[2] * theta_tip
        grad = ca.gradient(Pi, z)
        hess = self._hessian_expr(z, w, th_q) if self.n_unknowns > self.DENSE_LIMIT else ca.jacobian(grad, z)
        self.z_sym, self.w_sym = z, w
        self.energy_expr, self.gradient_expr = Pi, grad
        self.energy = ca.Function("elastica_energy", [z, w], [Pi], ["z", "w"], ["energy"])
        self.gradient = ca.Function("elastica_gradient", [z, w], [grad], ["z", "w"], ["gradient"])
        self.hessian = ca.Function("elastica_hessian", [z, w], [hess], ["z", "w"], ["hessian"])
        self.tip = ca.Function("elastica_tip", [z], [ca.vertcat(x_tip, y_tip, theta_tip)], ["z"], ["tip"])
        # Scale of the gradient entries (N·mm): used to turn residuals into relative measures.
        self.EI_scale = float(np.max(EI_q))
        self._shape_cache: dict = {}
        self._stability_bound: float | None = None

    def _hessian_expr(self, z, w, th_q):
        """∇²Π_h = B′ᵀ diag(ω·EI) B′ + Bᵀ diag(ω·(fx cos θ + fy sin θ)) B, written out (sparse, O(K)),
        as SX or MX like ``th_q``.

        The exact second derivative of Π_h. CasADi's ``jacobian`` of the gradient gives the same
        matrix, but its sparsity detection costs O(n²/64) (bit-vector sweeps), minutes at K = 3000;
        it is used up to :attr:`DENSE_LIMIT` unknowns, and the tests compare both above it.
        """
        B, dB = self.theta_operator[:, 1:], self.dtheta_operator[:, 1:]
        H0 = ca.mtimes(dB.T, ca.mtimes(ca.diag(ca.DM(self.quad_w * self.EI_quad)), dB))
        Hsp = (H0 + ca.mtimes(B.T, B)).sparsity()  # the band: nodes of one interval couple
        H0 = ca.project(H0, Hsp)
        c = ca.DM(self.quad_w) * (w[0] * ca.cos(th_q) + w[1] * ca.sin(th_q))
        return type(th_q)(Hsp, ca.DM(H0.nonzeros()) + ca.mtimes(load_hessian_operator(B, Hsp), c))


    # -- operators read by the Newton engine ------------------------------------------------------
    def _sparse_operator(self, L: np.ndarray) -> ca.DM:
        """The block-diagonal operator θ_full → values at p points per interval, L (p × (d+1)) per
        block, as a sparse CasADi matrix (K·p × (K·d + 1), K·p·(d+1) nonzeros)."""
        K, d = self.mesh.intervals, self.mesh.degree
        p = L.shape[0]
        rows = (np.arange(K)[:, None, None] * p + np.arange(p)[None, :, None]) + 0 * np.arange(d + 1)
        cols = self._node_index[:, None, :] + 0 * rows
        vals = np.broadcast_to(L[None], rows.shape)
        return ca.DM.triplet(rows.ravel().tolist(), cols.ravel().tolist(), ca.DM(vals.ravel()), K * p, K * d + 1)

    @property
    def theta_operator(self) -> ca.DM:
        """B (K·d × (K·d + 1), sparse): nodal θ (θ(0) = 0 first) → θ at the Gauss points."""
        return self._sparse_operator(self._Lq)

    @property
    def dtheta_operator(self) -> ca.DM:
        """B′ (K·d × (K·d + 1), sparse): nodal θ → θ′ at the Gauss points."""
        return self._sparse_operator(self._dLq)

    @property
    def check_operator(self) -> ca.DM:
        """Nodal θ → θ at the points of the finer (d + 3)-point rule of :meth:`resolution_gap` (sparse)."""
        return self._sparse_operator(self._L_hi)

    @property
    def check_weights(self) -> np.ndarray:
        """The weights of the finer rule of :meth:`resolution_gap` (mm), one per point of
        :attr:`check_operator`."""
        return self._w_hi

    def _at_points(self, Z: np.ndarray, L: np.ndarray) -> np.ndarray:
        """θ at p points per interval (L: p × (d+1)) for solutions Z (N×Kd): N × K·p, O(N·K)."""
        Z = np.atleast_2d(Z)
        theta_t = self._loads_last(Z)
        return (L @ theta_t[self._node_index]).reshape(self.mesh.intervals * L.shape[0], Z.shape[0]).T

    def residual_scale(self, fx, fy, m):
        """The one residual scale of the continuum problem (N·mm): EI/S + (|fx| + |fy|)·S + |m|.

        The natural size of the entries of ∇Π_h: the strain-energy part for O(1) rotations plus the
        load part. Newton stops and solutions are accepted on ‖∇Π_h‖∞ relative to it. Works on
        floats, NumPy arrays and CasADi symbols alike.
        """
        S = self.beam.length
        return self.EI_scale / S + (abs(fx) + abs(fy)) * S + abs(m)

    # -- unloaded shape ---------------------------------------------------------------------------
    def _unloaded_nodal_theta(self) -> np.ndarray:
        """θ0 at the nodes, integrating κ0 with a 2d-point Gauss rule per sub-interval between nodes."""
        gx, gw = npleg.leggauss(2 * self.mesh.degree + 2)
        gx, gw = (gx + 1) / 2, gw / 2
        s = self.node_s
        a, b = s[:-1], s[1:]
        pts = a[:, None] + (b - a)[:, None] * gx[None, :]
        incr = ((b - a)[:, None] * gw[None, :] * self.beam.curvature(pts)).sum(axis=1)
        return np.concatenate([[0.0], np.cumsum(incr)])

    # -- evaluation of solutions at any arc lengths (NumPy, vectorised over loads) ----------------
    def _shape_operators(self, s: np.ndarray):
        """For arc lengths s: their intervals k, and the Lagrange blocks giving θ(s) and θ at the
        Gauss points of the partial interval [s_k, s] (s_k + τ·h·t_j), with their weights."""
        key = s.tobytes()
        ops = self._shape_cache.get(key)
        if ops is not None:
            return ops
        K, d, h = self.mesh.intervals, self.mesh.degree, self.h
        k = np.clip(np.floor(s / h).astype(int), 0, K - 1)
        tau = (s - k * h) / h
        Ls, _ = lagrange_basis(self.nodes_local, tau)  # P×(d+1)
        Lp, _ = lagrange_basis(self.nodes_local, (tau[:, None] * self.gauss_t[None, :]).ravel())
        w_part = tau[:, None] * h * self.gauss_w[None, :]  # P×d
        ops = (k, Ls, Lp.reshape(s.size, d, d + 1), w_part)
        if len(self._shape_cache) < 64:
            self._shape_cache[key] = ops
        return ops

    def shape(self, Z: np.ndarray, s, tips: bool = False):
        """[x, y, θ] at arc lengths ``s`` for solutions ``Z`` (N×Kd): an array N×len(s)×3.

        x(s) = (Gauss rule over the whole intervals before s) + (the d-point rule on [s_k, s]),
        the same quadrature as the tip; O(N·(K + len(s))·d) work and memory. With ``tips`` True,
        also the tip poses of :meth:`tips` (the same numbers), from the same interval sums:
        ``(shape, tips)``.
        """
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if s.ndim != 1:
            raise ValueError(f"arc lengths s must be a 1-D array, got shape {s.shape}")
        if not np.isfinite(s).all() or (s < 0).any() or (s > self.beam.length * (1 + 1e-12)).any():
            raise ValueError(f"arc lengths s must lie in [0, S] = [0, {self.beam.length:g}] mm")
        Z = np.atleast_2d(Z)
        N = Z.shape[0]
        k, Ls, Lp, w_part = self._shape_operators(s)
        theta_t = self._loads_last(Z)
        # only the intervals up to the last point are needed (all of them for the tips)
        last = self.mesh.intervals if tips else (int(k.max()) + 1 if k.size else 0)
        nodes_p = self._node_index[k]
        w_rows, L_rows = w_part[:, None, :], Ls[:, None, :]
        out = np.empty((N, s.size, 3))
        tip = np.empty((N, 3)) if tips else None
        for a in range(0, N, self.SHAPE_CHUNK):
            T = theta_t[:, a:a + self.SHAPE_CHUNK]
            # x, y at the start of every interval: cumulative sums of the per-interval Gauss rules
            cx, cy = self._interval_sums(T, last)
            start_x = np.zeros((last, T.shape[1]))
            start_y = np.zeros((last, T.shape[1]))
            np.cumsum(cx[:-1], axis=0, out=start_x[1:])
            np.cumsum(cy[:-1], axis=0, out=start_y[1:])
            at = T[nodes_p]  # P×(d+1)×n: each point's interval
            ang = Lp @ at  # P×d×n at the Gauss points of [s_k, s], batched matrix products
            rows = out[a:a + self.SHAPE_CHUNK]
            rows[:, :, 0] = (start_x[k] + (w_rows @ np.cos(ang))[:, 0]).T
            rows[:, :, 1] = (start_y[k] + (w_rows @ np.sin(ang))[:, 0]).T
            rows[:, :, 2] = (L_rows @ at)[:, 0].T
            if tips:
                tip[a:a + self.SHAPE_CHUNK] = np.column_stack([cx.sum(axis=0), cy.sum(axis=0), T[-1]])
        return (out, tip) if tips else out

    #: Loads per chunk of :meth:`shape` and :meth:`tips` (their temporaries, about 50·len(s) bytes
    #: per load, stay in cache).
    SHAPE_CHUNK = 256

    @staticmethod
    def _loads_last(Z: np.ndarray) -> np.ndarray:
        """θ at all nodes, θ(0) = 0 first, with the loads last ((Kd + 1) × N): gathering a point's d+1
        nodal values then copies whole rows, where gathering columns of the N × nodes array costs
        more than the trigonometry; chunks of loads keep the temporaries in cache."""
        theta_t = np.zeros((Z.shape[1] + 1, Z.shape[0]))
        theta_t[1:] = Z.T
        return theta_t

    def _interval_sums(self, T: np.ndarray, last: int) -> tuple[np.ndarray, np.ndarray]:
        """∫cos θ and ∫sin θ over each of the first ``last`` intervals by the d-point Gauss rule, for
        the loads-last nodal values T: two last × n arrays."""
        th_q = self._Lq @ T[self._node_index[:last]]  # last×d×n at the Gauss points
        wq = self.h * self.gauss_w
        return wq @ np.cos(th_q), wq @ np.sin(th_q)

    def tips(self, Z: np.ndarray) -> np.ndarray:
        """Tip poses [x(S), y(S), θ(S)] for solutions ``Z`` (N×Kd): N×3 (the interval sums of
        :meth:`shape`, added interval by interval)."""
        Z = np.atleast_2d(Z)
        theta_t = self._loads_last(Z)
        K = self.mesh.intervals
        out = np.empty((Z.shape[0], 3))
        for a in range(0, Z.shape[0], self.SHAPE_CHUNK):
            T = theta_t[:, a:a + self.SHAPE_CHUNK]
            cx, cy = self._interval_sums(T, K)
            out[a:a + self.SHAPE_CHUNK] = np.column_stack([cx.sum(axis=0), cy.sum(axis=0), T[-1]])
        return out

    # -- a-posteriori checks of accepted solutions ---------------------------------------------------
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

    #: Up to this many unknowns the stability bound and test use dense NumPy linear algebra.
    DENSE_LIMIT = 500

    def _bound(self) -> float:
        """λ_min(H0)/λ_max(BᵀB), the compression below which ∇²Π_h is surely positive definite
        (dense, computed once, up to :attr:`DENSE_LIMIT` unknowns; 0 above: every load with any
        compression is then factorised)."""
        if self._stability_bound is None:
            n = self.n_unknowns
            if n > self.DENSE_LIMIT:
                self._stability_bound = 0.0
            else:
                H0 = np.asarray(self.hessian(np.zeros(n), np.zeros(3)))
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


def discretise(beam: Beam, mesh: Mesh | None = None) -> Collocation:
    """The :class:`Collocation` of ``beam`` on ``mesh``, built once and cached on the beam."""
    mesh = mesh or Mesh()
    if not isinstance(mesh, Mesh):
        raise ValueError(f"mesh must be a prbcas.Mesh, got {type(mesh).__name__}")
    return beam.cached(("collocation", mesh), lambda: Collocation(beam, mesh))
