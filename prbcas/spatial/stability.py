"""Stability of a spatial rod equilibrium: the second variation on a Hencky chain at the rod's shape.

The collocation of :mod:`prbcas.spatial.collocation` transcribes the equilibrium equations, not an
energy, so its Jacobian says nothing about stability. The test here is the second variation of the
rod's energy Π = ∫ ½ (u − u0)ᵀK(u − u0) ds − F·p(S), discretised as a Hencky chain of
:data:`STABILITY_LINKS` equal rigid links placed on the rod's own shape:

* links are the chords p(s_{i−1}) → p(s_i), s_i = i·S/n, with the material frame at the link's
  midpoint turned onto the chord (the construction of :func:`prbcas.spatial.fit.segment_frames`), and
  joint coordinates φ_i = log(F_{i−1}ᵀF_i) (:func:`prbcas.spatial.fit.joint_coordinates`);
* joint i (at s_{i−1}) has per axis a the stiffness k_ia = 1 / ∫ ds / K_a(s) over the span between
  the midpoints of the links it joins; the base joint's span runs from s = 0 to the first midpoint,
  so k = 2EI/h for a uniform rod (:func:`joint_stiffness`); φ0 is the unloaded rod's configuration.

The chain's tangent stiffness in the rotation-vector coordinates, A = K − ∂(Jᵀw)/∂φ, is assembled
in closed form (:meth:`ChainTangent.tangent`): with Ω_j = F_{j−1} J_l(φ_j) (joint j's axes in the
base frame, J_l the left Jacobian of SO(3)), o_j the position of joint j, r_j = p̂ − o_j and
m_j = r_j × F + M (the tip wrench's moment about joint j), τ_j = Ω_jᵀ m_j and

    ∂τ_j/∂φ_k = Ω_jᵀ F̂ r̂_max(j,k) Ω_k + [k < j] Ω_jᵀ m̂_j Ω_k + [k = j] ∂(J_l(φ_j)ᵀμ_j)/∂φ_j,

μ_j = F_{j−1}ᵀm_j. It equals CasADi's ``residual_jacobian`` of
:func:`prbcas.spatial.chain.spatial_chain_functions` (tests/test_spatial_stability.py) at a
fraction of the cost.

* **Pure force** (M = 0): the load is conservative, A is the Hessian of the chain's potential
  V(φ) = ½ Σ (φ − φ0)ᵀK(φ − φ0) − F·p̂(φ), and the state is stable when A is positive definite
  (a Cholesky factorisation), as the planar solver tests ∇²Π_h.
* **With a moment**: a dead moment in 3D has no potential and A is not symmetric. The test is then
  the *quasi-static* one, in the chain's rotation-vector coordinates: stable when every eigenvalue
  of A has a positive real part (the flow φ̇ = −r(φ) is asymptotically stable). It is a statement
  about those coordinates, not a dynamic stability (flutter) analysis. A positive definite
  symmetric part of A implies it and is tried first.

A load too small to destabilise any configuration of the chain is accepted without factorising
anything (:meth:`RodStability.surely_stable`); the others cost one assembly of A and a Cholesky
factorisation, an eigenvalue decomposition only where that fails.

The chain at the rod's shape is close to, but not exactly at, its own equilibrium (its residual is
the discretisation error, O(1/n²)). Where it tests unstable there, up to two Newton steps on the
chain's own equations move φ onto the chain equilibrium next to the rod's shape and it is tested
again: a symmetry of the problem (an isotropic straight rod under an axial force buckles in any
plane, so the buckled state has a neutral direction) then shows as an eigenvalue at round-off,
which the tolerance :data:`NEUTRAL_TOL` counts as stable. A shape whose joints turn by more than
:data:`MAX_JOINT_ROTATION` is tested on a chain of twice the links (up to
:data:`MAX_STABILITY_LINKS`).

Accuracy of the decision, n = 32 (O(1/n²)): the chain's critical load of a straight cantilever lies
2.0e-4 below the continuum's π²EI/(4S²) (8.0e-4 at n = 16, 5.0e-5 at n = 64); that of the
lateral-torsional buckling of a strip (EI1/EI2 = 1/100) 5e-4 above its limit for n → ∞ (1.0150 times
4.013 √(EI1·GJ)/L²). Within about 0.1 % of a critical load the decision may be off
(docs/robustness.md); n = 32 keeps that band small at a cost that the shortcut above makes rare.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import legendre as npleg

from .collocation import RodCollocation
from .rotations import quat_to_matrix

#: Links of the Hencky chain of the stability test (module notes: decision band ~2e-4 of a critical load).
STABILITY_LINKS = 32
#: A shape whose joint rotations exceed this (rad) is tested on a chain of twice the links, up to
#: MAX_STABILITY_LINKS (the chain's error grows with the rotation per link).
MAX_JOINT_ROTATION = 0.5
MAX_STABILITY_LINKS = 128
#: An eigenvalue above −NEUTRAL_TOL·max(k) counts as non-negative (round-off of a neutral direction).
NEUTRAL_TOL = 1e-9
#: Bound of ‖∂(J_l(φ)ᵀμ)/∂φ‖₂/|μ| for |φ| <= π (b + |b′/t|t² + 4ct + 2|c′/t|t³ of
#: :func:`left_jacobian_terms`, largest at t = π); sampling gives 0.5.
_D_BOUND = 2.52
#: Gauss points per span of the compliance quadrature of :func:`joint_stiffness`.
_QUADRATURE = 8


def joint_stiffness(rod, lengths) -> np.ndarray:
    """Joint stiffness (n, 3) of a chain of links ``lengths`` on ``rod`` by the compliance rule.

    k_ia = 1 / ∫ ds / K_a(s) over the span between the midpoints of links i − 1 and i; for the base
    joint from s = 0 to the first midpoint. For a uniform rod k_1 = 2EI/l_1 and
    k_i = 2EI/(l_{i−1} + l_i): what Eq. (14) gives on pure moments, where a chord turns by half the
    arc's angle at the base joint.
    """
    l = np.asarray(lengths, dtype=float)
    s = np.concatenate([[0.0], np.cumsum(l)])
    mid = 0.5 * (s[:-1] + s[1:])
    a, b = np.concatenate([[0.0], mid[:-1]]), mid
    x, wq = npleg.leggauss(_QUADRATURE)
    pts = a[:, None] + (b - a)[:, None] * (x[None] + 1.0) / 2.0  # (n, Q)
    compliance = np.einsum("q,nqa->na", wq * 0.5, (1.0 / rod.stiffness(pts.ravel())).reshape(pts.shape + (3,)))
    return 1.0 / (compliance * (b - a)[:, None])


def hat(v: np.ndarray) -> np.ndarray:
    """v̂ (..., 3, 3) with v̂ a = v × a, for vectors (..., 3)."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return out


