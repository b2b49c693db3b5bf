"""Algorithm 1 in the paper's full form (Eq. 8 with φ^0 and l as unknowns), kept as a reference.

The unknowns are φ^q (N·n), φ^0 (n), l (n), k (n) and the arc lengths σ (n) of the no-load segment
ends, tied together by the 2n nonlinear equalities (x̂_i^0, ŷ_i^0)(φ^0, l) = c(σ_i), with
0 <= σ_1 <= … <= σ_n <= S, bounds on k and l, and Σl <= S; the objective is E_f* + weight·E_x*
(:mod:`prbcas.planar.fit.coupled_terms`). The reduced form of :mod:`prbcas.planar.fit.coupled_nlp` eliminates φ^0
and l (closed-form chords of the centreline); this one is reached by
``fit_prb_coupled(..., formulation="full")`` so that the two can be compared. This form ended in
``Infeasible_Problem_Detected`` on the CTR tube for n = 5, N = 100 (and for n = 3 on an 84-load
polar grid) and in ``Restoration_Failed`` for n = 10, N = 100 (the redundant equalities), which is
why the reduced form is the default.

Scaling: l and σ by S/n and S, k by k_ref = n·mean(EI)/S. The exact Hessian is assembled from
per-load blocks (block-arrow sparsity, linear in N).
"""

from __future__ import annotations

import functools
import time

import casadi as ca
import numpy as np

from .. import BatchSolution, Beam
from ..chain import PRBModel, chain_functions
from .coupled_nlp import CENTRELINE_POINTS, K_MAX_REL, K_MIN_REL, L_MIN_REL, Centreline, block_arrow_upper
from .coupled_options import ipopt_settings
from .coupled_terms import THETA_REF, load_terms, torque_scale
from .joints import inverse_kinematics


def _initial_guess(beam: Beam, sol: BatchSolution, n: int, init: str):
    """Feasible start: segment ends at equal arc lengths on the centreline, k = EI/l, φ^q by equilibrium."""
    S = beam.length
    sigma = np.linspace(0.0, S, n + 1)
    pts = sol.unloaded.shape(sigma)[:, :2]
    l = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    phi0 = inverse_kinematics(pts)
    EI_seg = np.array([beam.EI(np.linspace(a, b, 9)).mean() for a, b in zip(sigma[:-1], sigma[1:])])
    k = EI_seg / l
    offset = float(sol.unloaded.tip[2] - phi0.sum())
    model = PRBModel(l, k, phi0, offset)
    W = sol.loads.wrenches
    Phi = np.repeat(phi0[None, :], len(W), axis=0)
    n_eq_failed = 0
    if init == "equilibrium":
        eq = model.equilibrium(W)
        Phi = np.where(eq.success[:, None], eq.phi, Phi)
        n_eq_failed = int((~eq.success).sum())
    return model, sigma[1:], Phi, n_eq_failed


@functools.cache
def _load_hessian(n: int) -> ca.Function:
    """Exact Hessian of one load's objective term in v = [φ^q, φ^0, l/l_ref, k/k_ref] (4n), SX.

    ``hess(phi, theta, w, p, consts, lam_f, weight) → (A, B, C)``: the upper triangle of the φ–φ
    block (n(n+1)/2), the φ–θ block (n×3n, column-major) and the full θ–θ block (3n×3n, column-major)
    of lam_f·∇²[‖r‖²/(N n) + weight·‖e‖²/(3N)], with ``consts = [l_ref, k_ref, θ_t^0, τ_ref, S, θ_ref, N]``.
    """
    phi, theta = ca.SX.sym("phi", n), ca.SX.sym("theta", 3 * n)
    w, p, consts = ca.SX.sym("w", 3), ca.SX.sym("p", 3), ca.SX.sym("consts", 7)
    lam_f, weight = ca.SX.sym("lam_f"), ca.SX.sym("weight")
    phi0, l, k = theta[:n], theta[n:2 * n] * consts[0], theta[2 * n:] * consts[1]
    offset = consts[2] - ca.sum1(phi0)
    r, e = load_terms(n)(phi, w, p, phi0, l, k, offset, consts[3:6])
    f = lam_f * (ca.sumsqr(r) / (consts[6] * n) + weight * ca.sumsqr(e) / (3 * consts[6]))
    v = ca.vertcat(phi, theta)
    H = ca.densify(ca.hessian(f, v)[0])
    iu, ju = np.triu_indices(n)
    A = ca.vertcat(*[H[int(i), int(j)] for i, j in zip(iu, ju)])
    B = ca.vec(H[:n, n:])
    C = ca.vec(H[n:, n:])
    return ca.Function("coupled_load_hessian", [phi, theta, w, p, consts, lam_f, weight], [A, B, C])


