"""The PRB fast path of the contact estimator: the chain with point forces at the chain points of their arcs.

A contact at arc s_c of the member acts on the fitted chain (:class:`prbcas.PRBModel`, Fig. 2) at the
chain point of the same arc: on link i (the link holding s_c, links measured from the end of the
rigid base l0), at the same fraction t of the link, p_c = q_{i−1} + t·l_i·(cos Φ_i, sin Φ_i), with
q_j the joint points and Φ_i = Σ_{m≤i} φ_m. Its joint torques are τ = J_c(φ)ᵀf (Eq. 7 for a point
force): τ_m = (p_c − q_{m−1}) × f for the joints m ≤ i proximal to it, zero beyond. The equilibrium
K(φ − φ0) = J_tipᵀw + Σ_c J_cᵀf_c is solved by Newton on its stiffness (K − ∂(J_tipᵀw)/∂φ from
:func:`prbcas.planar.chain.chain_functions`, minus ∂(Σ J_cᵀf_c)/∂φ in closed form), from the last
state; a point marker at arc s_i is the chain point of s_i. Derivatives along the equilibrium:
dφ/dθ = (∇²V)⁻¹ ∂τ/∂θ, with ∂τ_m/∂f = ((p_c − q_{m−1}) × e_x, × e_y) and ∂τ_m/∂s_c = e(Φ_i) × f
(one-sided at a joint, where the chain point's path kinks). Points with known arcs only; no
curvatures (a chain has no curvature), no distributed load.
"""

from __future__ import annotations

import numpy as np

from .contact_problem import ContactProblem, State


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