#: Taylor coefficients in t² (columns t⁰, t², …, t⁸) of sin t/t, b, c, b′/t and c′/t of
#: :func:`left_jacobian_terms`, used for t² < 1e-2 (truncation error below 1e-15 there).
_SERIES = np.array([(1.0, -1 / 6, 1 / 120, -1 / 5040, 1 / 362880),
                    (1 / 2, -1 / 24, 1 / 720, -1 / 40320, 1 / 3628800),
                    (1 / 6, -1 / 120, 1 / 5040, -1 / 362880, 1 / 39916800),
                    (-1 / 12, 1 / 180, -1 / 6720, 1 / 453600, -1 / 47900160),
                    (-1 / 60, 1 / 1260, -1 / 60480, 1 / 4989600, -1 / 622702080)])


def left_jacobian_terms(phi: np.ndarray) -> np.ndarray:
    """Rows sin t/t, b, c, b′/t, c′/t (5, n) for rotation vectors φ (n, 3), t = |φ|: the coefficients
    of exp(φ̂) = I + (sin t/t) φ̂ + b φ̂² and of the left Jacobian J_l(φ) = I + b φ̂ + c φ̂²,
    b = (1 − cos t)/t², c = (t − sin t)/t³, with the derivatives of b and c (divided by t)."""
    t2 = np.sum(phi * phi, axis=-1)
    small = t2 < 1e-2
    t = np.sqrt(np.where(small, 1.0, t2))
    sin, cos = np.sin(t), np.cos(t)
    out = np.array([sin / t, (1 - cos) / t**2, (t - sin) / t**3, (t * sin - 2 * (1 - cos)) / t**4,
                    ((1 - cos) * t - 3 * (t - sin)) / t**5])
    if small.any():
        out[:, small] = _SERIES @ (t2[small][None, :] ** np.arange(5)[:, None])
    return out


