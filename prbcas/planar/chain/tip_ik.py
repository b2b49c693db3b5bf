"""The wrench a PRB chain infers from a measured tip pose alone (the paper's stated use, below Eq. 16).

Given a measured tip pose p = (x, y, θ), find joint angles φ with p̂(φ) = p (Eq. 6) and estimate the
wrench ŵ = J⁻ᵀKΔφ. For n = 3 the tip equations fix φ (locally); for n > 3 they leave n − 3
directions free, and prbcas takes the **minimum-spring-energy** configuration that reaches the tip:

    minimise ½ (φ − φ0)ᵀ K (φ − φ0)   subject to   p̂(φ) = p.

Its first-order conditions are K(φ − φ0) = J(φ)ᵀλ, p̂(φ) = p: the multiplier λ is exactly a wrench
whose joint torques balance the springs, so ŵ = λ = J⁺ᵀKΔφ with no least-squares residual. And the
chain's own equilibrium under a wrench w is a KKT point of this problem with λ = w; when that
equilibrium is stable (∇²V positive definite), it is a strict local minimum of the problem. So a
tip pose produced by the model itself under w returns w (the consistency the tests check).

Branch. The solution is the end of a homotopy that pulls the tip toward the target with a spring
of growing stiffness: for μ = 10⁻², 10⁻¹, …, 10⁸ the chain's equilibrium under the spring force
(potential ½(φ−φ0)ᵀK(φ−φ0) + ½ μ k̄ [((x̂−x)/L)² + ((ŷ−y)/L)² + (θ̂−θ)²], k̄ the mean joint
stiffness, L the chain length), each stage by Newton from the last; then Newton on the KKT system
(n + 3 equations in φ, λ) from there, with λ the spring force. Each stage is a minimisation, so the
path follows the minimum-energy branch connected to the no-load pose. A result is accepted when its
KKT residual is small and every joint lies within π of φ0. Near a straight chain the tip equations
have a second, elbow-flipped solution close to this one, with a very different λ; a direct Newton
solve from (φ0, 0) finds it as often as not (measured on a 3-DoF test chain: 18 of 40 loads), which
is why the homotopy is used. The end point need not be a stable equilibrium of the chain under ŵ: a
3-DoF chain asked to reach a continuum tip pose that its stable configurations cannot reach still
has one configuration and wrench that do. A tip pose the chain cannot reach at all (for n = 3: the
wrist point p − l_3(cos, sin)(θ − φ_{n+1}) farther than l_1 + l_2 from the base) fails, and is
counted: Algorithm 2's 3-DoF catheter chain cannot reach 84 of 100 sampled catheter tip poses,
because its segments are the arcs of the straight member and the wrist of a bent one lies beyond
them (studies/alg1_vs_alg2.py). Chains with n < 3 cannot reach an arbitrary (x, y, θ)
and are refused.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from .symbolic import chain_functions

#: Spring stiffnesses μ of the homotopy (module notes), in units of k̄ per (L, L, 1 rad).
PENALTY_SCHEDULE = tuple(10.0 ** np.arange(-2, 9))
#: Accepted when the relative KKT residual is below this (torques and tip pose, see :func:`kkt_residual`).
RESIDUAL_TOL = 1e-9


@functools.cache
def _kkt(n: int):
    """(F, newton): F(z, p, par) = [K(φ−φ0) − J(φ)ᵀλ; p̂(φ) − p] with z = [φ, λ], and its Newton rootfinder."""
    z, p, par = ca.SX.sym("z", n + 3), ca.SX.sym("p", 3), ca.SX.sym("par", 3 * n + 2)
    fns = chain_functions(n)
    phi, lam = z[:n], z[n:]
    F = ca.vertcat(fns["residual"](phi, lam, par), fns["fk"](phi, par) - p)
    f = ca.Function("prb_tip_kkt", [z, p, par], [F], ["z", "p", "par"], ["F"])
    newton = ca.rootfinder("prb_tip_ik", "newton", f, {"error_on_fail": False, "abstol": 1e-14,
                                                       "abstolStep": 1e-15, "max_iter": 50,
                                                       "show_eval_warnings": False})
    return f, newton


@functools.cache
def _pulled(n: int):
    """Newton on the chain pulled by a tip spring: K(φ−φ0) − J(φ)ᵀg = 0, g = μ k̄ W (p − p̂(φ))."""
    phi, p, par, mu = ca.SX.sym("phi", n), ca.SX.sym("p", 3), ca.SX.sym("par", 3 * n + 2), ca.SX.sym("mu")
    fns = chain_functions(n)
    g = spring_force(fns["fk"](phi, par), p, par, mu, n)
    f = ca.Function("prb_tip_pulled", [phi, p, par, mu], [fns["residual"](phi, g, par)])
    return ca.rootfinder("prb_tip_pull", "newton", f, {"error_on_fail": False, "abstol": 1e-14,
                                                       "abstolStep": 1e-15, "max_iter": 50,
                                                       "show_eval_warnings": False})


def spring_force(tip, p, par, mu, n):
    """μ k̄ [(x − x̂)/L², (y − ŷ)/L², θ − θ̂]: the wrench of the homotopy's tip spring (CasADi or NumPy)."""
    l, k = par[:n], par[n:2 * n]
    kbar = (k[0] if n == 1 else sum(k[i] for i in range(n))) / n
    L = sum(l[i] for i in range(n)) + par[3 * n + 1]
    d = p - tip
    return ca.vertcat(d[0] / L**2, d[1] / L**2, d[2]) * (mu * kbar)