class ChainContactProblem:
    """r(θ), J(θ) over the chain (the interface of :class:`.contact_problem.ContactProblem`)."""

    def __init__(self, model, obs, k: int, tip_free: bool, tip_known):
        from ..planar.chain import chain_functions
        from .prb import wrench_scales_of_chain

        self.model, self.obs, self.k, self.tip_free = model, obs, int(k), bool(tip_free)
        self.fns, self.par = chain_functions(model.dof), model.parameters
        S = model.total_length
        self.const = np.array([S])
        self.tip_known = np.asarray(tip_known, float)
        sc = wrench_scales_of_chain(model)
        self.scales = np.r_[np.full(k, S), np.tile(sc[:2], k), sc if tip_free else []]
        self.size = self.scales.size
        self.sig = obs.sigmas()
        self.y = obs.vector()
        self.noise, self.prior = 1.0, None
        self.ends = model.base_length + np.r_[0.0, np.cumsum(model.lengths)]

    prior_rows = ContactProblem.prior_rows  # the same prior rows and feasible arcs as the continuum problem
    clip = ContactProblem.clip

    def _split(self, theta):
        k = self.k
        tip = theta[3 * k:3 * k + 3] if self.tip_free else self.tip_known
        return theta[:k], theta[k:3 * k].reshape(k, 2), tip

    # -- chain kinematics -------------------------------------------------------------------------
    def _frame(self, phi):
        """Joint points q_0..q_n (n+1, 2) and link directions e_i (n, 2)."""
        Phi = np.cumsum(phi)
        e = np.column_stack([np.cos(Phi), np.sin(Phi)])
        q = np.vstack([[self.model.base_length, 0.0], [self.model.base_length, 0.0] +
                       np.cumsum(self.model.lengths[:, None] * e, axis=0)])
        return q, e

    def _points(self, phi, s):
        """Chain points of arcs s: (m, 2), their link index (−1 on the rigid base) and e of their link."""
        q, e = self._frame(phi)
        s = np.asarray(s, float)
        i = np.clip(np.searchsorted(self.ends, s, side="left") - 1, -1, self.model.dof - 1)
        base = s <= self.model.base_length
        i = np.where(base, -1, np.maximum(i, 0))
        ii = np.maximum(i, 0)
        p = q[ii] + (s - self.ends[ii])[:, None] * e[ii]
        p[base] = np.column_stack([s[base], np.zeros(base.sum())])
        return p, i, e[ii], q

    def _point_torques(self, phi, arcs, forces):
        """τ = Σ_c J_cᵀf_c (n,), ∂τ/∂φ (n, n), ∂τ/∂f (n, k, 2), ∂τ/∂s (n, k)."""
        n, k = self.model.dof, len(arcs)
        p, idx, ec, q = self._points(phi, arcs)
        tau, dtau = np.zeros(n), np.zeros((n, n))
        dtf, dts = np.zeros((n, k, 2)), np.zeros((n, k))
        rot = np.array([[0.0, -1.0], [1.0, 0.0]])
        for c in range(k):
            i = idx[c]
            if i < 0:
                continue
            m = np.arange(i + 1)
            arm = p[c][None, :] - q[m]  # (i+1, 2)
            tau[m] += _cross(arm, forces[c][None, :])
            dtf[m, c, 0], dtf[m, c, 1] = -arm[:, 1], arm[:, 0]
            dts[m, c] = _cross(ec[c][None, :], forces[c][None, :])
            for j in range(i + 1):  # ∂(p_c − q_{m−1})/∂φ_j = R90(p_c − q_{j−1}) − [j < m] R90(q_{m−1} − q_{j−1})
                dp = rot @ (p[c] - q[j])
                dq = (rot @ (q[m] - q[j]).T).T * (m > j)[:, None]
                dtau[m, j] += _cross(dp[None, :] - dq, forces[c][None, :])
        return tau, dtau, dtf, dts

    # -- the problem's interface ------------------------------------------------------------------
    def solve(self, theta, state=None) -> State:
        arcs, forces, tip = self._split(np.asarray(theta, float))
        phi = self.model.phi0.copy() if state is None else state.z.copy()
        ok = False
        for _ in range(60):
            tau, dtau, _, _ = self._point_torques(phi, arcs, forces)
            g = self.model.stiffness * (phi - self.model.phi0) - self.model.torques(phi, tip) - tau
            if np.max(np.abs(g)) <= 1e-12 * float(np.max(self.model.stiffness)):
                ok = True
                break
            H = np.asarray(self.fns["residual_jacobian"](phi, tip, self.par)) - dtau
            step = np.linalg.solve(H, g)
            phi = phi - step * min(1.0, 0.5 / max(float(np.max(np.abs(step))), 1e-300))
        if ok:
            dtau = self._point_torques(phi, arcs, forces)[1]
            H = np.asarray(self.fns["residual_jacobian"](phi, tip, self.par)) - dtau
            ok = bool(np.all(np.linalg.eigvalsh(0.5 * (H + H.T)) > 0))
        return State(np.asarray(theta, float), None, phi, ok)

    def linearise(self, state: State, feet=None, derivatives: bool = True):
        obs, k = self.obs, self.k
        arcs, forces, tip = self._split(state.theta)
        phi = state.z
        p, idx, _, q = self._points(phi, obs.point_s)
        r = (self.y - np.r_[p[:, 0], p[:, 1]]) / (self.sig * self.noise)
        if not derivatives:
            return r, None, None
        _, dtau, dtf, dts = self._point_torques(phi, arcs, forces)
        H = np.asarray(self.fns["residual_jacobian"](phi, tip, self.par)) - dtau
        dT = [dts, dtf.reshape(self.model.dof, 2 * k)]
        if self.tip_free:
            dT.append(self.model.jacobian(phi).T)
        dphi = np.linalg.solve(H, np.hstack(dT))  # n × size
        rot = np.array([[0.0, -1.0], [1.0, 0.0]])
        m, n = len(obs.point_s), self.model.dof
        dp = np.zeros((m, 2, n))
        for j in range(n):
            prox = (idx >= j)[:, None]
            dp[:, :, j] = np.where(prox, (rot @ (p - q[j]).T).T, 0.0)
        Jp = np.einsum("mcn,ns->mcs", dp, dphi)
        J = np.vstack([Jp[:, 0], Jp[:, 1]]) / (self.sig * self.noise)[:, None]
        return r, J, None


def check_prb(model, obs, distributed) -> None:
    """The PRB path's limits: a fitted PRBModel, points with known arcs, no curvatures, no distributed load."""
    from ..planar.chain import PRBModel

    if not isinstance(model, PRBModel):
        raise ValueError("method='prb' needs a fitted prbcas.PRBModel as model")
    if obs.point_s is None or len(obs.curvatures):
        raise ValueError("method='prb' estimates contacts from points with known arcs s only (no curvatures, "
                         "no unknown arcs): use method='continuum'")
    if np.any(np.asarray(distributed) != 0):
        raise ValueError("method='prb' does not model a distributed load: use method='continuum'")
