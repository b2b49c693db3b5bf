"""The Newton engine's equations under loads along the member: a force per Gauss point.

For the energy of :mod:`prbcas.planar.collocation_loads` the structure of
:mod:`prbcas.planar.newton_system` carries over with the internal force n_ext,q = A_q p at each
Gauss point in place of the one tip force:

    ∇Π_h = B′ᵀ(ω·EI·(θ′ − κ0)) + Bᵀ(ω·(n_x sin θ − n_y cos θ)) − E p,
    ∇²Π_h = H0 + Bᵀ diag(c) B,   c_q = ω_q (n_x,q cos θ_q + n_y,q sin θ_q),

with E the map of the point and tip moments to their nodes (:attr:`LoadedCollocation.moment_map`).
:func:`prbcas.planar.newton_system.newton_system` checks it against CasADi's derivatives as it does
the tip-load structure.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .lagrange import load_hessian_operator
from .newton_system import NewtonSystem, checks


def loaded_structured_system(col) -> NewtonSystem:
    """∇Π_h, c and ∇²Π_h = H0 + Bᵀdiag(c)B of a :class:`~prbcas.planar.collocation_loads.LoadedCollocation`."""
    n = col.n_unknowns
    Bd, dBd = col.theta_operator[:, 1:], col.dtheta_operator[:, 1:]
    omega = np.asarray(col.quad_w, dtype=float)
    Hsp = col.hessian.sparsity_out(0)
    H0_nz = np.asarray(col.hessian(np.zeros(n), np.zeros(col.n_params)).nonzeros())
    Md = load_hessian_operator(Bd, Hsp)
    stiff = omega * np.asarray(col.EI_quad, dtype=float)
    kappa = np.asarray(col.kappa_quad, dtype=float)
    Ax, Ay = ca.DM(col.force_x), ca.DM(col.force_y)
    Em = ca.sparsify(ca.DM(col.moment_map[1:]))
    stacked = ca.vertcat(Bd, dBd)
    stacked_T = stacked.T
    n_q = omega.size

    def parts(zz, ww):  # θ, θ′, n_x, n_y at the Gauss points
        both = ca.mtimes(stacked, zz)
        return both[:n_q], both[n_q:], ca.mtimes(Ax, ww), ca.mtimes(Ay, ww)

    def grad_from(ww, dth, nx, ny, cos_t, sin_t):
        load = omega * (nx * sin_t - ny * cos_t)
        return ca.mtimes(stacked_T, ca.vertcat(load, stiff * (dth - kappa))) - ca.mtimes(Em, ww)

    def grad(zz, ww):
        th, dth, nx, ny = parts(zz, ww)
        return grad_from(ww, dth, nx, ny, ca.cos(th), ca.sin(th))

    def grad_curv(zz, ww):
        th, dth, nx, ny = parts(zz, ww)
        cos_t, sin_t = ca.cos(th), ca.sin(th)
        return grad_from(ww, dth, nx, ny, cos_t, sin_t), omega * (nx * cos_t + ny * sin_t)

    def assemble(c):
        return type(c)(Hsp, H0_nz + ca.mtimes(Md, c))

    def final(zz, ww):
        th, dth, nx, ny = parts(zz, ww)
        cos_t, sin_t = ca.cos(th), ca.sin(th)
        c = omega * (nx * cos_t + ny * sin_t)
        return (grad_from(ww, dth, nx, ny, cos_t, sin_t), *checks(col, zz, ww, c, cos_t, sin_t))

    return NewtonSystem(grad, grad_curv, assemble, final, True)
