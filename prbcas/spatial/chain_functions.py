"""CasADi Functions of the spatial PRB chain (kinematics, Jacobian, torques, residual) and its Newton solve.

The chain and its equations are in :mod:`prbcas.spatial.chain` (module notes); this module builds them
once per number of joints n.
"""

from __future__ import annotations

import functools

import casadi as ca

from ..core.options import ChainOptions
from .rotations import BASE_FRAME, exp_so3, skew, vee


@functools.cache
def spatial_chain_functions(n: int) -> dict:
    """CasADi Functions of the n-joint spatial chain, parameters ``par = [l (n), k (3n), φ0 (3n), φ_{n+1} (3)]``.

    Returns
    -------
    dict of casadi.Function
        ``fk(φ, par) → [p̂ (3); vec(R̂) (9, column-major)]``, ``points(φ, par) → 3×(n+1)``,
        ``jacobian(φ, par) → J (6×3n)``, ``torque(φ, w, par) → Jᵀw``, ``residual(φ, w, par)``,
        ``residual_jacobian(φ, w, par) → A (3n×3n)``. The Newton rootfinder on the residual is
        :func:`spatial_chain_newton` (its settings are options).
    """
    phi = ca.SX.sym("phi", 3 * n)
    w = ca.SX.sym("w", 6)
    par = ca.SX.sym("par", 7 * n + 3)
    l, k, phi0, off = par[0:n], par[n:4 * n], par[4 * n:7 * n], par[7 * n:7 * n + 3]
    F = ca.DM(BASE_FRAME)
    p = ca.DM.zeros(3)
    pts = [p]
    for i in range(n):
        F = ca.mtimes(F, exp_so3(phi[3 * i:3 * i + 3]))
        p = p + l[i] * F[:, 2]
        pts.append(p)
    R = ca.mtimes(F, exp_so3(off))
    vecR = ca.reshape(R, 9, 1)
    dR = ca.jacobian(vecR, phi)
    Jw = ca.horzcat(*[vee(ca.mtimes(ca.reshape(dR[:, j], 3, 3), R.T)) for j in range(3 * n)])
    J = ca.vertcat(ca.jacobian(p, phi), Jw)
    # τ = Jᵀw as one reverse-mode gradient (O(n) operations, and A = ∂r/∂φ stays small): the
    # moment's share M·ω_j equals ∂/∂φ_j of −½ tr(R_cᵀ M̂ R(φ)) with R_c frozen at R(φ).
    R_frozen = ca.SX.sym("R_frozen", 3, 3)
    work = ca.dot(w[0:3], p) - 0.5 * ca.trace(ca.mtimes(R_frozen.T, ca.mtimes(skew(w[3:6]), R)))
    tau = ca.substitute(ca.gradient(work, phi), R_frozen, R)
    r = k * (phi - phi0) - tau
    A = ca.jacobian(r, phi)
    f = {
        "fk": ca.Function("sprb_fk", [phi, par], [ca.vertcat(p, vecR)], ["phi", "par"], ["pose"]),
        "points": ca.Function("sprb_points", [phi, par], [ca.horzcat(*pts)], ["phi", "par"], ["points"]),
        "jacobian": ca.Function("sprb_jacobian", [phi, par], [J], ["phi", "par"], ["J"]),
        "torque": ca.Function("sprb_torque", [phi, w, par], [tau], ["phi", "w", "par"], ["tau"]),
        "residual": ca.Function("sprb_residual", [phi, w, par], [r], ["phi", "w", "par"], ["r"]),
        "residual_jacobian": ca.Function("sprb_residual_jacobian", [phi, w, par], [A], ["phi", "w", "par"], ["A"]),
    }
    return f


@functools.lru_cache(maxsize=64)
def spatial_chain_newton(n: int, options: ChainOptions) -> ca.Function:
    """CasADi 'newton' rootfinder (φ guess, w, par) → φ on K(φ − φ0) = J(φ)ᵀw, per (n, options)."""
    return ca.rootfinder("sprb_equilibrium", "newton", spatial_chain_functions(n)["residual"],
                         {"error_on_fail": False, "abstol": options.abstol, "abstolStep": options.abstol_step,
                          "max_iter": options.max_iter})


__all__ = ["spatial_chain_functions", "spatial_chain_newton"]