def _dtau_own(phi, mu, b, c, db, dc):
    """∂(J_l(φ)ᵀμ)/∂φ at fixed μ, per joint (n, 3, 3) (module notes): from J_lᵀμ = μ + b μ̂φ +
    c(φ(φ·μ) − t²μ), it is b μ̂ + c (φ·μ) I + c φμᵀ + g φᵀ with g = b′/t (μ × φ) − 2cμ + c′/t (φ(φ·μ) − t²μ)."""
    t2 = np.sum(phi * phi, axis=1)[:, None]
    pm = np.sum(phi * mu, axis=1)[:, None]
    g = db[:, None] * np.cross(mu, phi) - 2 * c[:, None] * mu + dc[:, None] * (phi * pm - t2 * mu)
    D = b[:, None, None] * hat(mu) + (c[:, None] * phi)[:, :, None] * mu[:, None, :] + g[:, :, None] * phi[:, None, :]
    D[:, [0, 1, 2], [0, 1, 2]] += c[:, None] * pm
    return D


class ChainTangent:
    """The Hencky chain of one rod (links, stiffness, φ0) and its tangent stiffness in closed form.

    Parameters
    ----------
    lengths : (n,) link lengths; stiffness : (n, 3); phi0 : (n, 3); base : (3, 3) the clamp frame.
    """

    def __init__(self, lengths, stiffness, phi0, base):
        self.l, self.k, self.phi0, self.base = (np.asarray(a, dtype=float) for a in (lengths, stiffness, phi0, base))
        self.n = self.l.size
        blocks = np.kron(np.arange(self.n)[:, None] - np.arange(self.n)[None, :], np.ones((3, 3)))
        self._lower = blocks > 0
        self._kdiag = np.diag(self.k.ravel())

    def tangent(self, phi, w, frames=None):
        """A = K − ∂(Jᵀw)/∂φ (3n × 3n), the residual r = K(φ − φ0) − Jᵀw (3n), the tip Jacobian
        blocks −r̂_jΩ_j and Ω_j (n, 3, 3 each), at joint coordinates ``phi`` (n, 3) and wrench ``w``.

        ``frames`` (n + 1, 3, 3), the clamp's and the links' F_j, may be given if known (they are
        F_j = F_{j−1} exp(φ̂_j))."""
        n, phi = self.n, np.asarray(phi, dtype=float).reshape(self.n, 3)
        force, moment = np.asarray(w[:3], dtype=float), np.asarray(w[3:6], dtype=float)
        sinc, b, c, db, dc = left_jacobian_terms(phi)
        P = hat(phi)
        P2 = P @ P
        if frames is None:
            E = np.eye(3) + sinc[:, None, None] * P + b[:, None, None] * P2  # exp(φ̂_j), Rodrigues
            F = np.empty((n + 1, 3, 3))
            F[0] = self.base
            for i in range(n):
                F[i + 1] = F[i] @ E[i]
        else:
            F = frames
        o = np.concatenate([np.zeros((1, 3)), np.cumsum(self.l[:, None] * F[1:, :, 2], axis=0)])
        r = o[-1] - o[:-1]  # tip relative to joint j
        Jl = np.eye(3) + b[:, None, None] * P + c[:, None, None] * P2
        Om = F[:-1] @ Jl  # joint axes in the base frame
        Fh = hat(force)
        m = r @ Fh + moment  # r_j × F + M
        OmT = np.swapaxes(Om, 1, 2)
        tau = np.einsum("nab,nb->na", OmT, m)
        X = r[:, :, None] * force[None, None, :] - (r @ force)[:, None, None] * np.eye(3)  # F̂ r̂_j
        rows = lambda a: a.reshape(3 * n, 3)  # noqa: E731  (n, 3, 3) stacked: block j in rows 3j..3j+2
        cols = lambda a: a.transpose(1, 0, 2).reshape(3, 3 * n)  # noqa: E731  block k in columns 3k..
        low = rows(OmT @ (X + hat(m))) @ cols(Om)  # block (j, k): Ω_jᵀ(X_j + m̂_j)Ω_k, used for k < j
        up = rows(OmT) @ cols(X @ Om)  # Ω_jᵀ X_k Ω_k, used for k > j
        B = np.where(self._lower, low, up)
        own = OmT @ X @ Om + _dtau_own(phi, np.einsum("nba,nb->na", F[:-1], m), b, c, db, dc)
        B.reshape(n, 3, n, 3)[np.arange(n), :, np.arange(n), :] = own
        A = self._kdiag - B
        res = (self.k * (phi - self.phi0) - tau).ravel()
        return A, res, -hat(r) @ Om, Om


