"""The planar elastica with point forces at *variable* arcs: the forward model of the contact estimator.

:func:`prbcas.solve_beam` solves point loads on a mesh with a knot at every load arc
(:mod:`prbcas.planar.collocation_loads`), which is exact but builds a new collocation, with its
CasADi Functions and Newton engine, for every new arc (about 0.4 s): an estimator that moves the arcs
at every iteration cannot afford that. This module writes the same energy with the arcs as symbolic
parameters. The member is cut at the contact arcs 0 < s_1 < … < s_k < S into k + 1 segments
[b_j, b_{j+1}] (b_0 = 0, b_{k+1} = S), each one spectral element: θ is a polynomial of degree N in the
segment's own coordinate v = (s − b_j)/ℓ_j on Chebyshev-Gauss-Lobatto nodes, continuous across
segments, θ(0) = 0 (the clamp). The elastica is analytic within a segment (its curvature kinks only at
a contact), so the error falls geometrically with N. The discrete potential of Eq. (3) with the loads
along the member (docs/loads.md) is

    Π(z; p) = Σ_j ℓ_j Σ_q w_q [½EI(θ′_q − κ0)² − n(σ_q)·(cos θ_q, sin θ_q)] − m θ(S),
    n(σ) = F + Σ_{s_c > σ} f_c + q (S − σ),

with the Gauss-Legendre points σ_q = b_j + ℓ_j t_q of every segment, so that n is smooth within each
segment and Π is a smooth function of the arcs: CasADi differentiates ∇Π with respect to the arcs,
the forces and the tip wrench exactly, and dz/dp = −(∇²Π)⁻¹ ∂∇Π/∂p (implicit-function theorem).

Parameters p = [s_1..s_k, f_1x, f_1y, …, f_kx, f_ky, F_x, F_y, m, q_x, q_y]; a uniform member enters
as the constants c = [S, EI, κ0]. A non-uniform one (``ContactModel(k, uniform=False)``: EI(s), κ0(s)
profiles) enters through its values at the quadrature points σ_q, which move with the arcs: c = [S,
EI_ref, κ_ref, EI(σ⁰_q), EI′(σ⁰_q), κ0(σ⁰_q), κ0′(σ⁰_q), σ⁰_q] (:func:`member_constants`, at the
current arcs), and Π uses the tangents EI(σ_q) ≈ EI(σ⁰_q) + EI′(σ⁰_q)(σ_q − σ⁰_q) (likewise κ0): exact
in value at the evaluation point σ_q = σ⁰_q and in the first derivative with respect to the arcs,
which is all Newton (∇Π, ∇²Π in z) and the sensitivity ∂∇Π/∂p use. The segments stay analytic when
the profiles are smooth; a profile with a kink between contacts loses the spectral accuracy.
The observation of one arc s (:meth:`ContactModel.observe`) is [x(s), y(s), θ(s), θ′(s)], θ′ of the
polynomial (spectrally accurate, unlike a low-degree collocation's derivative).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import numpy.polynomial.legendre as npleg

#: Polynomial degree per segment (the shape agrees with solve_beam to ~1e-13·S at 12 on a member bent by a radian).
DEGREE = 14
#: Newton on ∇Π = 0: relative gradient tolerance and iteration budget per continuation step.
NEWTON_TOL, NEWTON_ITER = 1e-13, 40

_CACHE: dict = {}


def _nodes(N: int) -> np.ndarray:
    return (1.0 - np.cos(np.pi * np.arange(N + 1) / N)) / 2.0


def _basis(nodes, t):
    """Lagrange basis on ``nodes`` at ``t`` (numbers or one SX scalar): a list of len(nodes) values."""
    out = []
    for a in range(nodes.size):
        v = 1.0
        for b in range(nodes.size):
            if b != a:
                v = v * (t - nodes[b]) / (nodes[a] - nodes[b])
        out.append(v)
    return out


def _basis_matrix(nodes, t, derivative=False) -> np.ndarray:
    t = np.asarray(t, float)
    if not derivative:
        return np.array([[float(v) for v in _basis(nodes, ti)] for ti in t])
    w = np.array([1.0 / np.prod([nodes[a] - nodes[b] for b in range(nodes.size) if b != a])
                  for a in range(nodes.size)])
    D = np.zeros((t.size, nodes.size))
    for i, ti in enumerate(t):
        for a in range(nodes.size):
            tot = 0.0
            for c in range(nodes.size):
                if c == a:
                    continue
                prod = 1.0
                for b in range(nodes.size):
                    if b != a and b != c:
                        prod *= ti - nodes[b]
                tot += prod
            D[i, a] = w[a] * tot
    return D


class ContactModel:
    """The segmented elastica of the module notes for k contacts (CasADi Functions built once per k)."""

    def __init__(self, k: int, N: int = DEGREE, uniform: bool = True):
        self.k, self.N, self.uniform = int(k), int(N), bool(uniform)
        self.tq = (npleg.leggauss(self.N + 2)[0] + 1.0) / 2.0
        key = (self.k, self.N) if self.uniform else (self.k, self.N, "profiles")
        if key not in _CACHE:
            _CACHE[key] = self._build()
        self.fn = _CACHE[key]
        self.n = (self.k + 1) * self.N
        self.n_params = 3 * self.k + 5

    # -- symbolic model ---------------------------------------------------------------------------
    def _build(self) -> dict:
        k, N = self.k, self.N
        nodes = _nodes(N)
        gx, gw = npleg.leggauss(N + 2)
        tq, wq = (gx + 1.0) / 2.0, gw / 2.0
        Lq, dLq = _basis_matrix(nodes, tq), _basis_matrix(nodes, tq, derivative=True)
        z = ca.SX.sym("z", (k + 1) * N)
        p = ca.SX.sym("p", 3 * k + 5)
        nq = (k + 1) * (N + 2)
        c = ca.SX.sym("c", 3 if self.uniform else 3 + 5 * nq)  # S, EI, κ0 (module notes)
        S = c[0]
        th = ca.vertcat(0, z)
        arcs = [p[i] for i in range(k)]
        b = [0] + arcs + [S]
        F = [p[3 * k], p[3 * k + 1]]
        m_tip, q = p[3 * k + 2], [p[3 * k + 3], p[3 * k + 4]]
        Pi, x_tip, y_tip = 0, 0, 0
        seg_nodes = []
        for j in range(k + 1):
            tn = th[j * N:j * N + N + 1]
            seg_nodes.append(tn)
            ell = b[j + 1] - b[j]
            thq = ca.mtimes(ca.DM(Lq), tn)
            dthq = ca.mtimes(ca.DM(dLq), tn) / ell
            sig = b[j] + ell * ca.DM(tq)
            EI, kap = self._profiles(c, j, sig)
            nx = F[0] + sum(p[k + 2 * cc] for cc in range(j, k)) + q[0] * (S - sig)
            ny = F[1] + sum(p[k + 2 * cc + 1] for cc in range(j, k)) + q[1] * (S - sig)
            Pi += ell * ca.dot(ca.DM(wq), 0.5 * EI * (dthq - kap) ** 2 - nx * ca.cos(thq) - ny * ca.sin(thq))
            x_tip += ell * ca.dot(ca.DM(wq), ca.cos(thq))
            y_tip += ell * ca.dot(ca.DM(wq), ca.sin(thq))
        Pi -= m_tip * th[-1]
        g = ca.gradient(Pi, z)
        H = ca.jacobian(g, z)
        fn = {"newton": ca.Function("contact_newton", [z, p, c], [g, H]),
              "sensitivity": ca.Function("contact_sens", [z, p, c], [H, ca.jacobian(g, p)]),
              "energy": ca.Function("contact_energy", [z, p, c], [Pi]),
              "tip": ca.Function("contact_tip", [z, p, c], [ca.vertcat(x_tip, y_tip, th[-1])])}
        # one observation at arc s in segment j (one-hot `sel`): [x, y, θ, θ′] and its partials
        s = ca.SX.sym("s")
        sel = ca.SX.sym("sel", k + 1)
        gxp, gwp = npleg.leggauss(N + 2)
        tp, wp = (gxp + 1.0) / 2.0, gwp / 2.0
        out = ca.SX.zeros(4, 1)
        x0, y0 = 0, 0
        for j in range(k + 1):
            ell = b[j + 1] - b[j]
            tn = seg_nodes[j]
            v = (s - b[j]) / ell
            px = py = 0
            for i in range(tp.size):
                ang = ca.dot(ca.vertcat(*_basis(nodes, v * tp[i])), tn)
                px += wp[i] * ca.cos(ang)
                py += wp[i] * ca.sin(ang)
            theta_s = ca.dot(ca.vertcat(*_basis(nodes, v)), tn)
            vv = ca.SX.sym("vv")
            dbasis = ca.Function("db", [vv], [ca.jacobian(ca.vertcat(*_basis(nodes, vv)), vv)])
            kappa_s = ca.dot(dbasis(v), tn) / ell
            cand = ca.vertcat(x0 + ell * v * px, y0 + ell * v * py, theta_s, kappa_s)
            out += sel[j] * cand
            thq = ca.mtimes(ca.DM(Lq), tn)
            x0 = x0 + ell * ca.dot(ca.DM(wq), ca.cos(thq))
            y0 = y0 + ell * ca.dot(ca.DM(wq), ca.sin(thq))
        fn["observe"] = ca.Function("contact_observe", [z, p, c, s, sel],
                                    [out, ca.jacobian(out, z), ca.jacobian(out, p)])
        fn["values"] = ca.Function("contact_values", [z, p, c, s, sel], [out])
        fn["maps"] = {}
        return fn

    def _profiles(self, c, j: int, sig):
        """EI and κ0 at the quadrature points ``sig`` of segment j (the tangents of the module notes)."""
        if self.uniform:
            return c[1], c[2]
        nq, w = (self.k + 1) * (self.N + 2), self.N + 2
        part = [c[3 + a * nq + j * w:3 + a * nq + (j + 1) * w] for a in range(5)]
        d = sig - part[4]
        return part[0] + part[1] * d, part[2] + part[3] * d

    def quadrature_arcs(self, p, S) -> np.ndarray:
        """The quadrature points σ_q of every segment at the arcs of p ((k + 1)(N + 2),)."""
        b = np.concatenate([[0.0], np.asarray(p[:self.k], float), [S]])
        return np.concatenate([b[j] + (b[j + 1] - b[j]) * self.tq for j in range(self.k + 1)])

    def _mapped(self, name: str, m: int):
        """The Function ``name`` mapped over m arcs (built once per m)."""
        maps = self.fn["maps"]
        f = maps.get((name, m))
        if f is None:
            if len(maps) > 64:
                maps.clear()
            f = maps[(name, m)] = self.fn[name].map(m)
        return f

    # -- numerics ---------------------------------------------------------------------------------
    def node_arcs(self, p, S) -> np.ndarray:
        """The arcs of the unknowns z (every node but the clamp)."""
        b = np.concatenate([[0.0], np.asarray(p[:self.k], float), [S]])
        nodes = _nodes(self.N)
        return np.concatenate([b[j] + (b[j + 1] - b[j]) * nodes[1:] for j in range(self.k + 1)])

    def solve(self, p, const, z0=None, max_steps: int = 64):
        """(z, ok): the equilibrium ∇Π(z; p) = 0 by Newton from ``z0`` (default unloaded), with load
        continuation from z0's loads halving the step when Newton fails; ok also requires ∇²Π > 0 (stable)."""
        p = np.asarray(p, float)
        const = np.asarray(const, float)
        z = const[2] * self.node_arcs(p, const[0]) if z0 is None else np.asarray(z0, float).copy()
        if z0 is None:
            p_from = p.copy()
            p_from[self.k:] = 0.0
        else:
            p_from = p
        scale = const[1] / const[0]  # EI/S: the gradient's natural size
        t, dt, steps = 0.0, 1.0, 0
        while t < 1.0 and steps < max_steps:
            steps += 1
            t_new = min(1.0, t + dt)
            p_t = p_from + t_new * (p - p_from)
            z_t, ok = self._newton(z, p_t, const, scale)
            if ok:
                z, t, dt = z_t, t_new, min(1.0, 2 * dt)
            else:
                dt *= 0.5
                if dt < 1e-4:
                    return z, False
        if t < 1.0:
            return z, False
        _, H = self.fn["newton"](z, p, const)
        try:
            np.linalg.cholesky(np.asarray(H))
        except np.linalg.LinAlgError:
            return z, False
        return z, True

    def _newton(self, z, p, const, scale):
        z = z.copy()
        for _ in range(NEWTON_ITER):
            g, H = (np.asarray(v) for v in self.fn["newton"](z, p, const))
            g = g.ravel()
            if not np.isfinite(g).all():
                return z, False
            if np.max(np.abs(g)) <= NEWTON_TOL * scale * (1 + np.max(np.abs(z))):
                return z, True
            try:
                step = np.linalg.solve(H, g)
            except np.linalg.LinAlgError:
                return z, False
            if np.max(np.abs(step)) > 1.0:  # more than a radian: leave it to continuation
                return z, False
            z = z - step
        g = np.asarray(self.fn["newton"](z, p, const)[0]).ravel()
        return z, bool(np.max(np.abs(g)) <= 1e3 * NEWTON_TOL * scale * (1 + np.max(np.abs(z))))

    def segment_of(self, p, s) -> np.ndarray:
        """One-hot (k + 1, m) of the segment holding each arc of ``s``."""
        s = np.atleast_1d(np.asarray(s, float))
        j = np.searchsorted(np.asarray(p[:self.k], float), s, side="left")
        sel = np.zeros((self.k + 1, s.size))
        sel[j, np.arange(s.size)] = 1.0
        return sel

    def observe(self, z, p, const, s, derivatives=True):
        """[x, y, θ, θ′] at arcs s (4, m) and, with ``derivatives``, the total derivative d/dp (4, m, n_params)
        along the equilibrium: ∂/∂z · dz/dp + ∂/∂p with dz/dp = −(∇²Π)⁻¹ ∂∇Π/∂p."""
        s = np.atleast_1d(np.asarray(s, float))
        m = s.size
        sel = self.segment_of(p, s)
        if not derivatives:
            return np.asarray(self._mapped("values", m)(z, p, const, s[None, :], sel)), None
        out, Jz, Jp = (np.asarray(v) for v in self._mapped("observe", m)(z, p, const, s[None, :], sel))
        H, Gp = (np.asarray(v) for v in self.fn["sensitivity"](z, p, const))
        dz = -np.linalg.solve(H, Gp)  # n × n_params
        Jz = Jz.reshape(4, m, self.n)
        Jp = Jp.reshape(4, m, self.n_params)
        return out, np.einsum("omn,np->omp", Jz, dz) + Jp


def member_constants(beam, model: ContactModel, p, ref) -> np.ndarray:
    """c of a non-uniform member (module notes) at the arcs of p: ``ref`` = [S, EI_ref, κ_ref], then the
    profiles and their slopes (central differences, step 1e-6·S, one-sided at the ends) at σ⁰_q."""
    S = float(ref[0])
    sq = model.quadrature_arcs(p, S)
    h = 1e-6 * S
    lo, hi = np.clip(sq - h, 0.0, S), np.clip(sq + h, 0.0, S)
    parts = []
    for prof in (beam.EI, beam.curvature):
        parts += [prof(sq), (prof(hi) - prof(lo)) / (hi - lo)]
    return np.concatenate([np.asarray(ref, float), *parts, sq])
