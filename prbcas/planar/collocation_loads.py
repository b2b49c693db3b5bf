"""The collocation of the planar elastica under loads anywhere along the member.

With point wrenches (f_j, m_j) at arcs s_j and a distributed force q(s) besides the tip wrench (F, m),
all dead loads in the base frame (:mod:`prbcas.core.member_loads`), the potential energy of
:mod:`prbcas.planar.collocation` becomes

    Π_h = Σ_q ω_q ½EI(θ′ − κ0)² − Σ_q ω_q n_ext(s_q)·t(s_q) − Σ_j m_j θ(s_j) − m θ(S),

n_ext(s) = F + Σ_{s_j > s} f_j + ∫_s^S q = A(s) p (:meth:`~prbcas.core.member_loads.LoadLayout.force_operator`)
and t = (cos θ, sin θ): by parts, ∫₀^S n_ext·t ds = F·r(S) + Σ_j f_j·r(s_j) + ∫ q·r, the work of the dead
forces. Its stationarity conditions are Eq. (1)-(3) with n(s) = n_ext(s): θ′ = m/EI + κ0,
m′ = n_x sin θ − n_y cos θ, and a jump m_j of the internal moment at s_j.

The knots are :meth:`prbcas.core.mesh.Mesh.knots` with a knot at every interior load arc, so the
internal force is smooth within each interval (the curvature's kink falls on a knot) and θ(s_j) is
a nodal value; the intervals then have widths h_k (:attr:`LoadedCollocation.widths`). Everything else
is the tip-load transcription: the unknowns, the Gauss rule, the a-posteriori checks (the
compression c_q = ω_q n_ext,q·(cos θ_q, sin θ_q) of ∇²Π_h = H0 + Bᵀdiag(c)B, the resolution gap).
A load is its parameter vector p (:attr:`n_params` entries), as the tip wrench w was.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.polynomial import legendre as npleg

from ..core.caching import LAYOUTS_KEPT
from ..core.member_loads import LoadLayout
from ..core.profiles.profile import check_at_points
from .collocation import Collocation
from .lagrange import block_operator, lagrange_basis, load_hessian_operator, lobatto_nodes
from .member import Beam

__all__ = ["LoadedCollocation", "discretise_loaded"]


class LoadedCollocation(Collocation):
    """The discretised elastica of one (beam, mesh, load layout): the load is a parameter vector p.

    Attributes
    ----------
    layout : prbcas.core.member_loads.LoadLayout
    knot_s, widths : numpy.ndarray
        The interval ends (K + 1,) and widths (K,) (mm); ``h`` is the common width when :attr:`uniform`.
    force_x, force_y : numpy.ndarray
        (K·d, n_params): n_ext at the Gauss points is (force_x @ p, force_y @ p).
    moment_map : numpy.ndarray
        (K·d + 1, n_params): Σ_j m_j θ(s_j) + m θ(S) = θ_fullᵀ · moment_map · p.
    """

    def __init__(self, beam: Beam, mesh, layout: LoadLayout):
        if not isinstance(layout, LoadLayout) or layout.length != beam.length:
            raise ValueError("the load layout must be a prbcas LoadLayout on the beam's length")
        self.layout = layout
        self.knot_s = mesh.knots(beam.length, layout.breakpoints)
        self.uniform = layout.breakpoints.size == 0
        super().__init__(beam, mesh)

    # -- discretisation on the knots ---------------------------------------------------------------
    def _quadrature(self) -> None:
        """As the tip-load transcription, on intervals of widths h_k (the uniform code when no knot moved)."""
        if self.uniform:
            super()._quadrature()
            self.knot_s = np.linspace(0.0, self.beam.length, self.n_intervals + 1)
            self.widths = np.full(self.n_intervals, self.h)
            self._loads_at_points()
            return
        beam, d, S = self.beam, self.mesh.degree, self.beam.length
        knots = self.knot_s
        widths = np.diff(knots)
        K = widths.size
        self.widths, self.n_intervals, self.n_unknowns = widths, K, K * d
        self.h = float(np.max(widths))  # (the largest width: only the uniform meshes read h)
        self.nodes_local = lobatto_nodes(d)
        self.gauss_t = np.array(ca.collocation_points(d, "legendre"))
        gx, gw = npleg.leggauss(d)
        self.gauss_w = gw[np.argsort(gx)] / 2.0
        self.node_s = np.concatenate([knots[:-1, None] + widths[:, None] * self.nodes_local[None, :-1]]
                                     ).ravel()
        self.node_s = np.concatenate([self.node_s, [S]])
        Lq, dLq = lagrange_basis(self.nodes_local, self.gauss_t)
        self.quad_s = (knots[:-1, None] + widths[:, None] * self.gauss_t[None, :]).ravel()
        self.quad_w = (widths[:, None] * self.gauss_w[None, :]).ravel()
        self._Lq, self._dLq_ref = Lq, dLq
        self._node_index = np.arange(K)[:, None] * d + np.arange(d + 1)[None, :]
        gx_hi, gw_hi = npleg.leggauss(d + 3)
        self._L_hi, _ = lagrange_basis(self.nodes_local, (gx_hi + 1.0) / 2.0)
        self._w_hi = (widths[:, None] * (gw_hi / 2.0)[None, :]).ravel()
        EI_q, kappa_q = beam.EI(self.quad_s), beam.curvature(self.quad_s)
        check_at_points(EI_q, self.quad_s, "EI", positive=True)
        check_at_points(kappa_q, self.quad_s, "curvature", positive=False)
        self.EI_quad, self.kappa_quad = EI_q, kappa_q
        self._loads_at_points()

    @property
    def dtheta_operator(self) -> ca.DM:
        """B′: nodal θ → θ′ at the Gauss points (block k scaled by 1/h_k)."""
        if self.uniform:
            return super().dtheta_operator
        return block_operator(self._dLq_ref, self._node_index, 1.0 / self.widths)

    def _loads_at_points(self) -> None:
        """n_ext = A p at the Gauss points, and the nodes where the point moments act."""
        lay = self.layout
        A = lay.force_operator(self.quad_s)
        self.force_x, self.force_y = A[:, 0, :], A[:, 1, :]
        d = self.mesh.degree
        E = np.zeros((self.n_unknowns + 1, lay.n_params))
        for arc, sl in lay.moment_parameters():
            k = int(np.argmin(np.abs(self.knot_s - arc)))
            if not np.isclose(self.knot_s[k], arc, rtol=0.0, atol=1e-9 * lay.length):  # pragma: no cover
                raise AssertionError(f"a point moment at s = {arc:g} mm is not on a knot")
            E[k * d, sl] = 1.0
        self.moment_map = E
        nf = lay.kind.forces
        # scale weights: |force parameter| → force (N), |distributed coefficient| → ∫|shape| (N)
        wt = np.zeros(lay.n_params)
        is_moment = np.zeros(lay.n_params, dtype=bool)
        for j in range(1 + lay.arcs.size):
            wt[3 * j:3 * j + nf] = 1.0
            is_moment[3 * j + nf:3 * (j + 1)] = True
        if lay.shapes is not None:
            gx, gw = npleg.leggauss(4 * d + 4)
            pts = (self.knot_s[:-1, None] + self.widths[:, None] * (gx[None, :] + 1.0) / 2.0).ravel()
            wts = (self.widths[:, None] * gw[None, :] / 2.0).ravel()
            wt[3 * (1 + lay.arcs.size):] = np.abs(lay.distributed_at(pts)).T @ wts
        self._force_weight, self._is_moment = wt, is_moment

    # -- the energy ---------------------------------------------------------------------------------
    def _energy_functions(self) -> None:
        """Π_h(z; p) of the module notes and its gradient, Hessian and tip pose as CasADi Functions."""
        sym = ca.SX if self.n_unknowns <= self.DENSE_LIMIT else ca.MX
        z = sym.sym("z", self.n_unknowns)
        w = sym.sym("w", self.n_params)
        theta_full = ca.vertcat(0, z)
        th_q = ca.mtimes(self.theta_operator, theta_full)
        dth_q = ca.mtimes(self.dtheta_operator, theta_full)
        wq = ca.DM(self.quad_w)
        strain = 0.5 * ca.DM(self.EI_quad) * (dth_q - ca.DM(self.kappa_quad)) ** 2
        nx, ny = ca.mtimes(ca.DM(self.force_x), w), ca.mtimes(ca.DM(self.force_y), w)
        work = ca.dot(wq, nx * ca.cos(th_q) + ny * ca.sin(th_q))
        moments = ca.dot(theta_full, ca.mtimes(ca.DM(self.moment_map), w))
        Pi = ca.dot(wq, strain) - work - moments
        grad = ca.gradient(Pi, z)
        hess = self._hessian_expr(z, w, th_q) if self.n_unknowns > self.DENSE_LIMIT else ca.jacobian(grad, z)
        x_tip, y_tip = ca.dot(wq, ca.cos(th_q)), ca.dot(wq, ca.sin(th_q))
        self.z_sym, self.w_sym = z, w
        self.energy_expr, self.gradient_expr = Pi, grad
        self.energy = ca.Function("elastica_energy", [z, w], [Pi], ["z", "w"], ["energy"])
        self.gradient = ca.Function("elastica_gradient", [z, w], [grad], ["z", "w"], ["gradient"])
        self.hessian = ca.Function("elastica_hessian", [z, w], [hess], ["z", "w"], ["hessian"])
        self.tip = ca.Function("elastica_tip", [z], [ca.vertcat(x_tip, y_tip, theta_full[-1])], ["z"], ["tip"])

    def _hessian_expr(self, z, w, th_q):
        """∇²Π_h = B′ᵀ diag(ω·EI) B′ + Bᵀ diag(c) B, c = ω·(n_x cos θ + n_y sin θ), written out (sparse)."""
        B, dB = self.theta_operator[:, 1:], self.dtheta_operator[:, 1:]
        H0 = ca.mtimes(dB.T, ca.mtimes(ca.diag(ca.DM(self.quad_w * self.EI_quad)), dB))
        Hsp = (H0 + ca.mtimes(B.T, B)).sparsity()
        H0 = ca.project(H0, Hsp)
        nx, ny = ca.mtimes(ca.DM(self.force_x), w), ca.mtimes(ca.DM(self.force_y), w)
        c = ca.DM(self.quad_w) * (nx * ca.cos(th_q) + ny * ca.sin(th_q))
        return type(th_q)(Hsp, ca.DM(H0.nonzeros()) + ca.mtimes(load_hessian_operator(B, Hsp), c))

    # -- parameters ---------------------------------------------------------------------------------
    @property
    def n_params(self) -> int:
        """Length of a load's parameter vector (:attr:`LoadLayout.n_params`)."""
        return self.layout.n_params

    def parameter_scale(self, w):
        """The residual scale of load p (N·mm): EI/S + (|F| + Σ|f_j| + ∫|q|)·S + |m| + Σ|m_j|.

        Works on floats, NumPy arrays and CasADi symbols alike (as :meth:`residual_scale`).
        """
        S = self.beam.length
        force = sum(float(a) * abs(w[i]) for i, a in enumerate(self._force_weight) if a > 0)
        moment = sum(abs(w[i]) for i in np.flatnonzero(self._is_moment))
        return self.EI_scale / S + force * S + moment

    def parameter_weights(self) -> list:
        """Force parameters × S, distributed coefficients × S·∫|shape|, moments × 1 (N·mm per unit)."""
        S = self.beam.length
        return [1.0 if m else float(a) * S for a, m in zip(self._force_weight, self._is_moment)]

    def test_parameters(self, g_scale: float) -> np.ndarray:
        """A load of size ``g_scale`` with every parameter nonzero (the Newton equations' check)."""
        S = self.beam.length
        rng = np.random.default_rng(11)
        base = np.array([0.7 / S if not m else 0.5 for m in self._is_moment])
        base = base / np.where(self._force_weight > 0, np.maximum(self._force_weight, 1e-300), 1.0)
        return g_scale * base * rng.uniform(0.5, 1.0, base.size) * rng.choice([-1.0, 1.0], base.size)

    def forces_at(self, W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """n_ext,x and n_ext,y at the Gauss points for parameter rows W: two N × K·d arrays."""
        W = np.atleast_2d(W)
        return W @ self.force_x.T, W @ self.force_y.T

    def compression(self, Z: np.ndarray, W: np.ndarray) -> np.ndarray:
        """max_q(−c_q), c_q = ω_q n_ext(s_q)·(cos θ_q, sin θ_q), per row of Z, W (:meth:`unstable`)."""
        Z, W = np.atleast_2d(Z), np.atleast_2d(W)
        theta_q = self._at_points(Z, self._Lq)
        nx, ny = self.forces_at(W)
        c = self.quad_w[None, :] * (nx * np.cos(theta_q) + ny * np.sin(theta_q))
        return np.max(-c, axis=1)

    # -- statics of a solution ----------------------------------------------------------------------
    def internal_force(self, W: np.ndarray, s) -> np.ndarray:
        """n(s) = F + Σ_{s_j > s} f_j + ∫_s^S q (N) for parameter rows W: N × len(s) × 2."""
        A = self.layout.force_operator(np.atleast_1d(np.asarray(s, dtype=float)))  # P×2×n_params
        return np.einsum("pfk,nk->npf", A, np.atleast_2d(W))

    def internal_moment(self, Z: np.ndarray, W: np.ndarray, s) -> np.ndarray:
        """m(s) (N·mm) by the statics of the part beyond s (Eq. 1 with the loads along the member):
        m_t + (r(S) − r(s)) × F + Σ_{s_j > s} [m_j + (r(s_j) − r(s)) × f_j] + ∫_s^S (r(σ) − r(s)) × q(σ) dσ,
        the integral by a Gauss rule of d + 1 points on 2K panels of [s, S]. N × len(s)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        Z, W = np.atleast_2d(Z), np.atleast_2d(W)
        lay = self.layout
        P = lay.arcs.size
        tip_w, points, coeffs = W[:, :3], W[:, 3:3 * (1 + P)].reshape(W.shape[0], P, 3), W[:, 3 * (1 + P):]
        here = self.shape(Z, s)  # N×P×3
        tip = self.tips(Z)

        def cross(at, f):  # (r(a) − r(s)) × f, at: N×P×2 or N×1×2, f: N×2
            return (at[..., 0] - here[..., 0]) * f[:, None, 1] - (at[..., 1] - here[..., 1]) * f[:, None, 0]

        m = tip_w[:, None, 2] + cross(tip[:, None, :2], tip_w[:, :2])
        if lay.arcs.size:
            at_j = self.shape(Z, lay.arcs)
            for j, sj in enumerate(lay.arcs):
                m = m + (sj > s)[None, :] * (points[:, j, None, 2] + cross(at_j[:, j, None, :2], points[:, j, :2]))
        if lay.shapes is not None:
            gx, gw = npleg.leggauss(self.mesh.degree + 1)
            panels = 2 * self.n_intervals
            span = (lay.length - s) / panels
            sig = (s[:, None, None] + span[:, None, None] * (np.arange(panels)[None, :, None]
                                                             + (gx[None, None, :] + 1.0) / 2.0)).reshape(s.size, -1)
            wts = (span[:, None, None] * np.broadcast_to(gw / 2.0, (1, panels, gw.size))).reshape(s.size, -1)
            r = self.shape(Z, np.clip(sig.ravel(), 0.0, lay.length)).reshape(Z.shape[0], s.size, -1, 3)
            q = lay.distributed_at(sig.ravel()).reshape(s.size, -1, 2)
            qx, qy = q[None, ..., 0] * coeffs[:, None, None, 0], q[None, ..., 1] * coeffs[:, None, None, 1]
            arm_x, arm_y = r[..., 0] - here[:, :, None, 0], r[..., 1] - here[:, :, None, 1]
            m = m + ((arm_x * qy - arm_y * qx) * wts[None]).sum(axis=2)
        return m


def discretise_loaded(beam: Beam, mesh, layout: LoadLayout) -> Collocation:
    """The collocation of ``beam`` on ``mesh`` for loads of ``layout``, built once and cached on the beam.

    A tip-only layout gives the tip-load :func:`prbcas.planar.collocation.discretise` itself (bit for bit
    the same results as before loads along the member existed).
    """
    from .collocation import Mesh, discretise

    if layout.is_tip_only:
        return discretise(beam, mesh)
    mesh = mesh or Mesh()
    if not isinstance(mesh, Mesh):
        raise ValueError(f"mesh must be a prbcas.Mesh, got {type(mesh).__name__}")
    return beam.cached(("loaded collocation", mesh, layout.key()), lambda: LoadedCollocation(beam, mesh, layout),
                       keep=LAYOUTS_KEPT)