class FullCoupledNLP:
    """The NLP of Eq. (8) for one (beam, loads, n): built once, solved for one or more weights."""

    def __init__(self, beam: Beam, sol: BatchSolution, n: int, init: str, k_max: float | None):
        t0 = time.perf_counter()
        W, tips = sol.loads.wrenches, sol.tips
        N, S = len(W), beam.length
        self.n, self.N, self.S, self.W, self.tips = n, N, S, W, tips
        self.tau_ref = tau_ref = torque_scale(W, S)
        if tau_ref <= 0:
            raise ValueError("every load is zero: the stiffness is undetermined (give loads that deflect the member)")
        guess, sigma0, Phi0, self.n_eq_failed = _initial_guess(beam, sol, n, init)
        self.l_ref = l_ref = S / n
        EI_mean = float(np.mean(beam.EI(np.linspace(0.0, S, 201))))
        self.k_ref = k_ref = n * EI_mean / S
        self.k_max_rel = K_MAX_REL if k_max is None else k_max / k_ref
        if self.k_max_rel <= K_MIN_REL:
            raise ValueError(f"k_max must exceed the lower bound {K_MIN_REL * k_ref:g} N·mm/rad, got {k_max!r}")
        self.theta_t0 = theta_t0 = float(sol.unloaded.tip[2])
        self.sol = sol
        centre = Centreline(sol, CENTRELINE_POINTS)

        # Unknowns x = [Φ (n×N, load by load), φ0, l/l_ref, k/k_ref, σ/S]; p = weight.
        nN = n * N
        self.nN, self.nx = nN, nN + 4 * n
        x = ca.MX.sym("x", self.nx)
        w_par = ca.MX.sym("weight")
        Phi = ca.reshape(x[:nN], n, N)
        phi0 = x[nN:nN + n]
        l = x[nN + n:nN + 2 * n] * l_ref
        k = x[nN + 2 * n:nN + 3 * n] * k_ref
        offset = theta_t0 - ca.sum1(phi0)
        Wd, Td = ca.DM(W.T), ca.DM(tips.T)
        R, E = load_terms(n).map(N)(Phi, Wd, Td, phi0, l, k, offset, ca.DM([tau_ref, S, THETA_REF]))
        J = ca.sumsqr(R) / (N * n) + w_par * ca.sumsqr(E) / (3 * N)
        y_sym, g_y = self._constraints(centre)
        g = ca.Function("coupled_constraints", [y_sym], [g_y])(x[nN:])
        self.ng = int(g.numel())
        self.lbg = np.concatenate([np.zeros(2 * n), np.zeros(n), [-np.inf]])
        self.ubg = np.concatenate([np.zeros(2 * n), np.full(n, np.inf), [1.0]])
        self.lbx = np.concatenate([np.full(nN + n, -np.inf), np.full(n, L_MIN_REL), np.full(n, K_MIN_REL),
                                   np.zeros(n)])
        self.ubx = np.concatenate([np.full(nN + n, np.inf), np.full(n, float(n)), np.full(n, self.k_max_rel),
                                   np.ones(n)])
        self.x0 = np.concatenate([Phi0.ravel(), guess.phi0, np.maximum(guess.lengths / l_ref, L_MIN_REL),
                                  np.clip(guess.stiffness / k_ref, K_MIN_REL, 0.5 * self.k_max_rel), sigma0 / S])
        self.objective = ca.Function("coupled_objective", [x, w_par], [J])

        self.hess_lag = self._hessian(x, w_par, Phi, Wd, Td, y_sym, g_y)
        self.nlp = {"x": x, "p": w_par, "f": J, "g": g}
        self.build_time = time.perf_counter() - t0

    def _constraints(self, centre: Centreline):
        """(y, g(y)): the constraints of the module notes, on the tail y = [φ0, l/l_ref, k/k_ref, σ/S]
        of the unknowns only (their own symbol)."""
        n, S, l_ref, k_ref = self.n, self.S, self.l_ref, self.k_ref
        y_sym = ca.MX.sym("y", 4 * n)
        phi0_y, l_y, sig_y = y_sym[:n], y_sym[n:2 * n] * l_ref, y_sym[3 * n:] * S
        off_y = self.theta_t0 - ca.sum1(phi0_y)
        joints = chain_functions(n)["joints"](phi0_y, ca.vertcat(l_y, y_sym[2 * n:3 * n] * k_ref, phi0_y, off_y, 0))
        joints = joints[:, 2:]  # the ends of segments 1..n
        g_y = ca.vertcat(
            (joints[0, :].T - centre.X(sig_y.T).T) / S,  # x̂_i^0 = X(σ_i)
            (joints[1, :].T - centre.Y(sig_y.T).T) / S,  # ŷ_i^0 = Y(σ_i)
            y_sym[3 * n:] - ca.vertcat(0, y_sym[3 * n:4 * n - 1]),  # σ_i − σ_{i−1} >= 0
            ca.sum1(l_y) / S,  # Σl <= S
        )
        return y_sym, g_y

    def _hessian(self, x, w_par, Phi, Wd, Td, y_sym, g_y) -> ca.Function:
        """Exact Hessian of the Lagrangian (upper triangle), assembled from per-load blocks
        (block-arrow sparsity) so that CasADi never has to detect the sparsity of an N·n-wide
        Hessian (quadratic in N)."""
        n, N, nN = self.n, self.N, self.nN
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.ng)
        theta = x[nN:nN + 3 * n]
        consts = ca.DM([self.l_ref, self.k_ref, self.theta_t0, self.tau_ref, self.S, THETA_REF, N])
        A, B, C = _load_hessian(n).map(N)(Phi, theta, Wd, Td, consts, lam_f, w_par)
        lam_y = ca.MX.sym("lam_y", self.ng)
        hg_fun = ca.Function("coupled_constraint_hessian", [y_sym, lam_y],
                             [ca.densify(ca.hessian(ca.dot(lam_y, g_y), y_sym)[0])])
        Hg = hg_fun(x[nN:], lam_g)
        tail = Hg + ca.diagcat(ca.reshape(ca.sum2(C), 3 * n, 3 * n), ca.DM.zeros(n, n))
        H = block_arrow_upper(n, N, 3 * n, ca.vertcat(A, B), tail)  # φ couples with θ, not with σ
        return ca.Function("coupled_hess_lag", [x, w_par, lam_f, lam_g], [H],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])

    def solver(self, tol, max_iter, max_wall_time, ipopt_options, custom_hessian=True):
        """IPOPT on this NLP with the block-arrow Hessian, as :meth:`CoupledNLP.solver`.

        The start satisfies the constraints, some (σ_n = S; Σl = S for a straight member) on their
        bounds: it is pushed into the interior by no more than round-off, not IPOPT's default 1 %.
        """
        opts = ipopt_settings(tol, max_iter, max_wall_time, ipopt_options, bound_push=1e-8, bound_frac=1e-8,
                              slack_bound_push=1e-8, slack_bound_frac=1e-8)
        if custom_hessian:
            opts["hess_lag"] = self.hess_lag
        return ca.nlpsol("prb_coupled", "ipopt", self.nlp, opts)

    def unpack(self, xs: np.ndarray):
        """(Φ (N×n), σ (mm), k, φ0, l, tip offset) at x, as :meth:`CoupledNLP.unpack`."""
        n, nN, S = self.n, self.nN, self.S
        phi0 = xs[nN:nN + n]
        l = xs[nN + n:nN + 2 * n] * self.l_ref
        k = xs[nN + 2 * n:nN + 3 * n] * self.k_ref
        sig = np.clip(xs[nN + 3 * n:] * S, 0.0, S)
        return xs[:nN].reshape(self.N, n), sig, k, phi0, l, self.theta_t0 - float(phi0.sum())
