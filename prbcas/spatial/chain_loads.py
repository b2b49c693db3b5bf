"""The spatial PRB chain under loads along the rod: point wrenches and a distributed force.

As on the planar chain (:mod:`prbcas.planar.chain.member_loads`): the joints sit at arcs σ_0 = 0 < σ_1 <
… < σ_n (``info["joint_arc_lengths"]`` when the model records them, else the cumulative segment lengths);
a load at arc s ∈ (σ_{j−1}, σ_j] acts at the chain point p_{j−1} + t l_j F_j e3 at the same fraction t
of segment j, and a point moment turns with segment j's frame F_j (the tip's with the tip frame, which
turns with F_n). A distributed force is integrated along each segment by Gauss-Legendre
(:data:`~prbcas.planar.chain.member_loads.GAUSS_NODES` nodes per segment; exact for a constant q).

Dead loads have constant *per-segment loads*: G_j = Σ_{loads beyond segment j} f + Σ_{on j} t f (N) and
M_j the moments on segment j, rows ``[G_1..G_n (3n), M_1..M_n (3n)]`` linear in the load. Their virtual
work Σ_j l_j G_j·δ(F_j e3) + M_j·ω_j gives the joint torques τ = Σ_j J_j(s_j)ᵀ w_j + ∫ J(s)ᵀ q ds, built
in CasADi as one reverse-mode gradient as :func:`prbcas.spatial.chain.spatial_chain_functions` does for
the tip (each moment's share by the frozen-frame trick there). :func:`loaded_equilibrium` solves
K(φ − φ0) = τ(φ) by the planar chain's branch rules with these functions (Newton from the guess,
settling continuation from φ0 and from the guess), as :meth:`prbcas.spatial.SpatialPRBModel.equilibrium`
does for tip wrenches, which it returns unchanged when there is no load along the rod.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np
from numpy.polynomial import legendre as npleg

from ..core.along_member import AlongMember
from ..core.checks import real_array
from ..core.member_loads import SPATIAL, LoadLayout
from ..core.options import ChainOptions
from ..planar.chain.equilibrium import Candidate, candidate, check_branch
from ..planar.chain.member_loads import GAUSS_NODES, chain_length, locate_arcs
from ..planar.chain.newton import CHAIN_RAMP, STEP_ITERATIONS, follow_path, settle
from .chain_branches import branch_rules
from .equilibrium import SpatialEquilibrium
from .loads import SpatialLoadSet
from .rotations import BASE_FRAME, exp_so3, skew

__all__ = ["chain_arcs", "load_operator", "load_rows", "load_torques", "loaded_chain_functions",
           "loaded_equilibrium"]


@functools.cache
def loaded_chain_functions(n: int) -> dict:
    """CasADi Functions of the n-joint spatial chain under per-segment loads g = [G (3n), M (3n)].

    ``torque(φ, g, par)``, ``residual(φ, g, par)`` = K(φ − φ0) − τ, ``residual_jacobian(φ, g, par)``,
    ``work(φ, g, par)`` = Σ l_j G_j·F_j e3 (the forces' work; the moments have no potential), and the
    Newton rootfinder ``newton`` is built per options by :func:`_newton`.
    """
    phi, g, par = ca.SX.sym("phi", 3 * n), ca.SX.sym("g", 6 * n), ca.SX.sym("par", 7 * n + 3)
    l, k, phi0 = par[0:n], par[n:4 * n], par[4 * n:7 * n]
    F = ca.DM(BASE_FRAME)
    frames = []
    for i in range(n):
        F = ca.mtimes(F, exp_so3(phi[3 * i:3 * i + 3]))
        frames.append(F)
    frozen = [ca.SX.sym(f"F{i}", 3, 3) for i in range(n)]
    force_work = sum(l[j] * ca.dot(g[3 * j:3 * j + 3], frames[j][:, 2]) for j in range(n))
    moment_work = sum(-0.5 * ca.trace(ca.mtimes(frozen[j].T, ca.mtimes(skew(g[3 * n + 3 * j:3 * n + 3 * j + 3]),
                                                                       frames[j]))) for j in range(n))
    tau = ca.substitute([ca.gradient(force_work + moment_work, phi)], frozen, frames)[0]
    r = k * (phi - phi0) - tau
    args, names = [phi, g, par], ["phi", "g", "par"]
    return {
        "torque": ca.Function("sprb_load_torque", args, [tau], names, ["tau"]),
        "residual": ca.Function("sprb_load_residual", args, [r], names, ["r"]),
        "residual_jacobian": ca.Function("sprb_load_residual_jacobian", args, [ca.jacobian(r, phi)], names, ["A"]),
        "work": ca.Function("sprb_load_work", args, [force_work], names, ["work"]),
    }


@functools.lru_cache(maxsize=32)
def _newton(n: int, options: ChainOptions) -> ca.Function:
    return ca.rootfinder("sprb_load_equilibrium", "newton", loaded_chain_functions(n)["residual"],
                         {"error_on_fail": False, "abstol": options.abstol, "abstolStep": options.abstol_step,
                          "max_iter": options.max_iter})


@functools.lru_cache(maxsize=64)
def _mapped(n: int, name: str, N: int, options: ChainOptions | None = None) -> ca.Function:
    return (_newton(n, options) if name == "newton" else loaded_chain_functions(n)[name]).map(N)


def chain_arcs(model) -> np.ndarray:
    """Arcs σ_0..σ_n of the base, joints and tip (``info["joint_arc_lengths"]`` or the cumulative lengths)."""
    sigma = model.info.get("joint_arc_lengths")
    if sigma is None:
        return np.concatenate([[0.0], np.cumsum(model.lengths)])
    sigma = np.asarray(sigma, dtype=float).ravel()
    if sigma.size != model.dof + 1 or not np.isfinite(sigma).all() or (np.diff(sigma) <= 0).any():
        raise ValueError(f"info.joint_arc_lengths must be {model.dof + 1} increasing numbers (mm), got "
                         f"{sigma.tolist()}")
    return sigma


def load_operator(layout: LoadLayout, n: int, sigma: np.ndarray, nodes: int = GAUSS_NODES) -> np.ndarray:
    """B (6n, layout.n_params): a load's per-segment rows [G, M] = B p (module notes)."""
    B = np.zeros((6 * n, layout.n_params))

    def force(j, t, col, weight):  # the force in p's columns col..col+2 at segment j (1-based), fraction t
        for k in range(j - 1):
            B[3 * k:3 * k + 3, col:col + 3] += weight * np.eye(3)
        B[3 * (j - 1):3 * j, col:col + 3] += weight * t * np.eye(3)

    force(n, 1.0, 0, 1.0)
    B[3 * n + 3 * (n - 1):, 3:6] += np.eye(3)
    js, ts = locate_arcs(sigma, layout.arcs)
    for a, (j, t) in enumerate(zip(js.tolist(), ts.tolist())):
        c = 6 * (1 + a)
        j = max(j, 1)
        force(j, t, c, 1.0)
        B[3 * n + 3 * (j - 1):3 * n + 3 * j, c + 3:c + 6] += np.eye(3)
    if layout.shapes is not None:
        col = 6 * (1 + layout.arcs.size)
        gx, gw = npleg.leggauss(nodes)
        for j in range(1, n + 1):
            a, b = float(sigma[j - 1]), float(sigma[j])
            s = a + (b - a) * (gx + 1.0) / 2.0
            q = layout.distributed_at(s) * (gw * (b - a) / 2.0)[:, None]  # (nodes, 3): q ds
            for t, qn in zip((s - a) / (b - a), q):
                for k in range(j - 1):
                    B[3 * k:3 * k + 3, col:col + 3] += np.diag(qn)
                B[3 * (j - 1):3 * j, col:col + 3] += float(t) * np.diag(qn)
    return B


def _along(model, w, W, single, point_loads, distributed) -> AlongMember | None:
    """The loads along the rod of ``w`` (a SpatialLoadSet) or of ``point_loads``/``distributed``; None if none."""
    carried = w.along if isinstance(w, SpatialLoadSet) else None
    return AlongMember.of_call(SPATIAL, carried, W.shape[0], single, point_loads, distributed, "SpatialLoadSet")


def load_rows(model, layout: LoadLayout, P) -> np.ndarray:
    """Per-segment load rows (N, 6n) of the loads P (N, n_params) of ``layout``."""
    return np.atleast_2d(np.asarray(P, float)) @ load_operator(layout, model.dof, chain_arcs(model)).T


def load_torques(model, q, layout: LoadLayout, P) -> np.ndarray:
    """Joint torques (N, n, 3) (or (n, 3)) of the loads P of ``layout`` at configurations q."""
    Q, single = model._configs(q)
    G = load_rows(model, layout, P)
    G = np.repeat(G, Q.shape[0], axis=0) if G.shape[0] == 1 else G
    out = _call(model, "torque", Q, G).reshape(-1, model.dof, 3)
    return out[0] if single else out


def _call(model, name, Q, G):
    par = np.repeat(model.parameters[:, None], Q.shape[0], axis=1)
    return np.asarray(_mapped(model.dof, name, Q.shape[0])(Q.T, G.T, par)).T


class _Loaded:
    """The pieces of the branch rules for one model under per-segment load rows (as SpatialPRBModel's)."""

    def __init__(self, model, options: ChainOptions):
        self.m, self.options, self.n = model, options, model.dof
        self.k_max = float(model.stiffness.max())
        self.columns = 3 * self.n  # the per-segment forces; the moments follow

    def from_tip(self, W6):
        layout = LoadLayout(np.inf, SPATIAL)
        return np.atleast_2d(W6) @ load_operator(layout, self.n, chain_arcs(self.m)).T

    def residuals(self, Q, G):
        r, tau = _call(self.m, "residual", Q, G), _call(self.m, "torque", Q, G)
        scale = self.k_max * (1 + np.abs(Q - self.m.phi0.ravel()).max(axis=1)) + np.abs(tau).max(axis=1)
        return np.abs(r).max(axis=1) / scale

    def jac(self, Q, G):
        d, par = 3 * self.n, np.repeat(self.m.parameters[:, None], Q.shape[0], axis=1)
        A = np.asarray(_mapped(self.n, "residual_jacobian", Q.shape[0])(Q.T, G.T, par))  # d × (N·d)
        return A.reshape(d, Q.shape[0], d).transpose(1, 0, 2)

    def stable(self, Q, G):
        return np.linalg.eigvals(self.jac(Q, G)).real.min(axis=1) > 0

    def energy(self, Q, G):
        dq = Q - self.m.phi0.ravel()[None]
        V = 0.5 * np.sum(self.m.stiffness.ravel()[None] * dq * dq, axis=1) - _call(self.m, "work", Q, G)[:, 0]
        return np.where(np.any(G[:, 3 * self.n:] != 0, axis=1), np.nan, V)

    def final_energy(self, Q, G, p):
        return self.energy(Q, G)

    def accepted(self, Q, G):
        good = np.isfinite(Q).all(axis=1)
        if not good.any():
            return good
        Qf = np.where(good[:, None], Q, 0.0)
        return good & (self.residuals(Qf, G) <= self.options.residual_tol) & self.stable(Qf, G)

    def newton(self, start, G):
        par = np.repeat(self.m.parameters[:, None], G.shape[0], axis=1)
        return np.asarray(_mapped(self.n, "newton", G.shape[0], self.options)(start.T, G.T, par)).T

    def settle(self, Q, G, iterations):
        return settle(lambda Qr, Gr: _call(self.m, "residual", Qr, Gr), self.jac, self.energy, Q, G, self.k_max,
                      self.options, iterations)

    def candidate(self, rows, Q, G, reached=None) -> Candidate:
        def measure(Qr, r):
            Qf = np.where(np.isfinite(Qr), Qr, 0.0)
            return self.residuals(Qf, G[r]), self.accepted(Qr, G[r]), self.energy(Qf, G[r])

        return candidate(np.repeat(self.m.phi0.ravel()[None], G.shape[0], axis=0), rows, Q, reached, measure)

    def continued(self, rows, G, Q0, G0) -> Candidate:
        if rows.size == 0:
            return self.candidate(rows, None, G)

        def solve(guess, Q, Gt):
            Qn = self.settle(guess, Gt, STEP_ITERATIONS)
            return Qn, self.accepted(Qn, Gt)

        Q, reached, _ = follow_path(solve, G[rows], self.m.phi0.ravel() if Q0 is None else Q0, G0, CHAIN_RAMP)
        return self.candidate(rows, Q, G, reached)


def loaded_equilibrium(model, w, guess=None, options: ChainOptions | None = None, branch: str = "history", *,
                       point_loads=None, distributed=None) -> SpatialEquilibrium:
    """Equilibria of a :class:`prbcas.spatial.SpatialPRBModel` under tip wrenches and loads along the rod.

    The arguments of :meth:`~prbcas.spatial.SpatialPRBModel.equilibrium`, plus ``point_loads`` (one
    wrench: a sequence of ``(s, fx, fy, fz, mx, my, mz)``; several: a mapping arc → (N, 6)) and
    ``distributed`` ((qx, qy, qz), numbers or profiles of s, or (N, 3)); or a SpatialLoadSet carrying
    them. Without loads along the rod this is ``model.equilibrium`` itself (module notes).
    """
    options = options or ChainOptions()
    if not isinstance(options, ChainOptions):
        raise ValueError(f"options must be a prbcas.ChainOptions, got {type(options).__name__}")
    branch = check_branch(branch)
    real_array(w.wrenches if isinstance(w, SpatialLoadSet) else w,
               "wrench must be finite [fx, fy, fz, mx, my, mz] rows of numbers (N, N·mm)")
    W, single = model._wrenches(w)
    along = _along(model, w, W, single, point_loads, distributed)
    if along is None:
        return model.equilibrium(w, guess, options, branch)
    sigma = chain_arcs(model)
    G = along.parameters(W) @ load_operator(along.layout(chain_length(sigma)), model.dof, sigma).T
    return branch_rules(_Loaded(model, options), G, single, guess, branch)
