"""The spatial PRB chain's Functions as loops over links: generated code and compile time O(n).

:func:`prbcas.spatial.chain_functions.spatial_chain_functions` builds the chain in CasADi SX, one
expression graph per n with every link written out and the Jacobian by automatic differentiation;
its generated C grows faster than n (915 kB and 1 min 49 s of ``gcc -O2`` at n = 10). The export
(:mod:`prbcas.spatial.export`) uses these Functions instead: small per-link SX Functions, written once,
composed in MX by CasADi's ``mapaccum`` (the forward recursion) and ``map`` (per-link blocks), so the
C code holds each link body once and a loop (or a call per link) over them.

The recursion, with x_i = [vec(F_i); p_i] (F_0 = the clamp frame, p_0 = 0; module notes of
:mod:`prbcas.spatial.chain`):

    F_i = F_{i−1} exp(φ̂_i),  p_i = p_{i−1} + l_i F_i e3,  R̂ = F_n exp(φ̂_{n+1}).

Joint i turns everything beyond p_{i−1} with base-frame angular velocity ω = F_i J_r(φ_i) φ̇_i (J_r the
right Jacobian of SO(3)), so the 6 × 3 block of the Jacobian is J_i = [(p_{i−1} − p̂)^ Ω_i; Ω_i],
Ω_i = F_i J_r(φ_i), and the joint torque (Eq. 7) is τ_i = J_iᵀw = Ω_iᵀ(M + (p̂ − p_{i−1}) × F): O(n)
operations in all (the SX graph's Jacobian costs O(n²)).
"""

from __future__ import annotations

import functools

import casadi as ca

from .rotations import BASE_FRAME, exp_so3, skew


def right_jacobian_sx(phi):
    """J_r(φ) = I − b φ̂ + c φ̂², b = (1 − cos t)/t² = ½ (sin(t/2)/(t/2))², c = (t − sin t)/t³ (series below t = 0.1)."""
    t2 = ca.dot(phi, phi)
    t = ca.sqrt(t2 + 1e-300)
    h = 0.5 * t
    sinc_h = ca.if_else(t2 < 1e-8, 1 - t2 / 24, ca.sin(h) / h)
    b = 0.5 * sinc_h * sinc_h
    series = 1 / 6 - t2 / 120 + t2**2 / 5040 - t2**3 / 362880 + t2**4 / 39916800
    c = ca.if_else(t2 < 1e-2, series, (t - ca.sin(t)) / (t2 * t + 1e-300))
    P = skew(phi)
    return ca.DM.eye(3) - b * P + c * ca.mtimes(P, P)


@functools.cache
def _links():
    """The per-link SX Functions: the recursion step and the Jacobian block."""
    x, phi, l = ca.SX.sym("x", 12), ca.SX.sym("phi", 3), ca.SX.sym("l")
    F = ca.mtimes(ca.reshape(x[0:9], 3, 3), exp_so3(phi))
    step = ca.Function("sprb_link", [x, phi, l], [ca.vertcat(ca.reshape(F, 9, 1), x[9:12] + l * F[:, 2])],
                       ["x", "phi", "l"], ["x_next"])
    vecF, p_prev, p_tip = ca.SX.sym("F", 9), ca.SX.sym("p_prev", 3), ca.SX.sym("p_tip", 3)
    Omega = ca.mtimes(ca.reshape(vecF, 3, 3), right_jacobian_sx(phi))
    block = ca.vertcat(ca.mtimes(skew(p_prev - p_tip), Omega), Omega)
    jac = ca.Function("sprb_link_jacobian", [vecF, phi, p_prev, p_tip], [block], ["F", "phi", "p_prev", "p_tip"],
                      ["J"])
    return step, jac


@functools.cache
def spatial_chain_loops(n: int) -> dict:
    """MX Functions of the n-joint chain built as loops over links (module notes), the signatures of
    :func:`prbcas.spatial.chain_functions.spatial_chain_functions`: ``fk(φ, par)``, ``jacobian(φ, par)``,
    ``torque(φ, w, par)``, ``residual(φ, w, par)``, parameters ``par = [l (n), k (3n), φ0 (3n), φ_{n+1} (3)]``."""
    step, jac = _links()
    phi, w, par = ca.MX.sym("phi", 3 * n), ca.MX.sym("w", 6), ca.MX.sym("par", 7 * n + 3)
    l, k, phi0, off = par[0:n], par[n:4 * n], par[4 * n:7 * n], par[7 * n:7 * n + 3]
    Phi = ca.reshape(phi, 3, n)
    x0 = ca.DM.zeros(12)
    x0[0:9] = ca.reshape(ca.DM(BASE_FRAME), 9, 1)
    X = step.mapaccum("sprb_forward", n)(x0, Phi, l.T)  # 12 × n: x_1 … x_n
    p_tip = X[9:12, n - 1]
    R = ca.mtimes(ca.reshape(X[0:9, n - 1], 3, 3), exp_so3(off))
    P_prev = ca.horzcat(ca.DM.zeros(3), X[9:12, 0:n - 1])
    J = jac.map("sprb_jacobian_blocks", "serial", n, [3], [])(X[0:9, :], Phi, P_prev, p_tip)  # 6 × 3n
    tau = ca.mtimes(J.T, w)
    r = k * (phi - phi0) - tau
    return {
        "fk": ca.Function("sprb_fk", [phi, par], [ca.vertcat(p_tip, ca.reshape(R, 9, 1))], ["phi", "par"], ["pose"]),
        "jacobian": ca.Function("sprb_jacobian", [phi, par], [J], ["phi", "par"], ["J"]),
        "torque": ca.Function("sprb_torque", [phi, w, par], [tau], ["phi", "w", "par"], ["tau"]),
        "residual": ca.Function("sprb_residual", [phi, w, par], [r], ["phi", "w", "par"], ["r"]),
    }


__all__ = ["spatial_chain_loops", "right_jacobian_sx"]
