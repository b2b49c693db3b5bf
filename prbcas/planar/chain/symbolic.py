"""The PRB chain as CasADi symbols (paper Section III, Eq. 5-7): one set of Functions per DoF.

Joint i sits at the start of segment i (joint 1 at the base, after an optional rigid base segment of
length l0 that carries no joint, as the classic 3R models need). With the absolute segment angles
θ̂_j = φ1 + … + φj, the tip pose is (Eq. 5-6)

    x̂ = l0 + Σ l_j cos θ̂_j,   ŷ = Σ l_j sin θ̂_j,   θ̂_{n+1} = Σ_{i<=n} φ_i + φ_{n+1},

with φ_{n+1} the fixed tip offset. Everything is built once per DoF as CasADi SX with φ and the
parameters as symbols; the Jacobian J = ∂p̂/∂φ is CasADi's automatic derivative (exact), the joint
torques are τ = Jᵀw (Eq. 7) and the equilibrium under a tip wrench w is the stationary point of the
potential V(φ) = ½(φ − φ0)ᵀK(φ − φ0) − wᵀp̂(φ), i.e. K(φ − φ0) = J(φ)ᵀw.
"""

from __future__ import annotations

import functools

import casadi as ca

from ...core.options import ChainOptions


@functools.cache
def chain_functions(n: int) -> dict:
    """Symbolic chain of ``n`` joints: CasADi Functions shared by every model of that DoF.

    All take the parameter vector ``par = [l (n), k (n), φ0 (n), φ_{n+1}, l0]`` (length 3n + 2).

    Returns
    -------
    dict of casadi.Function
        ``fk(φ, par) → p̂`` (3), ``joints(φ, par) → 2×(n+2)`` (base, joints 1..n, tip),
        ``jacobian(φ, par) → J`` (3×n), ``torque(φ, w, par) → Jᵀw`` (n),
        ``residual(φ, w, par) → K(φ−φ0) − Jᵀw`` (n), ``energy(φ, w, par) → V``,
        ``residual_jacobian(φ, w, par) → ∂residual/∂φ`` (n×n).
    """
    phi = ca.SX.sym("phi", n)
    w = ca.SX.sym("w", 3)
    par = ca.SX.sym("par", 3 * n + 2)
    l, k, phi0 = par[0:n], par[n:2 * n], par[2 * n:3 * n]
    offset, l0 = par[3 * n], par[3 * n + 1]
    theta = ca.cumsum(phi)
    xs = ca.vertcat(0, l0, l0 + ca.cumsum(l * ca.cos(theta)))
    ys = ca.vertcat(0, 0, ca.cumsum(l * ca.sin(theta)))
    tip = ca.vertcat(xs[-1], ys[-1], theta[-1] + offset)
    J = ca.jacobian(tip, phi)
    tau = ca.mtimes(J.T, w)
    dphi = phi - phi0
    residual = k * dphi - tau
    V = 0.5 * ca.dot(k * dphi, dphi) - ca.dot(w, tip)
    fns = {
        "fk": ca.Function("prb_fk", [phi, par], [tip], ["phi", "par"], ["tip"]),
        "joints": ca.Function("prb_joints", [phi, par], [ca.horzcat(xs, ys).T], ["phi", "par"], ["xy"]),
        "jacobian": ca.Function("prb_jacobian", [phi, par], [J], ["phi", "par"], ["J"]),
        "torque": ca.Function("prb_torque", [phi, w, par], [tau], ["phi", "w", "par"], ["tau"]),
        "residual": ca.Function("prb_residual", [phi, w, par], [residual], ["phi", "w", "par"], ["r"]),
        "energy": ca.Function("prb_energy", [phi, w, par], [V], ["phi", "w", "par"], ["V"]),
        "residual_jacobian": ca.Function(
            "prb_residual_jacobian", [phi, w, par], [ca.jacobian(residual, phi)], ["phi", "w", "par"], ["dr"]
        ),
    }
    fns["stability"] = ca.Function("prb_stability", [phi, w, par], [_ldl_pivots(ca.jacobian(residual, phi))],
                                   ["phi", "w", "par"], ["pivots"])
    return fns


