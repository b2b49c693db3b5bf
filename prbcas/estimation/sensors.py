"""The measurement model: what a camera or a shape-sensing fibre sees of a continuum solution.

Two kinds of observation of the planar elastica, at arc lengths s (mm):

* **points** p(s) = [x(s), y(s)] of the centreline in the base frame (camera, fluoroscope);
* **curvatures** κ(s) = θ′(s) (1/mm), the total curvature a fibre-Bragg shape sensor measures.
  It is evaluated by the constitutive law of Eq. (1)-(3), κ = κ0(s) + m(s)/EI(s), with the internal
  moment of the static equilibrium m(s) = m_t + fy·(x_S − x(s)) − fx·(y_S − y(s)): this is the
  curvature of the elastica (what :meth:`BeamSolution.moment` gives), not the derivative of the
  collocation polynomial, whose error is larger.

The shape at any s comes from the collocation polynomial of θ exactly as :meth:`Collocation.shape`
evaluates it (θ interpolated on the Gauss-Lobatto nodes of the interval holding s, x and y by the
d-point Gauss rule on the partial interval), rebuilt here from the collocation's public attributes
so that the observation is a CasADi expression of the unknowns z and the wrench w: its Jacobians
are CasADi's automatic derivatives.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def _lagrange_values(nodes: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Lagrange basis polynomials on ``nodes`` at points ``t``: (len(t), len(nodes))."""
    t = np.asarray(t, dtype=float).ravel()
    L = np.ones((t.size, nodes.size))
    for a in range(nodes.size):
        for b in range(nodes.size):
            if b != a:
                L[:, a] *= (t - nodes[b]) / (nodes[a] - nodes[b])
    return L


def shape_operator_parts(col, s: np.ndarray):
    """The maps from θ_full = [0, z] to θ(s) and to x(s), y(s), of size linear in the number of points.

    Returns ``(A_theta, B_full, A_part, select, w_part)``: θ(s) = A_theta θ_full; the angles at the
    Gauss points of every interval, B_full θ_full (K·d), summed per interval with the collocation's
    weights and accumulated into c = [0, c_1, c_1 + c_2, …] (K + 1, x or y at the interval starts);
    the angles at the Gauss points of each partial interval [s_k, s_i], A_part θ_full (m·d, point i's
    block i·d … i·d + d − 1), with the weights ``w_part`` (m×d). Then x(s) = ``select`` c + Σ_j
    w_part[:, j] cos(angle of point i, Gauss point j), ``select`` (m×(K + 1)) picking the start of
    each point's interval: the rule of :meth:`Collocation.shape`.
    """
    s = np.asarray(s, dtype=float).ravel()
    K, d = getattr(col, "n_intervals", col.mesh.intervals), col.mesh.degree
    n_full = col.n_unknowns + 1
    nodes, t_g, w_g = col.nodes_local, np.asarray(col.gauss_t, float), np.asarray(col.gauss_w, float)
    if getattr(col, "uniform", True):
        h = col.h
        k = np.clip(np.floor(s / h).astype(int), 0, K - 1)
        tau = (s - k * h) / h
    else:  # knots at loads along the member: intervals of widths h_k
        k = np.clip(np.searchsorted(col.knot_s, s, side="right") - 1, 0, K - 1)
        h = col.widths[k]
        tau = (s - col.knot_s[k]) / h
    Lq = _lagrange_values(nodes, t_g)
    B_full = np.zeros((K * d, n_full))
    for j in range(K):
        B_full[j * d:(j + 1) * d, j * d:j * d + d + 1] = Lq
    m = s.size
    A_theta = np.zeros((m, n_full))
    A_part = np.zeros((m * d, n_full))
    Ls = _lagrange_values(nodes, tau)
    Lp = _lagrange_values(nodes, (tau[:, None] * t_g[None, :]).ravel())
    for i in range(m):
        cols = slice(k[i] * d, k[i] * d + d + 1)
        A_theta[i, cols] = Ls[i]
        A_part[i * d:(i + 1) * d, cols] = Lp[i * d:(i + 1) * d]
    select = np.zeros((m, K + 1))
    select[np.arange(m), k] = 1.0
    return A_theta, B_full, A_part, select, (tau * h)[:, None] * w_g[None, :]


