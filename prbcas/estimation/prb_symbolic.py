"""The PRB estimator's chain as CasADi symbols, for the frozen Function and its C code (:mod:`.export`).

The same formulas as the NumPy chain of :mod:`.prb_chain` (markers placed on the links with their
unloaded offsets, Eq. 5; the wrench as the least squares of Eq. 7), built only when a frozen function
is asked for: the estimates themselves never call CasADi.
"""

from __future__ import annotations

import casadi as ca

from ..planar.chain import chain_functions


def chain_points(chain, model, q):
    """p̂ as [x (m); y (m)] (SX) of a :class:`.prb_chain.MarkerChain` at q = [φ, c]."""
    n = model.dof
    theta = ca.cumsum(q[:n])
    c = q[n:]
    t = [ca.vertcat(ca.cos(theta[i]), ca.sin(theta[i])) for i in range(n)]
    joints = [ca.DM([model.base_length, 0.0])]
    for i in range(n - 1):
        joints.append(joints[-1] + c[i] * t[i])
    xs, ys = [], []
    for k in range(chain.m):
        if chain.on_base[k]:
            p = ca.DM([chain.base_x[k], 0.0])
        else:
            i = int(chain.link[k])
            e_par, e_perp = (float(v) for v in chain.offsets[k])
            normal = ca.vertcat(-t[i][1], t[i][0])
            p = joints[i] + (chain.frac[k] * c[i] + e_par) * t[i] + e_perp * normal
        xs.append(p[0])
        ys.append(p[1])
    return ca.vertcat(*xs, *ys)


def symbolic_functions(est) -> dict:
    """CasADi Functions of a :class:`.prb.PRBEstimator`: ``normal``, ``hessians``, ``residual``, ``wrench``
    and, with the markers at the joints, ``ik`` and ``sensitivity`` (dφ/dy of the inverse kinematics)."""
    model, chain = est.model, est.chain
    n, m = model.dof, est.point_s.size
    q = ca.SX.sym("q", 2 * n)
    y = ca.SX.sym("y", 2 * m)
    res = (y - chain_points(chain, model, q)) / ca.DM(est.sigma)
    A = ca.jacobian(res, q)
    grad = ca.gradient(0.5 * ca.dot(res, res), q)
    out = {
        "normal": ca.Function("prb_fit_normal", [q, y], [ca.mtimes(A.T, A), ca.mtimes(A.T, res)]),
        "hessians": ca.Function("prb_fit_hessians", [q, y], [ca.jacobian(grad, q), ca.jacobian(grad, y)]),
        "residual": ca.Function("prb_fit_residual", [q, y], [res]),
    }
    phi = ca.SX.sym("phi", n)
    J = chain_functions(n)["jacobian"](phi, model.parameters)
    torque = ca.DM(model.stiffness) * (phi - ca.DM(model.phi0))
    w = ca.solve(ca.mtimes(J, J.T), ca.mtimes(J, torque))  # least squares of Jᵀw = K(φ − φ0)
    out["wrench"] = ca.Function("prb_wrench", [phi], [w, ca.jacobian(w, phi), J])
    if est.at_joints:
        q_ik = _inverse_kinematics(model, y, m)
        out["ik"] = ca.Function("prb_inverse_kinematics", [y], [q_ik])
        out["sensitivity"] = ca.Function("prb_fit_sensitivity", [q, y], [ca.jacobian(q_ik[:n], y)])
    return out


def _inverse_kinematics(model, y, m):
    """[φ; chords] from markers at the link ends: θ̂_i = atan2 of chord i, φ_i = θ̂_i − θ̂_{i−1} (Eq. 10)."""
    xs = ca.vertcat(model.base_length, y[:m])
    ys = ca.vertcat(0, y[m:])
    dx, dy = xs[1:] - xs[:-1], ys[1:] - ys[:-1]
    theta = ca.atan2(dy, dx)
    d = theta[1:] - theta[:-1]
    phi = ca.vertcat(theta[0], ca.atan2(ca.sin(d), ca.cos(d)))  # relative angles, wrapped to (−π, π]
    return ca.vertcat(phi, ca.sqrt(dx**2 + dy**2))

