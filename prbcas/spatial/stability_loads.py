"""Stability of a spatial rod equilibrium under loads along it: the Hencky-chain test with the loads lumped.

The test of :mod:`prbcas.spatial.stability` (the chain of :data:`~prbcas.spatial.stability.STABILITY_LINKS`
rigid links placed on the rod's shape, joint stiffness from the rod, φ0 from the unloaded rod), with the
chain's generalised forces of all the loads instead of the tip wrench's alone:

    τ_j(φ) = Ω_jᵀ Σ_{loads l on links ≥ j} ((x_l − o_j) × f_l + m_l),

where a load at arc s acts at the chain point at the same fraction of the link whose arc holds s, and the
distributed force is lumped onto each link by a 3-point Gauss rule. The tangent stiffness
A = K − ∂τ/∂φ is formed by central differences of τ (the closed form of
:class:`~prbcas.spatial.stability.ChainTangent` covers the tip wrench only); the decision is the same:
positive definite A for forces only (a conservative load: A is the chain potential's Hessian), positive
real parts of A's eigenvalues with point moments (the quasi-static test). As there, a chain that tests
unstable where placed is moved onto its own equilibrium by up to two Newton steps, and a load too small
to destabilise any configuration (total force and moment within the chain's bounds) is accepted at once.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import legendre as npleg

from .collocation_loads import LoadedRodCollocation
from .stability import MAX_JOINT_ROTATION, STABILITY_LINKS, RodStability, Verdict, left_jacobian_terms

#: Relative central-difference step of ∂τ/∂φ (rad).
DIFFERENCE_STEP = 1e-6


class _TipView:
    """The loaded collocation seen with 7 states per column (q, p), as :class:`RodStability` reads it."""

    def __init__(self, col: LoadedRodCollocation):
        self.col, self.rod = col, col.rod
        self.x_start = col.x_start_fixed
        self.n_unknowns = 7 * col.K * (col.mesh.degree + 1)

    def evaluate(self, Z7, s):
        Z7 = np.atleast_2d(Z7)
        N = Z7.shape[0]
        full = np.zeros((N, self.col.n_unknowns))
        states = full[:, :-3].reshape(N, -1, 10)
        states[:, :, :7] = Z7.reshape(N, -1, 7)
        return self.col.evaluate(full, s)[:, :, :7]


def distributed_points(layout, links: int) -> tuple:
    """(arcs (3n,), shape values × weights (3n, 3)) of the 3-point Gauss rule per link of the distributed
    force's shapes (None, None without a distributed force)."""
    if layout.shapes is None:
        return None, None
    S = layout.length
    gx, gw = npleg.leggauss(3)
    h = S / links
    s = ((np.arange(links)[:, None] + (gx[None, :] + 1.0) / 2.0) * h).ravel()
    return s, layout.distributed_at(s) * np.tile(gw * h / 2.0, links)[:, None]


def lumped_loads(layout, p, links: int, rule=None) -> tuple:
    """(link index (L,), fraction (L,), forces (L, 3), moments (L, 3)) of the load ``p`` on a chain of
    ``links`` equal links: the tip wrench, the point wrenches and the distributed force (3-point Gauss per link;
    ``rule`` the :func:`distributed_points` of the layout, if computed)."""
    S = layout.length
    tip, points, coeffs = layout.unpack(p)
    arcs = np.concatenate([[S], layout.arcs])
    wrenches = np.vstack([tip[None], points])
    if layout.shapes is not None:
        s, weighted = distributed_points(layout, links) if rule is None else rule
        q = weighted * coeffs[None, :]
        arcs = np.concatenate([arcs, s])
        wrenches = np.vstack([wrenches, np.hstack([q, np.zeros_like(q)])])
    t = arcs * links / S
    index = np.minimum(np.floor(t).astype(int), links - 1)
    return index, t - index, wrenches[:, :3], wrenches[:, 3:]