def load_term_bounds(lengths) -> tuple[float, float]:
    """‖a‖₂ and ‖b‖₂ with ‖∂(Jᵀw)/∂φ‖₂ <= |F|‖a‖₂ + |M|‖b‖₂ for every configuration of the chain.

    By the block formula of the module notes, with ‖Ω_j‖ <= 1, |r_j| <= ρ_j (the chain's length from
    joint j to the tip) and |m_j| <= |M| + |F|ρ_j, the block norms are at most |F|a_jk + |M|b_jk:
    a_jk = 2ρ_j (k < j), ρ_k (k > j), (1 + C)ρ_j (k = j); b_jk = 1 (k < j), 0 (k > j), C (k = j),
    with C = :data:`_D_BOUND`; a matrix's 2-norm is at most that of its block norms.
    """
    l = np.asarray(lengths, dtype=float)
    rho = np.cumsum(l[::-1])[::-1]
    j, k = np.meshgrid(np.arange(l.size), np.arange(l.size), indexing="ij")
    a = np.where(k < j, 2 * rho[j], np.where(k > j, rho[k], (1 + _D_BOUND) * rho[j]))
    b = np.where(k < j, 1.0, np.where(k > j, 0.0, _D_BOUND))
    return float(np.linalg.norm(a, 2)), float(np.linalg.norm(b, 2))


