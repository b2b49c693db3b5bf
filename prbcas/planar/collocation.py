"""Direct-collocation transcription of the planar elastica under a tip wrench.

The equilibrium of Eq. (1)-(3) is the minimiser of the potential energy

    Π[θ] = ∫₀^S ½·EI(s)·(θ′ − κ0)² ds − fx·x(S) − fy·y(S) − m·θ(S),
    x′ = cos θ,  y′ = sin θ,  θ(0) = x(0) = y(0) = 0,

an optimal-control problem with state (θ, x, y) and control u = θ′ (docs/algorithms.md). Its stationarity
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

Loads along the member (point wrenches, a distributed force) are the subclass
:class:`prbcas.planar.collocation_loads.LoadedCollocation`: the same transcription with the internal
force at every Gauss point and knots at the load arcs (intervals of different widths), the load a
parameter vector p of :attr:`Collocation.n_params` entries (3, the tip wrench w, here).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.polynomial import legendre as npleg

from ..core.caching import DerivedCache
from ..core.mesh import Mesh  # noqa: F401  (re-exported: Mesh was defined here before issue 15)
from ..core.profiles.profile import check_at_points
from .collocation_checks import PosterioriChecks
from .collocation_shape import ShapeEvaluation
from .lagrange import block_operator, lagrange_basis, load_hessian_operator, lobatto_nodes
from .member import Beam

__all__ = ["Collocation", "Mesh", "discretise", "lagrange_basis", "load_hessian_operator"]


class Collocation(DerivedCache, ShapeEvaluation, PosterioriChecks):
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
        self._quadrature()
        # Unloaded shape: θ0(s) = ∫ κ0 projected on the nodes (exact for polynomial κ0 up to degree d−1).
        self.z_unloaded = self._unloaded_nodal_theta()[1:]
        if not np.isfinite(self.z_unloaded).all():
            raise ValueError("curvature: its integral, the unloaded shape θ0(s), is not finite on this mesh")
        self._energy_functions()
        # Scale of the gradient entries (N·mm): used to turn residuals into relative measures.
        self.EI_scale = float(np.max(self.EI_quad))
        self._shape_cache: dict = {}
        self._stability_bound: float | None = None

    def _quadrature(self) -> None:
        """Nodes, Gauss points and weights, the per-interval Lagrange blocks, and EI, κ0 at the
        Gauss points."""
        beam, mesh = self.beam, self.mesh
        K, d, S = mesh.intervals, mesh.degree, beam.length
        self.h = S / K
        self.nodes_local = lobatto_nodes(d)
        self.gauss_t = np.array(ca.collocation_points(d, "legendre"))
        gx, gw = npleg.leggauss(d)
        order = np.argsort(gx)
        self.gauss_w = gw[order] / 2.0  # weights B_j on [0, 1]
        self.n_unknowns = K * d
        self.n_intervals = K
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

    def _energy_functions(self) -> None:
        """Π_h(z; w) of the module notes and its gradient, Hessian and tip pose as CasADi Functions.

        SX (scalar graphs, fastest to evaluate) for the usual meshes; MX (matrix graphs, O(1) nodes
        for the sparse operators) for large ones, whose SX graphs would take minutes and gigabytes.
        """
        sym = ca.SX if self.n_unknowns <= self.DENSE_LIMIT else ca.MX
        z = sym.sym("z", self.n_unknowns)
        w = sym.sym("w", 3)
        theta_full = ca.vertcat(0, z)
        th_q = ca.mtimes(self.theta_operator, theta_full)
        dth_q = ca.mtimes(self.dtheta_operator, theta_full)
        wq = ca.DM(self.quad_w)
        strain = 0.5 * ca.DM(self.EI_quad) * (dth_q - ca.DM(self.kappa_quad)) ** 2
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
        return block_operator(L, self._node_index)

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

    # -- the load parameters (a tip wrench here; :mod:`prbcas.planar.collocation_loads` generalises) ---
    #: No loads along the member: the parameter vector is the tip wrench w (3,).
    layout = None
    #: Equal intervals of width :attr:`h` (the shape evaluation's fast path).
    uniform = True

    @property
    def n_params(self) -> int:
        """Length of a load's parameter vector (3: the tip wrench [fx, fy, m])."""
        return 3

    def parameter_scale(self, w):
        """:meth:`residual_scale` of a parameter vector (floats, NumPy or CasADi alike)."""
        return self.residual_scale(w[0], w[1], w[2])

    def parameter_weights(self) -> list:
        """Weights that turn a parameter step into moment units (N·mm): forces × S (the sweep predictor)."""
        S = self.beam.length
        return [S, S, 1.0]

    def test_parameters(self, g_scale: float) -> np.ndarray:
        """A load of size ``g_scale`` (N·mm) with every parameter nonzero, to check the Newton equations."""
        S = self.beam.length
        return g_scale * np.array([0.7 / S, -0.4 / S, 0.5])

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

    #: Up to this many unknowns the stability bound and test use dense NumPy linear algebra.
    DENSE_LIMIT = 500


def discretise(beam: Beam, mesh: Mesh | None = None) -> Collocation:
    """The :class:`Collocation` of ``beam`` on ``mesh``, built once and cached on the beam."""
    mesh = mesh or Mesh()
    if not isinstance(mesh, Mesh):
        raise ValueError(f"mesh must be a prbcas.Mesh, got {type(mesh).__name__}")
    return beam.cached(("collocation", mesh), lambda: Collocation(beam, mesh))
