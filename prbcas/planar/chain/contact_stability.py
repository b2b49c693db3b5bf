"""Stability of a PRB chain's equilibrium against rigid obstacles: the second-order test of the constrained minimum.

A chain pressed against an obstacle is held by it, so the test of the free chain (∇²V positive
definite, :mod:`prbcas.planar.chain.equilibrium`) says nothing about it: it would take the contact
force for a dead load. The equilibrium φ* of :mod:`prbcas.planar.chain.contact` is a strict local
minimum of V(φ) (Eq. 7's energy) subject to the gaps g_c(φ) ≥ 0 when (second-order sufficient
conditions, e.g. Nocedal & Wright, Thm. 12.6)

    dᵀ ∇²L(φ*) d > 0   for every d ≠ 0 with ∇g_c(φ*)·d = 0 for every strongly active c,
    L(φ) = V(φ) − Σ_c λ_c g_c(φ),

λ_c ≥ 0 the contact forces. The active contacts are *features* of the polyline of links:

* a **vertex** (a joint or the tip) on an obstacle: g(φ) = G(p_j(φ)), G the obstacle's gap of a
  point (:mod:`prbcas.obstacles`; a wall and a lumen touch only there, G being linear or concave
  along a link);
* a link touching a round obstacle (a post, a disc kept outside) **in its span**: g(φ) = G(q(φ)),
  q = a + t(φ)(b − a) the link's point nearest the centre (the projection t(φ), not clamped there).
  This is the gap of the nearest point, min over the link; since t is differentiated with φ, its
  Hessian carries the envelope term of the sliding contact point.

The multipliers are those of the stationarity condition ∇V = Σ λ_c ∇g_c, found by non-negative
least squares over the touching features (gap within 1e-6 of the chain's length). A feature with
λ_c ≤ ``weak_tol`` (a touching contact that carries no force) is *weakly active*: its direction is
left free, i.e. the test is made on the null space of the strongly active gradients only, a larger
space than the critical cone {∇g_c·d ≥ 0}: a pass proves a strict local minimum, a fail may be a
false alarm (reported as unstable, the conservative side). The reported ``min_eigenvalue`` is the
smallest eigenvalue of Zᵀ∇²L Z, Z an orthonormal basis of that null space (N·mm/rad²; +inf when the
contacts lock the chain, Z empty); stable when it exceeds ``1e-9·max k``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.linalg import null_space
from scipy.optimize import nnls

from ...obstacles import Circle, Wall

__all__ = ["ChainContactStability", "chain_contact_stability", "STABILITY_TOL"]

#: Stable when the smallest projected eigenvalue exceeds this times the largest joint stiffness.
STABILITY_TOL = 1e-9


@dataclass
class ChainContactStability:
    """The second-order test (module notes). ``features`` name the touching contacts ("vertex", obstacle,
    point index) or ("span", obstacle, link index), ``multipliers`` their λ (N), ``weak`` the indices
    of the weakly active ones, ``free`` the dimension of the tested null space, ``residual`` the
    stationarity residual ‖∇V − Σλ∇g‖∞ (N·mm)."""

    stable: bool
    min_eigenvalue: float
    free: int
    features: list = field(default_factory=list)
    multipliers: np.ndarray = field(default_factory=lambda: np.zeros(0))
    weak: list = field(default_factory=list)
    residual: float = 0.0

    @property
    def message(self) -> str:
        word = "stable" if self.stable else "unstable"
        extra = f"; {len(self.weak)} weakly active contact(s) left free" if self.weak else ""
        return (f"constrained equilibrium {word}: smallest eigenvalue of the projected Hessian of the Lagrangian "
                f"{self.min_eigenvalue:.4g} N·mm/rad² on {self.free} free direction(s){extra}")


def _round(o) -> bool:
    """A round obstacle kept outside (a link can touch it in its span)."""
    return not isinstance(o, Wall) and not (isinstance(o, Circle) and o.inside)


def _features(model, obstacles, phi, gap_tol):
    """The touching features at φ (module notes) and their symbolic gaps (of the CasADi symbol ``x``)."""
    x = ca.SX.sym("phi", model.dof)
    xy_sym = model.function("joints")(x, ca.DM(model.parameters))
    pts = model.joints(phi)
    lengths = np.concatenate([[model.base_length], model.lengths])
    feats, gaps = [], []
    for k, o in enumerate(obstacles):
        near_ends = set()
        if _round(o):
            c = o.center
            for i, L in enumerate(lengths):
                a, b = pts[i], pts[i + 1]
                if L <= 0.0 or i == 0:  # the rigid base segment cannot move
                    continue
                t = float(np.dot(c - a, b - a) / np.dot(b - a, b - a))
                if not 1e-9 < t < 1 - 1e-9:
                    near_ends.add(i + int(t >= 0.5))
                    continue
                q = a + t * (b - a)
                if abs(float(o.gap(q[0], q[1]))) <= gap_tol:
                    A, B = xy_sym[:, i], xy_sym[:, i + 1]
                    ts = ((c[0] - A[0]) * (B[0] - A[0]) + (c[1] - A[1]) * (B[1] - A[1])) / ca.sumsqr(B - A)
                    qs = A + ts * (B - A)
                    feats.append(("span", k, i))
                    gaps.append(o.gap(qs[0], qs[1]))
        for j in range(2, pts.shape[0]):  # points 0 and 1 (the base and the base segment's end) are fixed
            if _round(o) and j not in near_ends:
                continue
            if abs(float(o.gap(pts[j, 0], pts[j, 1]))) <= gap_tol:
                feats.append(("vertex", k, j))
                gaps.append(o.gap(xy_sym[0, j], xy_sym[1, j]))
    return x, feats, gaps


def chain_contact_stability(model, wrench, obstacles, phi, weak_tol: float | None = None,
                            gap_tol: float | None = None) -> ChainContactStability:
    """The second-order test of the constrained minimum at the chain equilibrium ``phi`` (module notes).

    Parameters
    ----------
    model : PRBModel
    wrench : array_like (3,)
        The tip wrench [fx, fy, m] (N, N, N·mm).
    obstacles : sequence of prbcas.obstacles Point / Wall / Circle
    phi : array_like (n,)
        An equilibrium against the obstacles (e.g. ``chain_contact_equilibrium(...).phi``).
    weak_tol : float, optional
        λ at or below it is weakly active (default 1e-9 of |F| + (|m| + max k)/L, N).
    gap_tol : float, optional
        A feature within it of an obstacle is touching (default 1e-6 of the chain's length, mm).

    Returns
    -------
    ChainContactStability
    """
    phi = np.asarray(phi, dtype=float)
    w = np.asarray(wrench, dtype=float)
    kmax = float(np.max(model.stiffness))
    if weak_tol is None:
        weak_tol = 1e-9 * (np.hypot(w[0], w[1]) + (abs(w[2]) + kmax) / model.total_length)
    gap_tol = 1e-6 * model.total_length if gap_tol is None else gap_tol
    x, feats, gaps = _features(model, obstacles, phi, gap_tol)
    V = model.function("energy")(x, ca.DM(w), ca.DM(model.parameters))
    lam_s = ca.SX.sym("lam", len(gaps))
    g = ca.vertcat(*gaps) if gaps else ca.SX(0, 1)
    L = V - ca.dot(lam_s, g) if gaps else V
    fn = ca.Function("chain_contact_lagrangian", [x, lam_s],
                     [ca.gradient(V, x), ca.jacobian(g, x), ca.hessian(L, x)[0]])
    dV, Jg, _ = (np.asarray(v.full()) for v in fn(phi, np.zeros(len(gaps))))
    dV = dV.ravel()
    lam = nnls(Jg.T, dV)[0] if gaps else np.zeros(0)
    res = float(np.max(np.abs(dV - Jg.T @ lam))) if gaps else float(np.max(np.abs(dV)))
    H = np.asarray(fn(phi, lam)[2].full())
    strong = lam > weak_tol
    weak = [i for i in range(len(feats)) if not strong[i]]
    A = Jg[strong]
    Z = null_space(A / np.linalg.norm(A, axis=1, keepdims=True)) if A.size else np.eye(model.dof)
    mu = float(np.linalg.eigvalsh(Z.T @ H @ Z)[0]) if Z.shape[1] else np.inf
    return ChainContactStability(bool(mu > STABILITY_TOL * kmax), mu, int(Z.shape[1]), feats, lam, weak, res)
