"""The NLP of Algorithm 1 (Eq. 8) in reduced form: joint arc lengths σ, log-stiffness, and φ^q.

The paper's Algorithm 1 fits every chain parameter and every load's joint angles at once. Its
no-load chain must lie on the unloaded centreline c(s) (g(x̂_i^0, ŷ_i^0) = 0 of Eq. 8). Writing that
condition as 2n nonlinear equalities between (φ^0, l) and arc lengths σ is redundant: once the
segment ends sit at c(σ_i), the no-load chain follows in closed form,

    d_i = c(σ_i) − c(σ_{i−1})  (σ_0 = 0),    l_i = ‖d_i‖,
    φ_1^0 = atan2(d_1,y, d_1,x),   φ_i^0 = atan2(d_{i−1} × d_i, d_{i−1} · d_i)   (i >= 2),
    φ_{n+1} = θ_t^0 − Σ φ_i^0                                                     (Eq. 6)

(chords of the unloaded centreline, relative angles unwrapped chord to chord). What remains is

    minimise    E_f* + weight·E_x* + ρ·(1/n) Σ_i (u_i − u_i^ref)²
    over        φ^q (N·n),  s = σ/S (n),  u = log(k/k_ref) (n)
    subject to  s_i − s_{i−1} >= δ  (linear; δ = L_MIN_REL/n, so no chord collapses),  s_n <= 1,
                log K_MIN_REL <= u_i <= log(k_max/k_ref)

with E_f*, E_x* the scaled objectives of :mod:`prbcas.planar.fit.coupled_terms`. The stiffness is in log
form (k > 0 for free; a joint going rigid is a slow walk in u, not a run to a bound).

Regularisation. E_f* and E_x* do not pin every k: on a member whose loads bend it little, joints
beyond the third can go rigid (k ~ 10³ k_ref) with no change in either objective, a flat family of
optima. The optional term ρ·mean((u − u^ref)²), u^ref_i = log(EI_i/l_i) / k_ref at the equal-arc start
(EI_i the mean rigidity of segment i), picks the member of that family nearest the beam-theory
stiffness; ρ = 0 is the paper's problem (:func:`prbcas.fit_prb_coupled` uses ρ = 1e-8 by default).

Hessian. Each load's term depends on its φ^q and on P = (φ^0, l/l_ref, u) = G(s, u), the closed-form
geometry above. The Hessian of the Lagrangian is assembled from per-load SX blocks in (φ^q, P),
chained through the small Jacobian ∂G/∂(s, u), plus the curvature of G weighted by Σ_q ∂f_q/∂P:
block-arrow sparsity, linear in N. ``hessian="gauss-newton"`` uses 2·JᵀJ of the per-load residuals
(and drops the curvature of G), a positive semi-definite approximation.
"""

from __future__ import annotations

import functools
import time

import casadi as ca
import numpy as np

from .. import BatchSolution, Beam
from .coupled_options import HESSIANS, ipopt_settings
from .coupled_terms import THETA_REF, load_terms, torque_scale

#: Arc-length samples of the unloaded centreline through which the cubic B-spline c(σ) is fitted.
CENTRELINE_POINTS = 2001
#: k >= K_MIN_REL·k_ref; chord arc spans >= L_MIN_REL·S/n.
K_MIN_REL = 1e-3
L_MIN_REL = 0.05
#: Default upper bound of k in units of k_ref (Section III's "proper upper bounds").
K_MAX_REL = 1e3
__all__ = ["CoupledNLP", "Centreline", "chord_geometry", "block_arrow_upper", "HESSIANS", "CENTRELINE_POINTS",
           "K_MIN_REL", "L_MIN_REL", "K_MAX_REL"]


class Centreline:
    """Cubic B-spline c(σ) = (X(σ), Y(σ)) through the unloaded continuum shape (C², exact derivatives).

    Sampled at :data:`CENTRELINE_POINTS` arc lengths (step S/2000): the cubic spline error ~h⁴·|c''''|
    is far below 1e-8 mm for the paper's members. Works for any curvature profile κ0(s).
    """

    def __init__(self, sol: BatchSolution, points: int = CENTRELINE_POINTS):
        S = sol.beam.length
        grid = np.linspace(0.0, S, points)
        xy = sol.unloaded.shape(grid)[:, :2]
        self.X = ca.interpolant("centreline_x", "bspline", [grid], xy[:, 0])
        self.Y = ca.interpolant("centreline_y", "bspline", [grid], xy[:, 1])