def shape_operators(col, s: np.ndarray):
    """Dense maps (A_theta, A_quad, W) with θ(s) = A_theta θ_full, x(s) = W cos(A_quad θ_full), y(s) likewise.

    Kept for callers of the dense form; its W is m×(K·d + m·d), quadratic in the number of points:
    the estimators use :func:`shape_operator_parts`.
    """
    A_theta, B_full, A_part, select, w_part = shape_operator_parts(col, s)
    K, d = getattr(col, "n_intervals", col.mesh.intervals), col.mesh.degree
    m = A_theta.shape[0]
    W = np.zeros((m, K * d + m * d))
    for i in range(m):
        k = int(np.argmax(select[i]))
        W[i, :k * d] = col.quad_w[:k * d]
        W[i, K * d + i * d:K * d + (i + 1) * d] = w_part[i]
    return A_theta, np.vstack([B_full, A_part]), W


def _sparse(A: np.ndarray) -> ca.DM:
    """A as a sparse DM (its zeros structural), so that SX products cost its nonzeros only."""
    r, c = np.nonzero(A)
    return ca.DM.triplet(r.tolist(), c.tolist(), A[r, c].tolist(), A.shape[0], A.shape[1])


def _quadrature(z, A_theta, B_full, A_part, select, w_part, quad_w, d: int):
    """(x(s), y(s), θ(s)) from the parts of :func:`shape_operator_parts` (SX/MX/DM alike)."""
    theta_full = ca.vertcat(0, z)
    ang = ca.mtimes(B_full, theta_full)
    K = ang.shape[0] // d
    qw = ca.DM(quad_w)
    cx = ca.cumsum(ca.sum1(ca.reshape(qw * ca.cos(ang), d, K)).T)
    cy = ca.cumsum(ca.sum1(ca.reshape(qw * ca.sin(ang), d, K)).T)
    m = A_theta.shape[0]
    part = ca.reshape(ca.mtimes(A_part, theta_full), d, m)  # column i: point i's partial-interval angles
    x = ca.mtimes(select, ca.vertcat(0, cx)) + ca.sum1(w_part.T * ca.cos(part)).T
    y = ca.mtimes(select, ca.vertcat(0, cy)) + ca.sum1(w_part.T * ca.sin(part)).T
    return x, y, ca.mtimes(A_theta, theta_full)


def shape_expressions(col, z, s: np.ndarray):
    """CasADi expressions (x(s), y(s), θ(s)) of the nodal unknowns ``z`` (SX or MX column)."""
    A_theta, B_full, A_part, select, w_part = shape_operator_parts(col, s)
    return _quadrature(z, _sparse(A_theta), _sparse(B_full), _sparse(A_part), _sparse(select), ca.DM(w_part),
                       col.quad_w, col.mesh.degree)


def curvature_expression(col, z, w, s: np.ndarray):
    """κ(s) = κ0(s) + m(s)/EI(s) with m(s) from the static equilibrium (see the module docstring)."""
    x, y, _ = shape_expressions(col, z, s)
    tip = col.tip(z)
    moment = w[2] + w[1] * (tip[0] - x) - w[0] * (tip[1] - y)
    beam = col.beam
    return ca.DM(beam.curvature(s)) + moment / ca.DM(beam.EI(s))