def quat_product(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton products p ⊗ q of quaternion rows (n, 4), scalar first (R(p ⊗ q) = R(p) R(q))."""
    pw, pv, qw, qv = p[:, :1], p[:, 1:], q[:, :1], q[:, 1:]
    return np.hstack([pw * qw - np.sum(pv * qv, axis=1, keepdims=True), pw * qv + qw * pv + np.cross(pv, qv)])


def state_operator(col: RodCollocation, s: np.ndarray) -> np.ndarray:
    """The matrix P (len(s), 1 + m) with states(s) = P [x(0); x_1; …; x_m] for the m state columns of
    a solution: :meth:`RodCollocation.evaluate` is linear in them, so P is read off its values for
    unit columns (x(0) the clamp's fixed state)."""
    m = col.n_unknowns // 7
    Z = np.zeros((m + 1, col.n_unknowns))
    Z[np.arange(1, m + 1), 7 * np.arange(m)] = 1.0  # row c + 1: state column c has q0 = 1
    q0 = col.evaluate(Z, s)[:, :, 0]
    return np.column_stack([q0[0] / col.x_start[0], (q0[1:] - q0[0]).T])


class Verdict:
    """One stability test: ``stable``; the smallest eigenvalue (real part) relative to max k, where
    factorised; the unstable mode v (3n, None when stable or untestable); the chain's tip Jacobian
    blocks there; and ``note``, why the state could not be tested (else "")."""

    def __init__(self, stable: bool, margin: float = np.nan, mode=None, tip_blocks=None, note: str = ""):
        self.stable, self.margin, self.mode, self.tip_blocks, self.note = stable, margin, mode, tip_blocks, note

    def tip_motion(self):
        """(δp, δθ) of the tip along the unstable mode: J_p v and J_ω v."""
        Jp, Jw = self.tip_blocks
        v = self.mode.reshape(-1, 3)
        return np.einsum("nab,nb->a", Jp, v), np.einsum("nab,nb->a", Jw, v)


class RodStability:
    """The stability test of the module notes for one collocation, built once from its unloaded state.

    Parameters
    ----------
    col : RodCollocation
    z_unloaded : ndarray
        The unloaded solution (its chain configuration is φ0).
    links : int
        Links n of the Hencky chain (default :data:`STABILITY_LINKS`).

    Raises
    ------
    ValueError
        When the chain cannot be placed on the unloaded rod (a link turns by π).
    """

    def __init__(self, col: RodCollocation, z_unloaded, links: int = STABILITY_LINKS):
        self.col, self.links, self._z_unloaded, self._finer = col, links, z_unloaded, None
        S = col.rod.length
        s = np.linspace(0.0, S, links + 1)
        mid = 0.5 * (s[:-1] + s[1:])
        self._points, self._mids = state_operator(col, s), state_operator(col, mid)
        lengths = np.full(links, S / links)
        self.chain = ChainTangent(lengths, joint_stiffness(col.rod, lengths), np.zeros((links, 3)),
                                  quat_to_matrix(col.x_start[:4]))
        self.chain.phi0 = self.configuration(z_unloaded)
        self._scale, self._k_min = float(self.chain.k.max()), float(self.chain.k.min())
        self._force_bound, self._moment_bound = load_term_bounds(lengths)

    def surely_stable(self, w) -> bool:
        """True when the load is too small to destabilise any configuration: ‖∂(Jᵀw)/∂φ‖₂ <=
        |F|·‖a‖₂ + |M|·‖b‖₂ (:func:`load_term_bounds`) below min k makes the symmetric part of A
        positive definite, whatever the shape. Nothing is factorised then."""
        fx, fy, fz, mx, my, mz = (float(v) for v in w)
        return math.hypot(fx, fy, fz) * self._force_bound + math.hypot(mx, my, mz) * self._moment_bound < self._k_min

    def configuration(self, z, frames: bool = False):
        """Joint coordinates φ (n, 3) of the chain placed on the solution ``z`` (module notes), and
        with ``frames`` the clamp's and the links' frames (n + 1, 3, 3).

        The construction of :func:`prbcas.spatial.fit.chain_configuration` (equal to it to
        round-off), in quaternions: the midpoint frame q turned onto the chord c by (1 + d3·c, d3 × c)
        normalised, φ_i the rotation vector of q̄_{i−1} ⊗ q_i.

        Raises
        ------
        ValueError
            Where a chord points against the rod's tangent or a joint turns by π (too few links).
        """
        full = np.vstack([self.col.x_start[None], np.asarray(z, dtype=float).reshape(-1, 7)])
        chord = np.diff(self._points @ full[:, 4:7], axis=0)
        chord /= np.linalg.norm(chord, axis=1, keepdims=True)
        q = self._mids @ full[:, 0:4]
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        w, x, y, zq = q.T
        d3 = np.column_stack([2 * (x * zq + w * y), 2 * (y * zq - w * x), w * w - x * x - y * y + zq * zq])
        cos = np.sum(d3 * chord, axis=1)
        if np.any(cos <= -1 + 1e-12):
            raise ValueError("a link chord points against the rod's tangent")
        turn = np.column_stack([1 + cos, np.cross(d3, chord)])
        links = quat_product(turn / np.linalg.norm(turn, axis=1, keepdims=True), q)
        prev = np.vstack([self.col.x_start[None, :4], links[:-1]])
        rel = quat_product(prev * [1.0, -1.0, -1.0, -1.0], links)
        rel *= np.where(rel[:, :1] < 0, -1.0, 1.0)
        sin = np.linalg.norm(rel[:, 1:], axis=1)
        angle = 2.0 * np.arctan2(sin, rel[:, 0])
        if np.any(angle > np.pi - 1e-9):
            raise ValueError("a joint of the chain turns by 180°")
        factor = np.where(sin > 1e-12, angle / np.where(sin > 1e-12, sin, 1.0), 2.0 / rel[:, 0])
        if frames:
            return rel[:, 1:] * factor[:, None], quat_to_matrix(np.vstack([self.col.x_start[None, :4], links]))
        return rel[:, 1:] * factor[:, None]

    def finer(self) -> RodStability | None:
        """The test on a chain of twice the links (None beyond :data:`MAX_STABILITY_LINKS`)."""
        if self._finer is None and 2 * self.links <= MAX_STABILITY_LINKS:
            self._finer = RodStability(self.col, self._z_unloaded, 2 * self.links)
        return self._finer

    def assess(self, z, w, newton_steps: int = 2) -> Verdict:
        """Whether the solution ``z`` under the wrench ``w`` is stable (module notes).

        A shape with a joint rotation above :data:`MAX_JOINT_ROTATION` (or one the chain cannot
        follow) is tested on a finer chain. The chain is tested where it is placed on the rod; only
        if it is not stable there is it moved onto its own equilibrium by up to ``newton_steps``
        Newton steps and tested again.
        """
        w = np.asarray(w, dtype=float)
        if self.surely_stable(w):
            return Verdict(True)
        try:
            phi, frames = self.configuration(z, frames=True)
        except ValueError as exc:
            phi, frames, why = None, None, str(exc)
        if phi is None or np.linalg.norm(phi, axis=1).max() > MAX_JOINT_ROTATION:
            finer = self.finer()
            if finer is not None:
                return finer.assess(z, w, newton_steps)
            if phi is None:
                return Verdict(False, note=f"the {self.links}-link chain of the test cannot follow the shape ({why})")
        phi = phi.ravel()
        A, r, Jp, Jw = self.chain.tangent(phi, w, frames)
        verdict = self._verdict(A, w[3:6].any(), (Jp, Jw))
        for _ in range(0 if verdict.stable else newton_steps):  # onto the chain's equilibrium next to the shape
            try:
                step = np.linalg.solve(A, r)
            except np.linalg.LinAlgError:
                break
            A2, r2, Jp2, Jw2 = self.chain.tangent(phi - step, w)
            if not np.abs(r2).max() < np.abs(r).max():
                break
            phi, A, r, Jp, Jw = phi - step, A2, r2, Jp2, Jw2
            verdict = self._verdict(A, w[3:6].any(), (Jp, Jw))
        return verdict

    def _verdict(self, A, with_moment: bool, tip_blocks) -> Verdict:
        """Positive definiteness of A (pure force) or positive real parts of its eigenvalues (with a
        moment; implied by a positive definite symmetric part, which is tried first)."""
        tol = NEUTRAL_TOL * self._scale
        sym = 0.5 * (A + A.T)
        try:
            np.linalg.cholesky(sym + tol * np.eye(sym.shape[0]))
            return Verdict(True, tip_blocks=tip_blocks)
        except np.linalg.LinAlgError:
            pass
        if not with_moment:
            lam, vec = np.linalg.eigh(sym)
            return Verdict(False, lam[0] / self._scale, vec[:, 0], tip_blocks)
        lam, vec = np.linalg.eig(A)
        i = int(np.argmin(lam.real))
        if lam[i].real > -tol:
            return Verdict(True, lam[i].real / self._scale, None, tip_blocks)
        v = vec[:, i].real if np.abs(vec[:, i].real).max() > 0 else vec[:, i].imag
        return Verdict(False, lam[i].real / self._scale, v / np.linalg.norm(v), tip_blocks)


def stability_for(col: RodCollocation, z_unloaded, key) -> RodStability | None:
    """The :class:`RodStability` of ``col`` for the unloaded state of options ``key``, cached on ``col``:
    on :data:`STABILITY_LINKS` links, or more where the unloaded rod turns by more than
    :data:`MAX_JOINT_ROTATION` per link; None if no chain up to :data:`MAX_STABILITY_LINKS` follows it."""

    def build():
        links = STABILITY_LINKS
        while links <= MAX_STABILITY_LINKS:
            try:
                test = RodStability(col, z_unloaded, links)
            except ValueError:
                test = None
            if test is not None and (np.linalg.norm(test.chain.phi0, axis=1).max() <= MAX_JOINT_ROTATION
                                     or 2 * links > MAX_STABILITY_LINKS):
                return test
            links *= 2
        return None

    return col.cached(("stability", key), build)
