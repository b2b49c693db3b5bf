"""The equations the batch Newton engine solves: ∇Π_h(z; w) = 0 with its structured Hessian.

The stationarity conditions of the discrete energy of :mod:`prbcas.planar.collocation` (Eq. 3/9
transcribed by direct collocation) have the Jacobian

    ∇²Π_h(z; w) = H0 + Bᵀ diag(c(z; w)) B,    c_j = ω_j·(fx cos θ_j + fy sin θ_j),   θ = B z,

with H0 the constant strain-energy Hessian, B the map from nodal θ to θ at the Gauss points and ω_j
the quadrature weights; and ∇Π_h = B′ᵀ(ω·EI·(θ′ − κ0)) + Bᵀ(ω·(fx sin θ − fy cos θ)) − m·e_N.
:func:`newton_system` writes these out from the collocation's sparse operators (O(K) storage), checks
them against CasADi's automatic derivatives at a random point, and falls back on those derivatives
when they do not agree. :func:`components` turns the equations into the CasADi Functions the Newton
iteration of :mod:`prbcas.planar.newton_graph` is built from.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import casadi as ca
import numpy as np

from .collocation import Collocation
from .envelope_ldl import envelope_ldl
from .lagrange import load_hessian_operator


class NewtonSystem(NamedTuple):
    """Builders of the engine's equations for symbols z, w (SX or MX).

    ``grad(z, w)`` is ∇Π_h; ``grad_curv(z, w)`` is (∇Π_h, h) at one point, sharing θ and one
    sine-cosine pair per Gauss point, where h is what the Hessian needs of z (the load coefficients
    c, one per Gauss point, or with no structure all nonzeros of ∇²Π_h); ``assemble(h)`` is the
    sparse ∇²Π_h; ``final(z, w)`` is (∇Π_h, compression, gap) of a converged z (:func:`checks`);
    ``structured`` says whether the structure of the module notes is used.
    """

    grad: Callable
    grad_curv: Callable
    assemble: Callable
    final: Callable
    structured: bool


def newton_system(col: Collocation, g_scale: float) -> NewtonSystem:
    """The equations of ``col``, structured when the structure reproduces CasADi's derivatives.

    ``g_scale`` (N·mm, EI/S) sets the size of the test wrench of the check.
    """
    if col.theta_operator.shape == (col.quad_w.size, col.n_unknowns + 1):
        if col.layout is not None:  # loads along the member: a force per Gauss point
            from .newton_loads import loaded_structured_system

            system = loaded_structured_system(col)
        else:
            system = _structured_system(col)
        if _matches_derivatives(col, g_scale, system):
            return system
    return _derivative_system(col)


def _structured_system(col: Collocation) -> NewtonSystem:
    """∇Π_h, c and ∇²Π_h = H0 + Bᵀdiag(c)B written out from the collocation's operators."""
    n = col.n_unknowns
    Bd = col.theta_operator[:, 1:]  # sparse: one block per interval, O(K) storage
    omega = np.asarray(col.quad_w, dtype=float)
    Hsp = col.hessian.sparsity_out(0)
    H0_nz = np.asarray(col.hessian(np.zeros(n), np.zeros(3)).nonzeros())
    Md = load_hessian_operator(Bd, Hsp)
    e_N = np.zeros(n)
    e_N[-1] = 1.0
    # θ′ at the Gauss points from the nodal θ (the collocation's Lagrange basis), so that the
    # gradient is formed as the energy is, from the strain θ′ − κ0 (no cancellation in H0·z).
    dBd = col.dtheta_operator[:, 1:]
    stiff = omega * np.asarray(col.EI_quad, dtype=float)
    kappa = np.asarray(col.kappa_quad, dtype=float)

    # fx sin θ − fy cos θ = f sin(θ − ψ) and fx cos θ + fy sin θ = f cos(θ − ψ), f = |(fx, fy)|,
    # ψ = atan2(fy, fx): one trigonometric call per Gauss point and evaluation. θ and θ′ come
    # from one stacked operator [B; B′], and the gradient from its transpose (two sparse
    # products per gradient instead of four).
    stacked = ca.vertcat(Bd, dBd)
    stacked_T = stacked.T
    n_q = omega.size

    def shifted(zz, ww):  # f, θ − ψ and θ′ at the Gauss points
        f, psi = ca.norm_2(ww[:2]), ca.atan2(ww[1], ww[0])
        both = ca.mtimes(stacked, zz)
        return f, both[:n_q] - psi, both[n_q:]

    def grad_from(ww, f, dth, sin_t):
        return ca.mtimes(stacked_T, ca.vertcat((omega * f) * sin_t, stiff * (dth - kappa))) - ww[2] * e_N

    def grad(zz, ww):
        f, t, dth = shifted(zz, ww)
        return grad_from(ww, f, dth, ca.sin(t))

    def grad_curv(zz, ww):
        f, t, dth = shifted(zz, ww)
        return grad_from(ww, f, dth, ca.sin(t)), (omega * f) * ca.cos(t)

    def assemble(c):
        return type(c)(Hsp, H0_nz + ca.mtimes(Md, c))

    def final(zz, ww):  # cos θ, sin θ by rotating the gradient's pair: no second trigonometry
        f, t, dth = shifted(zz, ww)
        cos_t, sin_t = ca.cos(t), ca.sin(t)
        psi = ca.atan2(ww[1], ww[0])
        cos_th = cos_t * ca.cos(psi) - sin_t * ca.sin(psi)
        sin_th = sin_t * ca.cos(psi) + cos_t * ca.sin(psi)
        return (grad_from(ww, f, dth, sin_t), *checks(col, zz, ww, (omega * f) * cos_t, cos_th, sin_th))

    return NewtonSystem(grad, grad_curv, assemble, final, True)


