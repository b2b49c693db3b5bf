"""The PRB estimator's chain in NumPy: markers placed on the links, the fit's residual and derivatives, the wrench.

Everything the estimator of :mod:`.prb` evaluates per estimate, O(m·n) for m markers on an n-joint
chain, with no CasADi call (the CasADi form, for the exported C function, is :mod:`.prb_symbolic`).

**Placing a marker.** The joints sit at the model's arc positions σ_0 (the base joint) … σ_n (the
tip) (:func:`prbcas.planar.fit.joints.model_joint_arc_lengths`: recorded by the fit, or the
cumulative link lengths from the base). A marker at arc length s in (σ_{i−1}, σ_i] belongs to link i,
at the fraction f = (s − σ_{i−1})/(σ_i − σ_{i−1}) of it. Its point on the chain is

    p̂(s; φ, c) = P_i + f c_i t(θ̂_i) + R(θ̂_i) e,   P_i = (l0, 0) + Σ_{j<i} c_j t(θ̂_j),

with θ̂_i = φ_1 + … + φ_i (Eq. 5), t(θ) = (cos θ, sin θ), R the rotation, c_i the chord of link i (a
nuisance parameter of the fit, as in Algorithm 2, whose joints lie *on* the curve: Eq. 10) and e the
marker's offset from the chord in the link's frame. The offset is the model's own representation
error at the unloaded shape: the unloaded member's point at s minus the unloaded chain's point at
the fraction f of its chord (chords c⁰), so that the unloaded chain (φ0, c⁰) reproduces the unloaded
member's markers exactly, and the chain fit compares the displacement of the member from its
unloaded shape with the chain's. At a joint (f = 1) the offset is zero: with one marker per joint the
fit is the inverse kinematics of Eq. (10).

The unloaded member is either given (the member's unloaded shape at the joints and the markers,
:func:`reference_of_points`) or the model's own picture of it (:func:`reference_of_model`): circular
arcs between the joints, tangent-continuous, leaving the clamp along x, each with the chord direction
θ⁰_i = Σ_{j<=i} φ0_j of the model. That picture is exact for a member of constant curvature per link
(the CTR tube) and for a straight one.
"""

from __future__ import annotations

import numpy as np

from ..planar.fit.joints import model_joint_arc_lengths


def joint_arcs(model) -> np.ndarray:
    """Arc positions σ_0..σ_n (mm) of the base joint, the joints and the tip of ``model``."""
    return model_joint_arc_lengths(model, model.total_length)


def marker_links(model, point_s: np.ndarray):
    """(link index i (0-based), fraction f, on_base) per marker: a marker at a joint ends the link before it."""
    sig = joint_arcs(model)
    n = model.dof
    tol = 1e-9 * model.total_length
    on_base = point_s <= sig[0] + tol
    i = np.clip(np.searchsorted(sig, point_s - tol, side="left") - 1, 0, n - 1)
    span = sig[i + 1] - sig[i]
    frac = np.where(on_base, 0.0, np.clip((point_s - sig[i]) / span, 0.0, 1.0))
    frac[np.abs(point_s - sig[i + 1]) <= tol] = 1.0
    return i, frac, on_base


def _arc_point(a, alpha, f):
    """Point at the arc fraction f of a circular arc (length a, turning α) in its chord's frame (x along it)."""
    u = f * a
    half = 0.5 * (alpha / a) * u  # κu/2
    sinc = np.sinc(half / np.pi)
    return np.stack([u * sinc * np.cos(half - 0.5 * alpha), -u * sinc * np.sin(0.5 * alpha - half)], axis=-1)


def reference_of_model(model, point_s: np.ndarray):
    """Unloaded chords c⁰ (n) and marker offsets e (m×2, link frames) of the model's own unloaded member.

    Link i is a circular arc of length σ_i − σ_{i−1} turning by α_i, with α_1 = 2θ⁰_1 (the clamp's
    tangent is along x) and α_{i+1} = 2φ0_{i+1} − α_i (the tangent is continuous and each chord is the
    mean of its end tangents, as on a circular arc).
    """
    sig = joint_arcs(model)
    a = np.diff(sig)
    alpha = np.empty(model.dof)
    prev = 0.0
    for i, p in enumerate(model.phi0):
        alpha[i] = 2.0 * p - prev
        prev = alpha[i]
    chords = a * np.sinc(0.5 * alpha / np.pi)
    i, f, on_base = marker_links(model, point_s)
    e = _arc_point(a[i], alpha[i], f) - np.column_stack([f * chords[i], np.zeros(f.size)])
    e[on_base] = 0.0
    return chords, e