@functools.cache
def loaded_chain_functions(n: int) -> dict:
    """The chain under loads along the member in the lumped, exact per-link form g = [G_x (n), G_y (n), M (n), c0].

    Dead loads (tip wrench, point wrenches, distributed force) act on the chain only through these
    constant per-link loads (:mod:`prbcas.planar.chain.member_loads`; ``load_rows`` computes g), so
    ``residual(φ, g, par) → K(φ − φ0) − τ(φ; g)``, ``torque``, ``energy`` and ``residual_jacobian`` with
    this one extra input describe the chain under any such load; a tip wrench w alone is g = [fx·1, fy·1,
    m·e_n, fx·l0 + m·φ_{n+1}]. The tip-only Functions of :func:`chain_functions` are unchanged.
    """
    phi = ca.SX.sym("phi", n)
    g = ca.SX.sym("g", 3 * n + 1)
    par = ca.SX.sym("par", 3 * n + 2)
    l, k, phi0 = par[0:n], par[n:2 * n], par[2 * n:3 * n]
    gx, gy, m, c0 = g[0:n], g[n:2 * n], g[2 * n:3 * n], g[3 * n]
    theta = ca.cumsum(phi)
    work = ca.dot(l, gx * ca.cos(theta) + gy * ca.sin(theta)) + ca.dot(m, theta) + c0
    tau = ca.gradient(work, phi)
    dphi = phi - phi0
    residual = k * dphi - tau
    args, names = [phi, g, par], ["phi", "g", "par"]
    return {
        "torque": ca.Function("prb_load_torque", args, [tau], names, ["tau"]),
        "residual": ca.Function("prb_load_residual", args, [residual], names, ["r"]),
        "energy": ca.Function("prb_load_energy", args, [0.5 * ca.dot(k * dphi, dphi) - work], names, ["V"]),
        "residual_jacobian": ca.Function("prb_load_residual_jacobian", args, [ca.jacobian(residual, phi)], names,
                                         ["dr"]),
    }


@functools.cache
def chain_newton(n: int, options: ChainOptions | None = None) -> ca.Function:
    """CasADi's 'newton' rootfinder on the residual K(φ − φ0) − J(φ)ᵀw of an n-joint chain.

    ``newton(φ_guess, w, par) → φ``; cached per (n, options), so options always take effect.
    """
    options = options or ChainOptions()
    return ca.rootfinder("prb_equilibrium", "newton", chain_functions(n)["residual"],
                         {"error_on_fail": False, "abstol": options.abstol, "abstolStep": options.abstol_step,
                          "max_iter": options.max_iter})


def _ldl_pivots(A: ca.SX) -> ca.SX:
    """LDLᵀ pivots of the chain's potential Hessian A = K − ∂(Jᵀw)/∂φ, in O(n²) operations.

    The load part ∂²(w·p̂)/∂φ_i∂φ_k of a planar serial chain depends only on max(i, k) (a tip force
    acts on joints i..n through the same lever), so with V the upper-triangular matrix of ones,
    V⁻¹ A V⁻ᵀ = V⁻¹ K V⁻ᵀ − diag(·) is tridiagonal. A is positive definite exactly when the pivots of
    that tridiagonal matrix are all positive (Sylvester's law of inertia). A itself comes from
    CasADi's automatic derivatives; only its congruence is formed here.
    """
    n = A.shape[0]

    def a(i, k):
        return A[i, k] if i < n and k < n else 0

    diag = [a(i, i) - 2 * a(i + 1, i) + a(i + 1, i + 1) for i in range(n)]
    upper = [a(i, i + 1) - a(i + 1, i + 1) - a(i, i + 2) + a(i + 1, i + 2) for i in range(n - 1)]
    pivots = [diag[0]]
    for i in range(1, n):
        pivots.append(diag[i] - upper[i - 1] ** 2 / pivots[-1])
    return ca.vertcat(*pivots)
