"""The contact estimator's least-squares problem: whitened residual and Jacobian over the unknowns θ.

θ = (s_1, …, s_k, f_1x, f_1y, …, f_kx, f_ky[, F_x, F_y, m]) — the contact arcs, their forces and,
with ``tip="free"``, the tip wrench — is mapped into the parameters p of
:class:`.contact_model.ContactModel` with the known loads (a known tip wrench, the distributed
force). The residual is r = (y − ŷ(θ))/σ over the observations of :mod:`.observations`, with
Jacobian J = (dŷ/dθ)/σ along the equilibrium (implicit-function theorem, exact).

Points of unknown arc length are handled as :mod:`.shape` handles them (variable projection): each
point's arc is the foot of its normal on the current curve and only the normal component
n_iᵀ(p_i − r(s_i)) is a residual (both components for a foot at an end of the member), so the
covariance is the Cramér-Rao bound with the point arcs as nuisance parameters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .contact_model import ContactModel, member_constants

#: Smallest gap between contact arcs, and between a contact and the member's ends, as a fraction of S.
GAP = 1e-3


@dataclass
class State:
    """A solved shape: the unknowns θ, the model parameters p, the nodal θ values z, and ok."""

    theta: np.ndarray
    p: np.ndarray
    z: np.ndarray
    success: bool


class ContactProblem:
    """r(θ), J(θ) for k contacts on one member with one set of observations."""

    def __init__(self, beam, obs, k: int, tip_free: bool, tip_known, distributed):
        self.obs, self.k, self.tip_free = obs, int(k), bool(tip_free)
        S = beam.length
        grid = np.linspace(0.0, S, 33)
        EIs, kaps = beam.EI(grid), beam.curvature(grid)
        uniform = np.ptp(EIs) == 0.0 and np.ptp(kaps) == 0.0
        EI = float(beam.EI(np.array([0.0]))[0]) if uniform else float(np.mean(EIs))
        kap = float(beam.curvature(np.array([0.0]))[0]) if uniform else float(np.mean(kaps))
        self.const = np.array([S, EI, kap])
        self.model = ContactModel(self.k, uniform=uniform)
        self._member = None if uniform else beam
        self.fixed = np.zeros(self.model.n_params)
        self.fixed[3 * k:3 * k + 3] = tip_known
        self.fixed[3 * k + 3:] = distributed
        self.free = np.r_[np.arange(3 * k), np.arange(3 * k, 3 * k + 3) if tip_free else np.zeros(0, int)].astype(int)
        force = EI / S**2
        self.scales = np.r_[np.full(k, S), np.full(2 * k, force), [force, force, EI / S] if tip_free else []]
        self.sig = obs.sigmas()
        self.y = obs.vector()
        #: The noise level the residual is divided by besides σ (σ̂ of a fit without σ), and the Gaussian
        #: prior (mean, std) over θ of a MAP fit (None: maximum likelihood).
        self.noise, self.prior = 1.0, None

    def prior_rows(self, theta):
        """The prior's whitened residual (μ − θ)/τ and its Jacobian (empty without a prior)."""
        if self.prior is None:
            return np.zeros(0), np.zeros((0, self.size))
        mean, std = self.prior
        return (mean - theta) / std, np.diag(1.0 / std)

    @property
    def size(self) -> int:
        return self.free.size

    def params(self, theta) -> np.ndarray:
        p = self.fixed.copy()
        p[self.free] = theta
        return p

    def clip(self, theta) -> np.ndarray:
        """θ with the arcs sorted and kept GAP·S apart and from the ends (a projection onto the feasible set)."""
        theta = np.asarray(theta, float).copy()
        k, S = self.k, self.const[0]
        if k:
            order = np.argsort(theta[:k])
            forces = theta[k:3 * k].reshape(k, 2)[order]
            s = theta[:k][order]
            gap = GAP * S
            for j in range(k):
                lo = gap * (j + 1)
                hi = S - gap * (k - j)
                s[j] = min(max(s[j], lo, s[j - 1] + gap if j else lo), hi)
            theta[:k], theta[k:3 * k] = s, forces.ravel()
        return theta

    def constants(self, p) -> np.ndarray:
        """The member's constants c of :class:`.contact_model.ContactModel` at parameters p."""
        if self._member is None:
            return self.const
        return member_constants(self._member, self.model, p, self.const)

    def solve(self, theta, state: State | None = None) -> State:
        p = self.params(theta)
        c = self.constants(p)
        z, ok = self.model.solve(p, c, None if state is None else state.z)
        if not ok and state is not None:  # a warm start too far away: from the unloaded member
            z, ok = self.model.solve(p, c, None)
        return State(np.asarray(theta, float), p, z, ok)

    # -- residual -----------------------------------------------------------------------------------
    def linearise(self, state: State, feet=None, derivatives: bool = True):
        """(r, J, feet): whitened residual, its Jacobian over θ (None without ``derivatives``), point feet."""
        obs, model = self.obs, self.model
        mp, mc = len(obs.points), len(obs.curvatures)
        known = obs.point_s is not None
        rs, Js, sg = [], [], []
        if mp and known:
            out, d = model.observe(state.z, state.p, self.constants(state.p), obs.point_s, derivatives)
            rs.append(self.y[:2 * mp] - np.r_[out[0], out[1]])
            sg.append(self.sig[:2 * mp])
            if derivatives:
                Js.append(np.vstack([d[0][:, self.free], d[1][:, self.free]]))
        elif mp:
            feet = self.project(state, feet)
            r_p, J_p, per = self._normal_rows(state, feet, derivatives)
            rs.append(r_p)
            sg.append(np.repeat(self.sig[:mp], per))
            if derivatives:
                Js.append(J_p)
        if mc:
            out, d = model.observe(state.z, state.p, self.constants(state.p), obs.curvature_s, derivatives)
            rs.append(self.y[2 * mp:] - out[3])
            sg.append(self.sig[2 * mp:])
            if derivatives:
                Js.append(d[3][:, self.free])
        sig = np.concatenate(sg) * self.noise
        J = np.vstack(Js) / sig[:, None] if derivatives else None
        return np.concatenate(rs) / sig, J, feet

    def _normal_rows(self, state: State, feet, derivatives: bool):
        out, d = self.model.observe(state.z, state.p, self.constants(state.p), feet, derivatives)
        S = self.const[0]
        rows_r, rows_J, per = [], [], []
        for i, (pt, si) in enumerate(zip(self.obs.points, feet)):
            res = pt - out[:2, i]
            Ji = d[:2, i][:, self.free] if derivatives else None
            if 0.0 < si < S:
                n = np.array([-np.sin(out[2, i]), np.cos(out[2, i])])
                rows_r.append([n @ res])
                if derivatives:
                    rows_J.append(n @ Ji)
                per.append(1)
            else:
                rows_r.append(res)
                if derivatives:
                    rows_J.extend(Ji)
                per.append(2)
        return np.concatenate(rows_r), (np.vstack(rows_J) if derivatives else None), np.array(per)

    def project(self, state: State, feet=None, iterations: int = 30) -> np.ndarray:
        """Arcs of the feet of the normals from the points to the current curve (nearest foot)."""
        S, pts, model, const = self.const[0], self.obs.points, self.model, self.constants(state.p)
        if feet is None:
            grid = np.linspace(0.0, S, 401)
            g = model.observe(state.z, state.p, const, grid, False)[0]
            dist = (g[0][None, :] - pts[:, :1]) ** 2 + (g[1][None, :] - pts[:, 1:]) ** 2
            feet = grid[np.argmin(dist, axis=1)]
        s = np.asarray(feet, float).copy()
        for _ in range(iterations):
            o = model.observe(state.z, state.p, const, s, False)[0]
            dx, dy = o[0] - pts[:, 0], o[1] - pts[:, 1]
            c, sn = np.cos(o[2]), np.sin(o[2])
            f = dx * c + dy * sn
            fp = 1.0 + o[3] * (-dx * sn + dy * c)
            step = f / np.where(fp > 0.1, fp, 1.0)
            s = np.clip(s - step, 0.0, S)
            if np.max(np.abs(step)) <= 1e-13 * S:
                break
        return s