def reference_of_points(model, point_s: np.ndarray, joints_xy: np.ndarray, markers_xy: np.ndarray):
    """c⁰ and e from the unloaded member's points at the joint arcs σ (n+1, 2) and at the markers (m, 2).

    The chords c⁰_i are the member's; the offsets e are the member's markers relative to the unloaded
    chain (θ⁰ = cumsum φ0, chords c⁰) in the link frames, so that (φ0, c⁰) reproduces them exactly
    whether or not the chain's joints lie on the member.
    """
    chords = np.linalg.norm(np.diff(joints_xy, axis=0), axis=1)
    theta0 = np.cumsum(model.phi0)
    t0 = np.column_stack([np.cos(theta0), np.sin(theta0)])
    P0 = np.vstack([[model.base_length, 0.0], model.base_length * np.array([1.0, 0.0])
                    + np.cumsum(chords[:, None] * t0, axis=0)])
    i, f, on_base = marker_links(model, point_s)
    d = markers_xy - P0[i] - (f * chords[i])[:, None] * t0[i]
    c, s = t0[i, 0], t0[i, 1]
    e = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])  # R(−θ⁰_i) d
    e[on_base] = 0.0
    return chords, e


class MarkerChain:
    """The chain fit of one model and marker layout: residual, Jacobian and exact Hessian in q = [φ, c].

    Parameters
    ----------
    model : PRBModel
    point_s : ndarray (m,)
        Marker arc lengths (mm).
    sigma : ndarray (2m,)
        Weights [σ_x (m), σ_y (m)] of the residual r = (y − p̂)/σ.
    chords, offsets : ndarray (n,), (m, 2)
        The unloaded chords c⁰ and the marker offsets e (:func:`reference_of_model`).
    """

    def __init__(self, model, point_s, sigma, chords, offsets):
        n, m = model.dof, point_s.size
        self.n, self.m, self.sigma = n, m, sigma
        self.q0 = np.concatenate([model.phi0, chords])
        i, f, on_base = marker_links(model, point_s)
        self.link, self.frac, self.on_base, self.offsets = i, f, on_base, offsets
        j = np.arange(n)[None, :]
        live = ~on_base[:, None]
        self.before = (j < i[:, None]) & live  # links fully before each marker's
        self.own = (j == i[:, None]) & live  # each marker's own link
        self.dA_dc = self.before + self.own * f[:, None]  # ∂(coefficient of t(θ_j))/∂c_j
        self.base_x = np.where(on_base, point_s, model.base_length)

    def _coefficients(self, c):
        """(A, B) with p̂_k = base_k + Σ_j A_kj t(θ_j) + B_kj n(θ_j), n(θ) = (−sin θ, cos θ)."""
        own_a = self.frac * c[self.link] + self.offsets[:, 0]
        A = self.before * c[None, :] + self.own * own_a[:, None]
        B = self.own * self.offsets[:, 1][:, None]
        return A, B

    def predict(self, q):
        """p̂ as [x (m), y (m)] and the (A, B, cos θ, sin θ) it was made of."""
        n = self.n
        theta = np.cumsum(q[:n])
        C, S = np.cos(theta), np.sin(theta)
        A, B = self._coefficients(q[n:])
        x = self.base_x + A @ C - B @ S
        y = A @ S + B @ C
        return np.concatenate([x, y]), (A, B, C, S)

    def residual(self, q, y):
        """r = (y − p̂(q))/σ (2m)."""
        return (y - self.predict(q)[0]) / self.sigma

    def linearise(self, q, y):
        """(r, ∂r/∂q (2m × 2n), parts) at q."""
        pred, parts = self.predict(q)
        A, B, C, S = parts
        dx_dth = -A * S - B * C
        dy_dth = A * C - B * S
        rev = np.s_[:, ::-1]
        dx_dphi = np.cumsum(dx_dth[rev], axis=1)[rev]  # ∂/∂φ_a = Σ_{j>=a} ∂/∂θ_j
        dy_dphi = np.cumsum(dy_dth[rev], axis=1)[rev]
        dx_dc, dy_dc = self.dA_dc * C, self.dA_dc * S
        D = np.vstack([np.hstack([dx_dphi, dx_dc]), np.hstack([dy_dphi, dy_dc])])
        return (y - pred) / self.sigma, -D / self.sigma[:, None], parts

    def normal(self, q, y):
        """Gauss-Newton normal equations (AᵀA, Aᵀr)."""
        r, A, _ = self.linearise(q, y)
        return A.T @ A, A.T @ r

    def fit(self, y, max_iter: int, tol: float):
        """Gauss-Newton from q0: (q, iterations, converged), converged when max |Δφ| <= ``tol``."""
        q = self.q0.copy()
        for it in range(1, max_iter + 1):
            M, g = self.normal(q, y)
            try:
                step = -np.linalg.solve(M, g) if np.isfinite(M).all() else np.full(q.size, np.nan)
            except np.linalg.LinAlgError:
                step = np.full(q.size, np.nan)
            if not np.isfinite(step).all():
                return q, it, False
            q = q + step
            if np.max(np.abs(step[:self.n])) <= tol:
                return q, it, True
        return q, max_iter, False

    def sensitivity(self, q, y):
        """dφ̂/dy (n × 2m) through the optimality condition: −(∂²Φ/∂q²)⁻¹ ∂²Φ/∂q∂y, Φ = ½|r|², exact Hessian."""
        n, m = self.n, self.m
        r, Aj, (A, B, C, S) = self.linearise(q, y)
        rho = r / self.sigma
        rx, ry = rho[:m, None], rho[m:, None]
        # Σ_k ρ_k ∂²p̂_k: diagonal in θ (each term depends on one θ_j), and θ_j with c_j
        s_th = (rx * (-A * C + B * S) + ry * (-A * S - B * C)).sum(axis=0)
        t_thc = (rx * (-self.dA_dc * S) + ry * (self.dA_dc * C)).sum(axis=0)
        idx = np.maximum.outer(np.arange(n), np.arange(n))
        tail = np.cumsum(s_th[::-1])[::-1]
        upper = np.triu(np.ones((n, n)))  # (a, j): j >= a
        H = Aj.T @ Aj
        H[:n, :n] -= tail[idx]
        H[:n, n:] -= upper * t_thc[None, :]
        H[n:, :n] -= (upper * t_thc[None, :]).T
        Hy = Aj.T / self.sigma[None, :]
        return -np.linalg.solve(H, Hy)[:n]


