"""Stability of a continuum equilibrium against rigid obstacles: the second-order test of the constrained minimum.

The contact solve of :mod:`prbcas.planar.contact` finds its equilibria under the contact forces
taken as dead loads, without the dead-load stability test (:mod:`prbcas.planar.contact_newton`): a
member held by an obstacle is often unstable under the same force taken as a dead load. What decides
is the constrained problem: z* (the nodal angles of the collocation, :mod:`prbcas.planar.collocation`)
is a strict local minimum of the discrete energy Π_h(z) subject to the gaps g_c(z) ≥ 0 when
(second-order sufficient conditions, e.g. Nocedal & Wright, Thm. 12.6)

    dᵀ ∇²L d > 0   for d ≠ 0 with ∇g_c·d = 0 for every strongly active c,   L = Π_h − Σ_c λ_c g_c,

λ_c = |f_c| the contact forces (N). With the solution's own collocation, whose Π includes −f_c·r(s_c)
(the contact forces as dead loads), and f_c = λ_c ∇G (G the obstacle's gap of a point,
:mod:`prbcas.obstacles`), the terms λ_c ∇G·r_zz cancel and

    ∇²L = ∇²Π_dead − Σ_c λ_c (r_zᵀ ∇²G r_z − h_sz h_szᵀ / h_ss),

r_z = ∂r(s_c)/∂z (the exact derivative of the discrete centreline, :func:`position_operators`). The
last term is the envelope term of a contact in the span, whose point slides: its gap is that of the
nearest point, g(z) = min_s h(s, z), h = G(r(s; z)), with h_ss = tᵀ∇²G t + κ (n̂·ν) and
h_sz = r_zᵀ∇²G t + (n̂·ν) θ_z (t, ν the tangent and normal (−sin θ, cos θ), κ = θ′, θ_z = ∂θ(s_c)/∂z).
A zero-radius pin (G not smooth on it) has the signed distance of the pin from the member,
g = stat_s σν·(r − c), σ = sign(f·ν): ∇²L = ∇²Π_dead + λσ(θ_z aᵀ + a θ_zᵀ − κ a aᵀ), a = r_zᵀ t (the
limit R → 0 of a post). At the tip (s_c = S, a boundary of the min) and at the check arcs of a line
contact (fixed points) there is no envelope term; a pin holding the tip is the two conditions r(S) = c.
A refined line contact on [s_a, s_b] is its end forces and its distributed reaction λ(s) lumped at
Gauss points of the interval (:func:`point_constraints`).

A contact with λ ≤ ``weak_tol`` is *weakly active*: its direction is left free (the test runs on
the null space of the strongly active gradients only, larger than the critical cone), so a pass
proves a strict local minimum and a fail may be a false alarm (reported unstable: the conservative
side). ``min_eigenvalue`` μ is the smallest eigenvalue of Zᵀ∇²L Z v = μ ZᵀMZ v, Z a basis of that
null space and M the L² mass matrix of θ (the (d+3)-point rule of the collocation's checks), so that
μ (N) converges with the mesh: for a straight column under an axial force P it is P_cr − P. Stable
when μ > 1e-9·EI/S² (+inf when the contacts lock the member).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.linalg import eigh, null_space

from ..core.status import Status
from ..obstacles import Circle, Point, Wall
from .contact_detect import position_operators
from .lagrange import lagrange_basis

__all__ = ["ContactStability", "contact_stability", "lagrangian_hessian", "judge", "STABILITY_TOL"]

#: Stable when μ exceeds this times EI/S² (N).
STABILITY_TOL = 1e-9


@dataclass
class ContactStability:
    """The second-order test (module notes): ``stable``, ``min_eigenvalue`` μ (N), ``free`` (the dimension
    of the tested null space), ``weak`` (indices into the solution's contacts of the weakly active ones)."""

    stable: bool
    min_eigenvalue: float
    free: int
    weak: list = field(default_factory=list)

    @property
    def message(self) -> str:
        word = "stable" if self.stable else "unstable"
        extra = f"; {len(self.weak)} weakly active contact(s) left free" if self.weak else ""
        return (f"constrained equilibrium {word}: smallest eigenvalue of the projected Hessian of the Lagrangian "
                f"{self.min_eigenvalue:.4g} N (per unit L² norm of δθ) on {self.free} free direction(s){extra}")


def _pieces(col, z, s):
    """At arcs ``s``: r_z (P×2×n), θ_z (P×n), κ = θ′ (P,), θ (P,) of the discrete solution z."""
    s = np.asarray(s, dtype=float)
    A, C, L, W = (np.asarray(ca.DM(m).full()) for m in position_operators(col, s))
    th = np.concatenate([[0.0], z])
    tq, tp = A @ th, L @ th
    rx = -C @ (np.sin(tq)[:, None] * A) - W @ (np.sin(tp)[:, None] * L)
    ry = C @ (np.cos(tq)[:, None] * A) + W @ (np.cos(tp)[:, None] * L)
    r_z = np.stack([rx[:, 1:], ry[:, 1:]], axis=1)
    n = col.n_unknowns + 1
    th_z, kappa, theta = np.zeros((s.size, n)), np.zeros(s.size), np.zeros(s.size)
    knots = col.knot_s if hasattr(col, "knot_s") else np.linspace(0.0, col.beam.length, col.n_intervals + 1)
    for p, sp in enumerate(s):
        k = int(np.clip(np.searchsorted(knots, sp, side="right") - 1, 0, col.n_intervals - 1))
        sides = [k, k - 1] if k > 0 and np.isclose(sp, knots[k], rtol=0, atol=1e-12 * col.beam.length) else [k]
        for j in sides:  # at a knot, the mean of the two one-sided curvatures
            h = knots[j + 1] - knots[j]
            Lb, dLb = lagrange_basis(col.nodes_local, [(sp - knots[j]) / h])
            kappa[p] += (dLb[0] / h) @ th[col._node_index[j]] / len(sides)
        Lb, _ = lagrange_basis(col.nodes_local, [(sp - knots[k]) / (knots[k + 1] - knots[k])])
        th_z[p, col._node_index[k]] = Lb[0]
        theta[p] = th_z[p] @ th
    return r_z, th_z[:, 1:], kappa, theta


def _hess_gap(o, point) -> np.ndarray:
    """∇²G of a smooth obstacle at ``point`` (2×2)."""
    if isinstance(o, Wall):
        return np.zeros((2, 2))
    d = point - o.center
    rho = float(np.linalg.norm(d))
    u = d / rho
    P = (np.eye(2) - np.outer(u, u)) / rho
    return -P if isinstance(o, Circle) and o.inside else P


def _terms(c, r_z, th_z, kappa, theta, S):
    """(gradient rows, Hessian correction to ∇²Π_dead) of one contact (module notes)."""
    lam = c.magnitude
    t, nu = np.array([np.cos(theta), np.sin(theta)]), np.array([-np.sin(theta), np.cos(theta)])
    o = c.body
    tip = c.kind == "tip" or c.s >= S
    if isinstance(o, Point) and o.radius == 0.0:
        if tip:  # the tip held at the pin: r(S) = c, the force already a dead load
            return r_z, np.zeros((r_z.shape[1],) * 2)
        sigma = 1.0 if float(c.force @ nu) >= 0.0 else -1.0
        a = r_z.T @ t
        return (sigma * (r_z.T @ nu))[None, :], lam * sigma * (np.outer(th_z, a) + np.outer(a, th_z)
                                                                 - kappa * np.outer(a, a))
    n = o.normal(c.point[None, :])[0]
    G2 = _hess_gap(o, np.asarray(c.point, dtype=float))
    corr = -lam * (r_z.T @ G2 @ r_z)
    if not tip and c.kind != "line":  # a sliding contact point: the envelope term
        n_nu = float(n @ nu)
        h_ss = float(t @ G2 @ t) + kappa * n_nu
        h_sz = r_z.T @ (G2 @ t) + n_nu * th_z
        if h_ss > 1e-12 * (1.0 + abs(kappa)):  # else left out: the term is ≥ 0, so leaving it out is conservative
            corr += lam * np.outer(h_sz, h_sz) / h_ss
    return (r_z.T @ n)[None, :], corr


def point_constraints(sol, contacts: list) -> tuple[list, list]:
    """The contacts as point constraints with their multipliers, and the index of the contact each came from.

    A refined line contact (``interval`` set, :mod:`prbcas.planar.contact_line`) is the continuum of
    constraints g(r(s)) ≥ 0, s in [s_a, s_b], with multiplier λ(s) ds, plus its end forces: it becomes
    its end forces and its distributed reaction lumped at Gauss–Legendre points of the interval
    (d + 1 per mesh interval it overlaps, weights λ(s_q)·w_q), each a fixed material point (kind "line":
    no envelope term, the contact extends rather than slides). Other contacts are kept as they are.
    """
    out, owner = [], []
    col = sol.collocation
    S = col.beam.length
    knots = col.knot_s if hasattr(col, "knot_s") else np.linspace(0.0, S, col.n_intervals + 1)
    for i, c in enumerate(contacts):
        if c.kind != "line" or c.interval is None:
            out.append(c)
            owner.append(i)
            continue
        s_a, s_b = c.interval
        spans = 1 + int(np.count_nonzero((knots > s_a) & (knots < s_b)))
        x, w = np.polynomial.legendre.leggauss(spans * len(col.nodes_local))
        sq, wq = s_a + (s_b - s_a) * (x + 1) / 2, w * (s_b - s_a) / 2
        ends = [(s, np.asarray(f, dtype=float)) for s, f in zip((s_a, s_b), c.end_forces) if np.any(f)]
        arcs = np.concatenate([sq, [s for s, _ in ends]])
        points = np.asarray(sol.shape(arcs))[:, :2]
        lam = np.asarray(c.distribution(sq), dtype=float) * wq
        forces = [lq * nq for lq, nq in zip(lam, c.body.normal(points[:sq.size]))] + [f for _, f in ends]
        for s, f, r in zip(arcs, forces, points):
            kind = "tip" if s >= S else "line"
            out.append(type(c)(c.obstacle, float(s), f, r, kind, c.body))
            owner.append(i)
    return out, owner


def lagrangian_hessian(sol, weak_tol: float | None = None):
    """The pieces of the test at the contact solution ``sol``: (H, A, M, weak) with H = ∇²L (n×n, N·mm),
    A the gradients of the strongly active gaps (rows, or None), M the L² mass matrix of θ (mm) and
    ``weak`` the indices of the weakly active contacts (module notes; ``weak_tol`` as in
    :func:`contact_stability`)."""
    col, z = sol.collocation, np.asarray(sol.z, dtype=float)
    p = sol.wrench if sol.parameters is None else sol.parameters
    S = col.beam.length
    weak_tol = 1e-9 * float(col.parameter_scale(np.asarray(p, dtype=float))) / S if weak_tol is None else weak_tol
    H = np.asarray(ca.DM(col.hessian(z, p)).full())
    contacts, owner = point_constraints(sol, list(getattr(sol, "contacts", [])))
    rows, weak = [], set()
    if contacts:
        r_z, th_z, kappa, theta = _pieces(col, z, [c.s for c in contacts])
        for i, c in enumerate(contacts):
            g, corr = _terms(c, r_z[i], th_z[i], kappa[i], theta[i], S)
            H += corr
            if c.magnitude > weak_tol:
                rows.append(g)
            else:
                weak.add(owner[i])
    weak = sorted(weak)
    B = np.asarray(ca.DM(col.check_operator).full())[:, 1:]
    M = B.T @ (col.check_weights[:, None] * B)
    return H, (np.vstack(rows) if rows else None), M, weak


def contact_stability(sol, weak_tol: float | None = None) -> ContactStability:
    """The second-order test of the constrained minimum at the contact solution ``sol`` (module notes).

    Dense linear algebra on the n = K·d nodal angles (O(n³); the contacts couple every node before them).

    Parameters
    ----------
    sol : ContactSolution
        A solution of :func:`prbcas.planar.contact.solve_contact` (its collocation carries the contact
        forces as point loads), or any :class:`~prbcas.planar.solution.BeamSolution` with ``contacts``.
    weak_tol : float, optional
        λ at or below it is weakly active (default 1e-9 of the load's residual scale / S, N).
    """
    H, A, M, weak = lagrangian_hessian(sol, weak_tol)
    Z = np.eye(H.shape[0]) if A is None else null_space(A / np.linalg.norm(A, axis=1, keepdims=True))
    if Z.shape[1] == 0:
        return ContactStability(True, np.inf, 0, weak)
    mu = float(eigh(Z.T @ H @ Z, Z.T @ M @ Z, eigvals_only=True)[0])
    col = sol.collocation
    scale = float(np.max(col.EI_quad)) / col.beam.length ** 2
    return ContactStability(bool(mu > STABILITY_TOL * scale), mu, int(Z.shape[1]), weak)


def judge(sol):
    """``sol`` with the test's verdict: ``stable``, ``min_eigenvalue`` and ``stability`` set (None, NaN and None
    where ``sol`` did not succeed: there is no equilibrium to test), and a successful but unstable
    solution turned into ``success`` False with :attr:`Status.UNSTABLE`. Returns ``sol`` (judged once)."""
    if getattr(sol, "stability", None) is not None or (hasattr(sol, "stable") and not sol.success):
        return sol
    sol.stable, sol.min_eigenvalue, sol.stability = None, float("nan"), None
    if not sol.success:
        return sol
    st = contact_stability(sol)
    sol.stable, sol.min_eigenvalue, sol.stability = st.stable, st.min_eigenvalue, st
    if not st.stable:
        sol.success, sol.status = False, Status.UNSTABLE
        sol.message = f"{st.message}; {sol.message}"
    return sol
