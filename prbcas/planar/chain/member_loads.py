"""Loads along the member on the PRB chain: arcs mapped to chain points, per-link loads, joint torques.

Where a load acts
-----------------
The chain's joints sit at arc positions σ_0 < σ_1 < … < σ_n of the member (σ_0 the base point, joint 1;
σ_n the tip): ``info["joint_arc_lengths"]`` when the model records them (chord links, Algorithm 1),
else the cumulative link lengths from the base, σ_0 = l0, σ_i = l0 + l_1 + … + l_i (:func:`chain_arcs`).
A load at arc s ∈ (σ_{j−1}, σ_j] acts at the chain point at the same fraction t = (s − σ_{j−1}) /
(σ_j − σ_{j−1}) of link j, r_j(t) = b + Σ_{k<j} l_k e(θ_k) + t l_j e(θ_k), with b = (l0, 0) the end of
the rigid base segment and e(θ) = (cos θ, sin θ); a load at s ∈ (0, σ_0] acts on the rigid base segment
(at t·b) and does no work. A point moment at s acts on link j (it turns with θ_j); the tip's on θ̂_{n+1}.
A distributed force q(s) (N/mm, per unit arc) is integrated along each link that way, by a Gauss-Legendre
rule of :data:`GAUSS_NODES` nodes per link on the arc interval (exact for a constant q, whose integrand
t(s)·q is linear; the shapes are evaluated at the mapped arcs).

Per-link loads (the generalised load)
-------------------------------------
All loads are dead loads, so their potential is linear in the constant *per-link loads*

    V_load(θ) = −Σ_k l_k G_k·e(θ_k) − Σ_k M_k θ_k − c0,

with G_k = Σ_{loads beyond link k} f + Σ_{loads on link k} t f (+ ∫ the same of q), M_k the point
moments on link k (and the tip moment on link n), c0 the θ-independent rest (the work through the rigid
base and the tip offset). A tip wrench alone is G_k = F for every k, M = m e_n. The joint torques are
τ_i = −∂V_load/∂φ_i = Σ_{k≥i} [l_k (G_k,y cos θ_k − G_k,x sin θ_k) + M_k], i.e. τ_i = Σ_j J_i(s_j)ᵀ w_j +
∫ J_i(s)ᵀ q(s) ds, and in the absolute angles the Hessian of V stays tridiagonal (only its diagonal
depends on the load), so the O(n) Newton of :mod:`prbcas.planar.chain.newton` runs unchanged on a
:class:`LoadedChain` whose load rows are ``[G_x (n), G_y (n), M (n), c0]`` (linear in the load, so
the load continuation's λ-scaling applies to them as to a tip wrench).
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import legendre as npleg

from ...core.along_member import AlongMember
from ...core.member_loads import PLANAR, LoadLayout
from ..loads import LoadSet
from .closed_form import ChainArrays, positive_pivots, reverse_cumsum, tridiagonal_ldl

__all__ = ["GAUSS_NODES", "LoadedChain", "along_rows", "chain_arcs", "chain_length", "load_operator", "load_rows",
           "load_torques", "locate_arcs", "tip_rows"]

#: Gauss-Legendre nodes per link for a distributed force (exact for polynomial shapes up to degree 14).
GAUSS_NODES = 8


def chain_arcs(model) -> np.ndarray:
    """Arc positions σ_0..σ_n (n+1,) of the chain's base point (joint 1), joints 2..n and tip (module notes).

    The model's ``info["joint_arc_lengths"]`` (n+1 entries, or n entries after σ_0 = l0) when recorded,
    else l0 plus the cumulative link lengths.
    """
    sigma = model.info.get("joint_arc_lengths")
    if sigma is None:
        return np.concatenate([[model.base_length], model.base_length + np.cumsum(model.lengths)])
    from ..fit.joints import check_model_links  # the recorded arcs' checks (a lazy import: fit imports chain)

    check_model_links(model)
    sigma = np.asarray(sigma, dtype=float)
    return sigma if sigma.size == model.dof + 1 else np.concatenate([[model.base_length], sigma])


def locate_arcs(sigma: np.ndarray, s: np.ndarray):
    """(link index j (1..n, 0 for the rigid base), fraction t) of arcs s (module notes)."""
    s = np.asarray(s, dtype=float)
    j = np.searchsorted(sigma, s, side="left")  # s in (σ_{j−1}, σ_j]
    j = np.clip(j, 0, sigma.size - 1)
    lo = np.where(j > 0, sigma[np.maximum(j - 1, 0)], 0.0)
    hi = sigma[j]
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(hi > lo, (s - lo) / np.where(hi > lo, hi - lo, 1.0), 1.0)
    return j, np.clip(t, 0.0, 1.0)  # an arc within round-off past σ_n is the tip


def _add(B, n: int, l0: float, j: int, t: float, comp: int, col: int, weight: float) -> None:
    """Add force component ``comp`` (0 x, 1 y) of the load in p's column ``col`` (times ``weight``), acting at
    link j (0: the rigid base) at fraction t, to the operator B (module notes)."""
    if j == 0:  # on the rigid base segment: only the constant work fx·t·l0
        if comp == 0:
            B[3 * n, col] += weight * t * l0
        return
    B[comp * n:comp * n + j - 1, col] += weight  # the links before link j carry it fully
    B[comp * n + j - 1, col] += weight * t
    if comp == 0:
        B[3 * n, col] += weight * l0


def load_operator(layout: LoadLayout, n: int, sigma: np.ndarray, base_length: float = 0.0,
                  tip_offset: float = 0.0, nodes: int = GAUSS_NODES) -> np.ndarray:
    """B (3n+1, layout.n_params): a load's rows [G_x, G_y, M, c0] = B p (module notes).

    ``sigma`` are the chain's joint arcs σ_0..σ_n (:func:`chain_arcs`); the layout's arcs lie in (0, σ_n].
    """
    B = np.zeros((3 * n + 1, layout.n_params))
    l0 = float(base_length)
    for comp in (0, 1):  # the tip wrench: its force on every link, its moment on θ̂_{n+1} = θ_n + φ_{n+1}
        _add(B, n, l0, n, 1.0, comp, comp, 1.0)
    B[3 * n - 1, 2] += 1.0
    B[3 * n, 2] += tip_offset
    js, ts = locate_arcs(sigma, layout.arcs)
    for a, (j, t) in enumerate(zip(js.tolist(), ts.tolist())):
        c = 3 * (1 + a)
        for comp in (0, 1):
            _add(B, n, l0, j, t, comp, c + comp, 1.0)
        if j > 0:  # a point moment turns with its link (none on the clamped rigid base)
            B[2 * n + j - 1, c + 2] += 1.0
    if layout.shapes is not None:
        col0 = 3 * (1 + layout.arcs.size)
        gx, gw = npleg.leggauss(nodes)
        edges = np.concatenate([[0.0], sigma])
        for j in range(n + 1):  # j = 0: the rigid base segment [0, σ_0]
            a, b = float(edges[j]), float(edges[j + 1])
            if b <= a:
                continue
            s = a + (b - a) * (gx + 1.0) / 2.0
            w = gw * (b - a) / 2.0
            q = layout.distributed_at(s) * w[:, None]  # (nodes, 2): q(s) ds at the nodes
            for t, qn in zip((s - a) / (b - a), q):
                for comp in (0, 1):
                    _add(B, n, l0, j, float(t), comp, col0 + comp, float(qn[comp]))
    return B


def tip_rows(W: np.ndarray, n: int, base_length: float = 0.0, tip_offset: float = 0.0) -> np.ndarray:
    """The load rows [G_x, G_y, M, c0] (N, 3n+1) of tip wrenches W (N, 3)."""
    W = np.atleast_2d(np.asarray(W, dtype=float))
    R = np.zeros((W.shape[0], 3 * n + 1))
    R[:, :n], R[:, n:2 * n] = W[:, 0:1], W[:, 1:2]
    R[:, 3 * n - 1] = W[:, 2]
    R[:, 3 * n] = W[:, 0] * base_length + W[:, 2] * tip_offset
    return R


def load_rows(model, layout: LoadLayout, P: np.ndarray, sigma=None) -> np.ndarray:
    """The load rows (N, 3n+1) of the loads P (N, n_params) of ``layout`` on ``model``'s chain.

    ``sigma`` overrides the chain's joint arcs (default :func:`chain_arcs`).
    """
    sigma = chain_arcs(model) if sigma is None else np.asarray(sigma, dtype=float)
    B = load_operator(layout, model.dof, sigma, model.base_length, model.tip_offset)
    return np.atleast_2d(np.asarray(P, dtype=float)) @ B.T


def load_torques(model, phi, layout: LoadLayout, P, sigma=None) -> np.ndarray:
    """Joint torques τ_i = Σ_j J_i(s_j)ᵀ w_j + ∫ J_i(s)ᵀ q(s) ds of the loads P at φ: (N, n) (or (n,))."""
    Phi = np.asarray(phi, dtype=float)
    single = Phi.ndim == 1
    rows = load_rows(model, layout, P, sigma)
    Theta = np.cumsum(np.atleast_2d(Phi), axis=1)
    if rows.shape[0] == 1 and Theta.shape[0] > 1:
        rows = np.repeat(rows, Theta.shape[0], axis=0)
    out = LoadedChain.of(model).torques(Theta, rows)
    return out[0] if single else out


class LoadedChain(ChainArrays):
    """:class:`~prbcas.planar.chain.closed_form.ChainArrays` whose loads are per-link load rows.

    The rows ``W`` (N, 3n+1) are ``[G_x (n), G_y (n), M (n), c0]`` (module notes) instead of tip
    wrenches; tip pose and Jacobian are the chain's; torques, energy, gradient, Hessian diagonal and the
    convexity test are those of the per-link loads, so :mod:`prbcas.planar.chain.newton` runs on it as is.
    """

    @classmethod
    def of(cls, model) -> LoadedChain:
        """The loaded closed-form chain of a :class:`prbcas.PRBModel`."""
        return cls(model.lengths, model.stiffness, model.phi0, model.tip_offset, model.base_length)

    def split(self, W: np.ndarray):
        """(G_x, G_y, M, c0) of load rows."""
        n = self.n
        return W[:, :n], W[:, n:2 * n], W[:, 2 * n:3 * n], W[:, 3 * n]

    def from_tip(self, W3: np.ndarray) -> np.ndarray:
        """Load rows of tip wrenches (N, 3)."""
        return tip_rows(W3, self.n, self.l0, self.offset)

    def torques(self, Theta, W, cs=None):
        """τ = −∂V_load/∂φ (N×n)."""
        c, s = cs or self.trig(Theta)
        Gx, Gy, M, _ = self.split(W)
        return reverse_cumsum((Gy * c - Gx * s) * self.l + M)

    def energy(self, Theta, W, cs=None):
        """V = ½(φ − φ0)ᵀK(φ − φ0) + V_load per row (N,)."""
        c, s = cs or self.trig(Theta)
        Gx, Gy, M, c0 = self.split(W)
        dphi = self.relative(Theta) - self.phi0
        work = ((Gx * c + Gy * s) * self.l + M * Theta).sum(axis=1) + c0
        return 0.5 * (dphi**2) @ self.k - work

    def gradient_theta(self, Theta, W, cs=None):
        """∇_θ V (N×n)."""
        c, s = cs or self.trig(Theta)
        Gx, Gy, M, _ = self.split(W)
        v = self.k * (self.relative(Theta) - self.phi0)
        g = v.copy()
        g[:, :-1] -= v[:, 1:]
        return g + (Gx * s - Gy * c) * self.l - M

    def hessian_diagonal(self, Theta, W, cs=None):
        """Diagonal of ∇²_θ V (N×n); the off-diagonal is :attr:`hess_off`."""
        c, s = cs or self.trig(Theta)
        Gx, Gy, _, _ = self.split(W)
        return self.hess_diag0 + (Gx * c + Gy * s) * self.l

    def convex(self, W):
        """True where V is strictly convex in θ for every configuration (DᵀKD − diag(l_k |G_k|) ≻ 0)."""
        Gx, Gy, _, _ = self.split(W)
        return positive_pivots(tridiagonal_ldl(self.hess_diag0 - np.hypot(Gx, Gy) * self.l, self.hess_off), self.k_max)


def chain_length(sigma) -> float:
    """The arc range (0, σ_n] of loads on a chain, σ_n widened by round-off (1e-9·σ_n): a load given at
    the member's tip S lies on the chain whose cumulative link lengths round just below S."""
    return float(sigma[-1]) * (1.0 + 1e-9)


def along_rows(model, wrench, W, single, point_loads, distributed):
    """The per-link load rows (:mod:`.member_loads`) of tip wrenches W with the loads along the member
    (of a LoadSet, or ``point_loads``/``distributed``), or None for tip loads only.

    One wrench: ``point_loads`` a sequence of ``(s, fx, fy, m)``, ``distributed`` (qx, qy) (numbers or
    profiles of s). Several: the forms of :class:`prbcas.LoadSet` (a mapping arc → (N, 3) wrenches, an
    (N, 2) array or one pair for all).
    """
    carried = wrench.along if isinstance(wrench, LoadSet) else None
    along = AlongMember.of_call(PLANAR, carried, W.shape[0], single, point_loads, distributed, "LoadSet")
    if along is None:
        return None
    sigma = chain_arcs(model)
    return load_rows(model, along.layout(chain_length(sigma)), along.parameters(W), sigma)