def inverse_kinematics(model, y):
    """[φ; chords] of markers at the link ends (Eq. 10), and dφ/dy (n × 2m): θ̂_i = atan2 of chord i."""
    m = y.size // 2
    xs = np.concatenate([[model.base_length], y[:m]])
    ys = np.concatenate([[0.0], y[m:]])
    dx, dy = np.diff(xs), np.diff(ys)
    theta = np.arctan2(dy, dx)
    d = np.diff(theta)
    phi = np.concatenate([theta[:1], np.arctan2(np.sin(d), np.cos(d))])  # wrapped to (−π, π]
    r2 = dx**2 + dy**2
    dth = np.zeros((m, 2 * m))
    k = np.arange(m)
    dth[k, k], dth[k, m + k] = -dy / r2, dx / r2
    dth[k[1:], k[1:] - 1], dth[k[1:], m + k[1:] - 1] = dy[1:] / r2[1:], -dx[1:] / r2[1:]
    dphi = dth.copy()
    dphi[1:] -= dth[:-1]
    return np.concatenate([phi, np.sqrt(r2)]), dphi


def tip_jacobian(model, phi):
    """J = ∂p̂_tip/∂φ (3×n, Eq. 6) and ∂J/∂φ (3×n×n): J = [−Σ_{j>=i} l_j sin θ_j; Σ_{j>=i} l_j cos θ_j; 1]."""
    theta = np.cumsum(phi)
    lc, ls = model.lengths * np.cos(theta), model.lengths * np.sin(theta)
    Ac, As = np.cumsum(lc[::-1])[::-1], np.cumsum(ls[::-1])[::-1]
    n = phi.size
    J = np.vstack([-As, Ac, np.ones(n)])
    idx = np.maximum.outer(np.arange(n), np.arange(n))
    dJ = np.stack([-Ac[idx], -As[idx], np.zeros((n, n))])
    return J, dJ


def wrench(model, phi, basis=None):
    """(ŵ, ∂ŵ/∂φ, J): the least squares of Jᵀw = K(φ − φ0) (Eq. 7), within the span of ``basis`` (3×r) if given.

    ŵ = B c with c = (BᵀJJᵀB)⁻¹BᵀJ K(φ − φ0) (B = I: ŵ = (JJᵀ)⁻¹JK(φ − φ0)); its derivative by the
    product rule with ∂J/∂φ of :func:`tip_jacobian`.
    """
    J, dJ = tip_jacobian(model, phi)
    tau = model.stiffness * (phi - model.phi0)
    if basis is not None:
        Jb, dJb = basis.T @ J, np.einsum("ab,aik->bik", basis, dJ)
    else:
        Jb, dJb = J, dJ
    N = Jb @ Jb.T
    c = np.linalg.solve(N, Jb @ tau)
    db = np.einsum("aik,i->ak", dJb, tau) + Jb * model.stiffness[None, :]
    dN_c = np.einsum("aik,i->ak", dJb, Jb.T @ c) + Jb @ np.einsum("bik,b->ik", dJb, c)
    dc = np.linalg.solve(N, db - dN_c)
    if basis is not None:
        return basis @ c, basis @ dc, J
    return c, dc, J