class LoadedRodStability:
    """The test of the module notes for one loaded collocation, on the tip-only test's chain and φ0."""

    def __init__(self, col: LoadedRodCollocation, z_unloaded, links: int = STABILITY_LINKS):
        self.col, self.links = col, links
        self.view = _TipView(col)
        self.base = RodStability(self.view, self.to_tip(z_unloaded), links)
        self.chain = self.base.chain
        self._rule = distributed_points(col.layout, links)

    def to_tip(self, z) -> np.ndarray:
        """The (q, p) columns of ``z`` as a tip-only collocation's unknowns."""
        return self.col.states(np.asarray(z, dtype=float))[0, :, :7].ravel()

    def torques(self, phi, loads) -> tuple:
        """τ(φ) (3n,) of the lumped ``loads``, with the joint axes Ω and the joint positions o."""
        n, chain = self.links, self.chain
        phi = phi.reshape(n, 3)
        sinc, b, c, _, _ = left_jacobian_terms(phi)
        P = np.stack([np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]]) for v in phi])
        P2 = P @ P
        E = np.eye(3) + sinc[:, None, None] * P + b[:, None, None] * P2
        F = np.empty((n + 1, 3, 3))
        F[0] = chain.base
        for i in range(n):
            F[i + 1] = F[i] @ E[i]
        o = np.concatenate([np.zeros((1, 3)), np.cumsum(chain.l[:, None] * F[1:, :, 2], axis=0)])
        Om = F[:-1] @ (np.eye(3) + b[:, None, None] * P + c[:, None, None] * P2)
        index, frac, force, moment = loads
        x = o[index] + (frac * chain.l[index])[:, None] * F[index + 1, :, 2]
        beyond = index[None, :] >= np.arange(n)[:, None]  # (n, L): load l acts on joint j
        arm = x[None, :, :] - o[:-1, None, :]
        total = np.einsum("jl,jla->ja", beyond, np.cross(arm, force[None]) + moment[None])
        return np.einsum("jba,jb->ja", Om, total).ravel()

    def tangent(self, phi, loads) -> tuple:
        """(A = K − ∂τ/∂φ by central differences, r = K(φ − φ0) − τ)."""
        m = phi.size
        D = np.empty((m, m))
        for i in range(m):
            e = np.zeros(m)
            e[i] = DIFFERENCE_STEP
            D[:, i] = (self.torques(phi + e, loads) - self.torques(phi - e, loads)) / (2 * DIFFERENCE_STEP)
        r = (self.chain.k * (phi.reshape(-1, 3) - self.chain.phi0)).ravel() - self.torques(phi, loads)
        return np.diag(self.chain.k.ravel()) - D, r

    def assess(self, z, p) -> Verdict:
        """Whether the solution ``z`` under the load parameters ``p`` is stable (module notes)."""
        loads = lumped_loads(self.col.layout, np.asarray(p, dtype=float), self.links, self._rule)
        _, _, force, moment = loads
        fb, mb = self.base._force_bound, self.base._moment_bound
        if np.linalg.norm(force, axis=1).sum() * fb + np.linalg.norm(moment, axis=1).sum() * mb < self.base._k_min:
            return Verdict(True)
        try:
            phi, frames = self.base.configuration(self.to_tip(z), frames=True)
        except ValueError as exc:
            return Verdict(False, note=f"the {self.links}-link chain of the test cannot follow the shape ({exc})")
        if np.linalg.norm(phi, axis=1).max() > MAX_JOINT_ROTATION:
            return Verdict(False, note=f"a joint of the {self.links}-link chain of the test turns by more than "
                                       f"{math.degrees(MAX_JOINT_ROTATION):.0f}°")
        phi = phi.ravel()
        with_moment = bool(np.any(moment))
        A, r = self.tangent(phi, loads)
        blocks = lambda ph: self.chain.tangent(ph, np.zeros(6))[2:]  # noqa: E731  tip Jacobian blocks
        verdict = self.base._verdict(A, with_moment, blocks(phi))
        for _ in range(0 if verdict.stable else 2):
            try:
                step = np.linalg.solve(A, r)
            except np.linalg.LinAlgError:
                break
            A2, r2 = self.tangent(phi - step, loads)
            if not np.abs(r2).max() < np.abs(r).max():
                break
            phi, A, r = phi - step, A2, r2
            verdict = self.base._verdict(A, with_moment, blocks(phi))
        return verdict


def loaded_stability_for(col: LoadedRodCollocation, z_unloaded, key) -> LoadedRodStability | None:
    """The :class:`LoadedRodStability` of ``col``, cached on it; None if the chain cannot follow the unloaded rod."""

    def build():
        try:
            return LoadedRodStability(col, z_unloaded)
        except ValueError:
            return None

    return col.cached(("stability", key), build)