def chord_geometry(centre: Centreline, n: int, S: float, theta_t0: float) -> ca.Function:
    """``geometry(s) → (φ0, l, offset)``: the no-load chain whose segment ends sit at c(s·S) (module notes)."""
    s = ca.MX.sym("s", n)
    sig = s * S
    X = ca.vertcat(0, centre.X(sig.T).T)
    Y = ca.vertcat(0, centre.Y(sig.T).T)
    dx, dy = X[1:] - X[:-1], Y[1:] - Y[:-1]
    l = ca.sqrt(dx**2 + dy**2)
    px = ca.vertcat(1, dx[:-1]) if n > 1 else ca.MX(1)
    py = ca.vertcat(0, dy[:-1]) if n > 1 else ca.MX(0)
    phi0 = ca.atan2(px * dy - py * dx, px * dx + py * dy)
    offset = theta_t0 - ca.sum1(phi0)
    return ca.Function("chord_geometry", [s], [phi0, l, offset], ["s"], ["phi0", "l", "offset"])


@functools.cache
def block_arrow_upper(n: int, N: int, width: int, blocks, tail) -> ca.MX:
    """Upper triangle of a block-arrow Hessian (Algorithm 1's ∇²L), as sparse MX.

    The unknowns are N blocks of n per-load angles φ^q, then m shared ones (m = ``tail`` size).
    Load q contributes its φ–φ block (upper triangle) and its φ–shared block, which couples φ^q with
    the first ``width`` shared unknowns; the shared–shared block is ``tail`` (dense, m × m).

    Parameters
    ----------
    blocks : MX (n(n+1)/2 + n·width) × N
        Per load (column), the φ–φ upper triangle (``numpy.triu_indices`` order) then the φ–shared
        block, column-major.
    tail : MX m × m
    """
    m = tail.size1()
    nN = N * n
    iu, ju = np.triu_indices(m)
    tail_vals = ca.vec(tail)[list(ju * m + iu)]
    # triplets: per-load φ–φ (upper triangle) and φ–shared blocks, then the dense shared upper triangle
    ia, ja = np.triu_indices(n)
    ib, jb = np.meshgrid(np.arange(n), np.arange(width), indexing="xy")  # column-major: i fastest
    ib, jb = ib.ravel(), jb.ravel()
    q_off = (np.arange(N) * n)[:, None]
    rows = np.concatenate([(q_off + np.concatenate([ia, ib])[None, :]).ravel(), nN + iu])
    cols = np.concatenate([np.concatenate([q_off + ja[None, :], np.broadcast_to(nN + jb, (N, jb.size))],
                                          axis=1).ravel(), nN + ju])
    vals = ca.vertcat(ca.vec(blocks), tail_vals)
    order = np.lexsort((rows, cols))
    nx = nN + m
    colind = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=nx))])
    sp = ca.Sparsity(nx, nx, colind.tolist(), rows[order].tolist())
    return ca.MX(sp, vals[list(order)])


def _load_blocks(n: int, hessian: str) -> ca.Function:
    """Per-load Hessian blocks of f_q = lam_f·[‖r‖²/(N n) + weight·‖e‖²/(3N)] in v = (φ^q, P), SX.

    ``blocks(phi, P, JG, w, p, consts, lam_f, weight) → (A, BJ, C, g)`` with P = [φ0, l/l_ref, u]
    (3n), JG = ∂P/∂(s, u) (3n×2n), ``consts = [l_ref, k_ref, θ_t^0, τ_ref, S, θ_ref, N]``:
    A the upper triangle of ∂²f/∂φ² (n(n+1)/2), BJ = vec(∂²f/∂φ∂P · JG) (n×2n), C = vec(∂²f/∂P²)
    (3n×3n) and g = ∂f/∂P (3n). With ``hessian="gauss-newton"``, ∇²f is replaced by 2·JᵣᵀJᵣ of the
    residual vector whose squared norm is f.
    """
    phi, P = ca.SX.sym("phi", n), ca.SX.sym("P", 3 * n)
    JG = ca.SX.sym("JG", 3 * n, 2 * n)
    w, p, consts = ca.SX.sym("w", 3), ca.SX.sym("p", 3), ca.SX.sym("consts", 7)
    lam_f, weight = ca.SX.sym("lam_f"), ca.SX.sym("weight")
    phi0, l, k = P[:n], P[n:2 * n] * consts[0], consts[1] * ca.exp(P[2 * n:])
    offset = consts[2] - ca.sum1(phi0)
    r, e = load_terms(n)(phi, w, p, phi0, l, k, offset, consts[3:6])
    res = ca.vertcat(r / ca.sqrt(consts[6] * n), ca.sqrt(weight) * e / ca.sqrt(3 * consts[6]))
    f = lam_f * ca.sumsqr(res)
    v = ca.vertcat(phi, P)
    if hessian == "exact":
        H = ca.hessian(f, v)[0]
    else:
        Jr = ca.jacobian(res, v)
        H = 2 * lam_f * ca.mtimes(Jr.T, Jr)
    H = ca.densify(H)
    iu, ju = np.triu_indices(n)
    A = ca.vertcat(*[H[int(i), int(j)] for i, j in zip(iu, ju)])
    BJ = ca.vec(ca.mtimes(H[:n, n:], JG))
    C = ca.vec(H[n:, n:])
    g = ca.gradient(f, P)
    return ca.Function("coupled_load_blocks", [phi, P, JG, w, p, consts, lam_f, weight], [A, BJ, C, g])