@functools.lru_cache(maxsize=16)
def _mapped(n: int, N: int):
    f, newton = _kkt(n)
    return f.map(N, "serial"), newton.map(N, "serial"), _pulled(n).map(N, "serial")


def kkt_residual(model, Z: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Relative KKT residual per load: max of ‖KΔφ − Jᵀλ‖∞/(max k·(1+‖Δφ‖∞) + ‖Jᵀλ‖∞) and the tip
    error ‖p̂ − p‖∞ / (chain length, 1 rad); inf where not finite."""
    n, N = model.dof, Z.shape[0]
    f = _mapped(n, N)[0]
    par = np.repeat(model.parameters[:, None], N, axis=1)
    F = np.asarray(f(Z.T, T.T, par))
    tau, _, _ = model.call("torque", Z[:, :n], Z[:, n:])
    with np.errstate(invalid="ignore"):
        scale = model.stiffness.max() * (1 + np.abs(Z[:, :n] - model.phi0).max(axis=1)) + np.abs(tau).max(axis=0)
        r_tau = np.abs(F[:n]).max(axis=0) / scale
        r_tip = np.maximum(np.abs(F[n:n + 2]).max(axis=0) / model.total_length, np.abs(F[n + 2]))
        out = np.maximum(r_tau, r_tip)
    return np.where(np.isfinite(out), out, np.inf)


def tip_inverse(model, tips) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-energy joint angles reaching each measured tip pose, and the wrench they imply.

    Parameters
    ----------
    model : PRBModel
        With n >= 3 joints.
    tips : array_like (N, 3)
        Measured tip poses (x, y, θ) (mm, mm, rad).

    Returns
    -------
    phi : ndarray (N, n)
    wrench : ndarray (N, 3)
        ŵ = λ = J⁺ᵀKΔφ (N, N, N·mm).
    ok : ndarray of bool (N,)
        KKT residual below :data:`RESIDUAL_TOL` and every joint within π of φ0 (module notes).

    Raises
    ------
    ValueError
        For n < 3 or tips that are not finite (N, 3).
    """
    n = model.dof
    if n < 3:
        raise ValueError(f"the tip-pose wrench estimate needs dof >= 3: a {n}-DoF chain cannot reach an arbitrary "
                         "tip pose (x, y, θ); use wrench_estimate='ik'")
    T = np.atleast_2d(np.asarray(tips, dtype=float))
    if T.ndim != 2 or T.shape[1] != 3 or not np.isfinite(T).all():
        raise ValueError(f"tips must be finite (N, 3) rows (x, y, θ), got shape {T.shape}")
    N = T.shape[0]
    _, newton, pulled = _mapped(n, N)
    par = np.repeat(model.parameters[:, None], N, axis=1)
    P = np.repeat(model.phi0[:, None], N, axis=1)
    for mu in PENALTY_SCHEDULE:
        P = np.asarray(pulled(P, T.T, par, mu))
    tips_now = model.tip(P.T)
    L = model.total_length
    lam = (T - tips_now) / np.array([L**2, L**2, 1.0]) * (PENALTY_SCHEDULE[-1] * model.stiffness.mean())
    Z = np.asarray(newton(np.vstack([P, lam.T]), T.T, par)).T
    near = (np.abs(Z[:, :n] - model.phi0) < np.pi).all(axis=1)
    ok = (kkt_residual(model, Z, T) <= RESIDUAL_TOL) & near
    return Z[:, :n], Z[:, n:], ok