class MeasurementModel:
    """Predicted observations of a fixed sensor layout and their derivatives, for one collocation.

    Parameters
    ----------
    col : Collocation
        The discretised member (``prbcas.collocation.discretise``).
    point_s : array_like (mp,), optional
        Arc lengths of the point sensors (mm).
    curvature_s : array_like (mc,), optional
        Arc lengths of the curvature sensors (mm).

    The prediction vector is ``[x(s_1..mp), y(s_1..mp), κ(σ_1..mc)]``. :meth:`evaluate` returns it
    with its total derivative with respect to the wrench along the equilibrium manifold,
    dy/dw = ∂y/∂z · dz/dw + ∂y/∂w with dz/dw = −(∇²Π_h)⁻¹ ∂(∇Π_h)/∂w (implicit-function theorem on
    the collocation equations ∇Π_h(z; w) = 0), and the tangent angle θ at the point sensors.
    """

    def __init__(self, col, point_s=None, curvature_s=None, equilibrium=None):
        self.col = col
        self.point_s = np.zeros(0) if point_s is None else np.asarray(point_s, dtype=float).ravel()
        self.curvature_s = np.zeros(0) if curvature_s is None else np.asarray(curvature_s, dtype=float).ravel()
        z, w = col.z_sym, col.w_sym
        parts, theta = [], ca.SX(0, 1)
        if self.point_s.size:
            x, y, theta = shape_expressions(col, z, self.point_s)
            parts += [x, y]
        if self.curvature_s.size:
            parts.append(curvature_expression(col, z, w, self.curvature_s))
        pred = ca.vertcat(*parts) if parts else ca.SX(0, 1)
        self._fn = ca.Function("observation", [z, w], [pred, theta, ca.jacobian(pred, z), ca.jacobian(pred, w)])
        self.equilibrium = equilibrium_sensitivity(col) if equilibrium is None else equilibrium

    @property
    def size(self) -> int:
        """Number of scalar observations, 2·mp + mc."""
        return 2 * self.point_s.size + self.curvature_s.size

    def evaluate(self, z, w):
        """(prediction, dprediction/dw along the equilibrium, θ at the point sensors) at (z, w)."""
        pred, theta, Jz, Jw = (np.asarray(v) for v in self._fn(z, w))
        H, Gw = (np.asarray(v) for v in self.equilibrium(z, w))
        dz_dw = -np.linalg.solve(H, Gw)
        return pred.ravel(), Jz @ dz_dw + Jw, theta.ravel()


def equilibrium_sensitivity(col):
    """CasADi Function (z, w) → (∇²Π_h, ∂∇Π_h/∂w): the two sides of dz/dw = −(∇²Π_h)⁻¹ ∂∇Π_h/∂w."""
    grad = col.gradient_expr
    return ca.Function("equilibrium_sensitivity", [col.z_sym, col.w_sym],
                       [ca.jacobian(grad, col.z_sym), ca.jacobian(grad, col.w_sym)])


class MovingPointModel:
    """Point observations whose arc lengths change between calls (points of unknown s).

    The operators of :func:`shape_operator_parts` that depend on the arc lengths enter as inputs of
    one MX Function built per number of points, so re-projecting the points costs a NumPy
    evaluation, not a new CasADi graph; its inputs are linear in the number of points.
    """

    def __init__(self, col, count: int, equilibrium=None):
        self.col, self.count = col, int(count)
        n_full = col.n_unknowns + 1
        K, d = getattr(col, "n_intervals", col.mesh.intervals), col.mesh.degree
        m = self.count
        z = ca.MX.sym("z", col.n_unknowns)
        A_theta = ca.MX.sym("A_theta", m, n_full)
        A_part = ca.MX.sym("A_part", m * d, n_full)
        select = ca.MX.sym("select", m, K + 1)
        w_part = ca.MX.sym("w_part", m, d)
        B_full = shape_operator_parts(col, np.zeros(0))[1]
        x, y, theta = _quadrature(z, A_theta, _sparse(B_full), A_part, select, w_part, col.quad_w, d)
        pred = ca.vertcat(x, y)
        self._fn = ca.Function("moving_points", [z, A_theta, A_part, select, w_part],
                               [pred, theta, ca.jacobian(pred, z)])
        self.equilibrium = equilibrium_sensitivity(col) if equilibrium is None else equilibrium

    def evaluate(self, z, w, s):
        """(prediction [x; y], its derivative along the equilibrium dŷ/dw, θ) at arc lengths ``s``."""
        A_theta, _, A_part, select, w_part = shape_operator_parts(self.col, s)
        pred, theta, Jz = (np.asarray(v) for v in self._fn(z, A_theta, A_part, select, w_part))
        H, Gw = (np.asarray(v) for v in self.equilibrium(z, w))
        return pred.ravel(), Jz @ -np.linalg.solve(H, Gw), theta.ravel()