class CoupledNLP:
    """The reduced NLP of Eq. (8) for one (beam, loads, n): built once, solved for one or more weights.

    Unknowns ``x = [Φ (n×N, load by load), s = σ/S (n), u = log(k/k_ref) (n)]``, parameter ``p = weight``.

    Parameters
    ----------
    beam : Beam
    sol : BatchSolution
        Converged continuum solutions (the loads w^q and tip poses p^q).
    n : int
        DoF.
    k_max : float or None
        Upper bound of k (N·mm/rad); default K_MAX_REL·k_ref.
    regularization : float
        ρ >= 0 of the module notes.
    hessian : {"exact", "gauss-newton"}
    """

    def __init__(self, beam: Beam, sol: BatchSolution, n: int, k_max: float | None = None,
                 regularization: float = 0.0, hessian: str = "exact"):
        t0 = time.perf_counter()
        W, tips = sol.loads.wrenches, sol.tips
        N, S = len(W), beam.length
        self.n, self.N, self.S, self.W, self.tips, self.sol = n, N, S, W, tips, sol
        self.hessian, self.regularization = hessian, float(regularization)
        self.tau_ref = tau_ref = torque_scale(W, S)
        if tau_ref <= 0:
            raise ValueError("every load is zero: the stiffness is undetermined (give loads that deflect the member)")
        self.l_ref = S / n
        self.k_ref = k_ref = n * float(np.mean(beam.EI(np.linspace(0.0, S, 201)))) / S
        self.k_max_rel = K_MAX_REL if k_max is None else k_max / k_ref
        if self.k_max_rel <= K_MIN_REL:
            raise ValueError(f"k_max must exceed the lower bound {K_MIN_REL * k_ref:g} N·mm/rad, got {k_max!r}")
        self.theta_t0 = theta_t0 = float(sol.unloaded.tip[2])
        self.geometry = geometry = chord_geometry(Centreline(sol), n, S, theta_t0)
        # Beam-theory reference stiffness at the equal-arc start: EI_i / l_i (regularisation target).
        s_eq = np.linspace(0.0, 1.0, n + 1)
        l_eq = np.asarray(geometry(s_eq[1:])[1]).ravel()
        EI_seg = np.array([beam.EI(np.linspace(a * S, b * S, 9)).mean() for a, b in zip(s_eq[:-1], s_eq[1:])])
        self.u_ref = np.log(EI_seg / l_eq / k_ref)

        nN = n * N
        self.nN, self.nx = nN, nN + 2 * n
        x = ca.MX.sym("x", self.nx)
        w_par = ca.MX.sym("weight")
        Phi = ca.reshape(x[:nN], n, N)
        th = x[nN:]
        s, u = th[:n], th[n:]
        phi0, l, offset = geometry(s)
        Wd, Td = ca.DM(W.T), ca.DM(tips.T)
        R, E = load_terms(n).map(N)(Phi, Wd, Td, phi0, l, k_ref * ca.exp(u), offset,
                                    ca.DM([tau_ref, S, THETA_REF]))
        reg = self.regularization * ca.sumsqr(u - self.u_ref) / n
        J = ca.sumsqr(R) / (N * n) + w_par * ca.sumsqr(E) / (3 * N) + reg
        # Linear constraints on s only: s_1 >= δ, s_i − s_{i−1} >= δ.
        g = s - ca.vertcat(0, s[:-1]) if n > 1 else s
        self.ng = n
        self.lbg = np.full(n, L_MIN_REL / n)
        self.ubg = np.full(n, np.inf)
        self.lbx = np.concatenate([np.full(nN, -np.inf), np.zeros(n), np.full(n, np.log(K_MIN_REL))])
        self.ubx = np.concatenate([np.full(nN, np.inf), np.ones(n), np.full(n, np.log(self.k_max_rel))])
        self.objective = ca.Function("coupled_objective", [x, w_par], [J])
        # Data scale of the objective: E_x* of a chain that does not deflect at all (the mean squared
        # relative tip deflection). IPOPT assumes an O(1) objective; dividing by this scale makes its
        # tolerance relative to the deflections being fitted, not absolute.
        d = (tips - sol.unloaded.tip[None, :]) / np.array([S, S, THETA_REF])
        self.objective_scale = float((d**2).mean())
        self.hess_lag = self._hessian(x, w_par, Phi, th, Wd, Td)
        self.nlp = {"x": x, "p": w_par, "f": J, "g": g}
        self.build_time = time.perf_counter() - t0

    def _hessian(self, x, w_par, Phi, th, Wd, Td) -> ca.Function:
        """Upper triangle of ∇²L (block-arrow), from per-load blocks; the constraints are linear."""
        n, N = self.n, self.N
        th_sym = ca.MX.sym("th", 2 * n)
        phi0_t, l_t, _ = self.geometry(th_sym[:n])
        P_t = ca.vertcat(phi0_t, l_t / self.l_ref, th_sym[n:])
        JG_fun = ca.Function("geometry_jacobian", [th_sym], [P_t, ca.densify(ca.jacobian(P_t, th_sym))])
        lam_P = ca.MX.sym("lam_P", 3 * n)
        HG_fun = ca.Function("geometry_curvature", [th_sym, lam_P],
                             [ca.densify(ca.hessian(ca.dot(lam_P, P_t), th_sym)[0])])
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.ng)
        P, JG = JG_fun(th)
        consts = ca.DM([self.l_ref, self.k_ref, self.theta_t0, self.tau_ref, self.S, THETA_REF, N])
        A, BJ, C, gP = _load_blocks(n, self.hessian).map(N)(Phi, P, JG, Wd, Td, consts, lam_f, w_par)
        Csum = ca.reshape(ca.sum2(C), 3 * n, 3 * n)
        tail = ca.mtimes([JG.T, Csum, JG])
        if self.hessian == "exact":
            tail = tail + HG_fun(th, ca.sum2(gP))
        reg_diag = np.concatenate([np.zeros(n), np.full(n, 2 * self.regularization / n)])
        tail = tail + lam_f * ca.diag(ca.DM(reg_diag))
        H = block_arrow_upper(n, N, 2 * n, ca.vertcat(A, BJ), tail)
        return ca.Function("coupled_hess_lag", [x, w_par, lam_f, lam_g], [H],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])

    def solver(self, tol: float, max_iter: int, max_wall_time: float | None = None,
               ipopt_options=None, custom_hessian: bool = True):
        """IPOPT on this NLP with the structured Hessian (``custom_hessian=False``: CasADi's own, for tests);
        the settings of :func:`~prbcas.planar.fit.coupled_options.ipopt_settings`, the objective scaled
        by 1/:attr:`objective_scale`."""
        opts = ipopt_settings(tol, max_iter, max_wall_time, ipopt_options,
                              obj_scaling_factor=1.0 / self.objective_scale)
        if custom_hessian:
            opts["hess_lag"] = self.hess_lag
        return ca.nlpsol("prb_coupled", "ipopt", self.nlp, opts)

    def pack(self, Phi: np.ndarray, sigma: np.ndarray, k: np.ndarray) -> np.ndarray:
        """x from per-load angles Φ (N×n), arc lengths σ (n, mm) and stiffness k (n), clipped to the bounds."""
        s = np.asarray(sigma, dtype=float) / self.S
        u = np.log(np.asarray(k, dtype=float) / self.k_ref)
        x = np.concatenate([np.asarray(Phi, dtype=float).ravel(), s, u])
        return np.clip(x, self.lbx, self.ubx)

    def unpack(self, xs: np.ndarray):
        """(Φ (N×n), σ (mm), k, φ0, l, tip offset) at x."""
        n, nN = self.n, self.nN
        s = np.clip(xs[nN:nN + n], 0.0, 1.0)  # IPOPT relaxes bounds by ~1e-8
        phi0, l, offset = (np.asarray(v).ravel() for v in self.geometry(s))
        k = self.k_ref * np.exp(xs[nN + n:])
        return xs[:nN].reshape(self.N, n), s * self.S, k, phi0, l, float(offset[0])