def _matches_derivatives(col: Collocation, g_scale: float, system: NewtonSystem) -> bool:
    """Whether the structured gradient and Hessian reproduce CasADi's derivatives of the
    collocation's energy at a random point (to 1e-12 of the Hessian's scale)."""
    n = col.n_unknowns
    rng = np.random.default_rng(7)
    zt = col.z_unloaded + 0.3 * rng.standard_normal(n)
    wt = col.test_parameters(g_scale)
    fz, fw = ca.MX.sym("z", n), ca.MX.sym("w", col.n_params)
    g_b, c_b = system.grad_curv(fz, fw)
    f = ca.Function("check", [fz, fw], [system.grad(fz, fw), g_b, system.assemble(c_b)])
    g1, g1b, H1 = f(zt, wt)
    g2, H2 = col.gradient(zt, wt), col.hessian(zt, wt)
    scale = float(np.abs(np.asarray(H2.nonzeros())).max()) * (1.0 + np.abs(zt).max())
    err_g = max(float(np.abs(np.asarray(g - g2)).max()) for g in (g1, g1b))
    err_H = float(np.abs(np.asarray(ca.DM(H1 - H2).nonzeros())).max())
    return err_g <= 1e-12 * scale and err_H <= 1e-12 * scale


def _derivative_system(col: Collocation) -> NewtonSystem:
    """The collocation's own AD gradient and Hessian (h = all nonzeros of ∇²Π_h)."""
    Hsp = col.hessian.sparsity_out(0)
    return NewtonSystem(col.gradient, lambda zz, ww: (col.gradient(zz, ww), col.hessian(zz, ww).nonzeros()),
                        lambda h: type(h)(Hsp, h), lambda zz, ww: (col.gradient(zz, ww), *checks(col, zz, ww)),
                        False)


def checks(col: Collocation, zz, ww, c=None, cos_t=None, sin_t=None):
    """What the a-posteriori checks need of a converged z (SX or MX): the compression max(−c_j),
    c_j = ω_j (fx cos θ_j + fy sin θ_j) of :meth:`Collocation.unstable`, and the tip gap between
    the d-point and the finer Gauss rule of :meth:`Collocation.resolution_gap` (c and cos θ,
    sin θ at the Gauss points are computed here unless given)."""
    theta_full = ca.vertcat(0, zz)
    omega = ca.DM(col.quad_w)
    if cos_t is None:
        th = ca.mtimes(col.theta_operator, theta_full)
        cos_t, sin_t = ca.cos(th), ca.sin(th)
        c = omega * (ww[0] * cos_t + ww[1] * sin_t)
    compression = ca.mmax(-c)
    th_hi = ca.mtimes(col.check_operator, theta_full)
    w_hi = ca.DM(col.check_weights)
    gap = ca.fmax(ca.fabs(ca.dot(omega, cos_t) - ca.dot(w_hi, ca.cos(th_hi))),
                  ca.fabs(ca.dot(omega, sin_t) - ca.dot(w_hi, ca.sin(th_hi))))
    return compression, gap


def components(system: NewtonSystem, n: int, inner=ca.SX, n_w: int = 3) -> dict[str, ca.Function]:
    """The Functions the Newton iteration is built from, with symbols of type ``inner``.

    ``ca.MX`` gives sparse matrix products (best in the virtual machine), ``ca.SX`` scalar
    straight-line code with common subexpressions merged (about twice as fast once compiled to
    C). Keys: ``gradient`` (z, w) → ∇Π_h; ``gradient_curv`` (z, w) → (∇Π_h, h); ``final``
    (z, w) → (∇Π_h, compression, gap); ``factor`` h → F, the factorisation of ∇²Π_h assembled
    from h (SX: the envelope LDLᵀ factors; MX: the nonzeros of ∇²Π_h, factorised by each solve
    with CasADi's sparse 'ldl'); ``solve`` (F, g) → ∇²Π_h⁻¹ g. ``n_w`` is the length of the load's
    parameter vector (3 for a tip wrench).
    """
    zi, wi = inner.sym("z", n), inner.sym("w", n_w)
    g_i, h_i = system.grad_curv(zi, wi)
    h_i = ca.vertcat(*h_i) if isinstance(h_i, list) else h_i
    final_out = list(system.final(zi, wi))
    if inner is ca.SX:
        g_i, h_i = ca.cse(g_i), ca.cse(h_i)
        final_out = [ca.cse(e) for e in final_out]
    hs = inner.sym("h", h_i.numel())
    H_of = system.assemble(hs)
    if inner is ca.SX:
        factor_H, solve_F = envelope_ldl(H_of.sparsity())
        factor = ca.Function("prbcas_factor", [hs], [ca.cse(factor_H(H_of))])
    else:
        factor = ca.Function("prbcas_factor", [hs], [H_of.nz[:]])
        Fm, gm = ca.MX.sym("F", H_of.nnz()), ca.MX.sym("g", n)
        solve_F = ca.Function("prbcas_solve", [Fm, gm], [ca.solve(ca.MX(H_of.sparsity(), Fm), gm, "ldl")])
    return {"gradient": ca.Function("prbcas_gradient", [zi, wi], [system.grad(zi, wi)]),
            "gradient_curv": ca.Function("prbcas_gradient_curv", [zi, wi], [g_i, h_i]),
            "final": ca.Function("prbcas_final", [zi, wi], final_out),
            "factor": factor, "solve": solve_F}
