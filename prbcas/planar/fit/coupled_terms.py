"""Algorithm 1's objectives (Eq. 8): per-load residuals and the two scaled objective terms.

For N loads w^q with continuum tip poses p^q and per-load joint angles φ^q, the two objectives of
Eq. (8), with squared norms, are

    E_f = (1/N) Σ_q ‖K(φ^q − φ^0) − J(φ^q)ᵀ w^q‖²    (N²·mm², the quantity Eq. 14 minimises)
    E_x = (1/N) Σ_q ‖p^q − p̂(φ^q)‖²                  (mm² and rad², mixed as in the paper)

and Algorithm 1 minimises their dimensionless forms, both mean squared relative errors per component:

    E_f* = E_f / (n · τ_ref²),   τ_ref = max_q (‖(f_x, f_y)^q‖·S + |m^q|)   (largest base moment)
    E_x* = (1/(3N)) Σ_q [((x − x̂)/S)² + ((y − ŷ)/S)² + ((θ − θ̂)/1 rad)²]

so ``weight = 1`` trades a 1 % joint-torque error (of τ_ref) against a 1 % tip-pose error (of S, or
of one radian) one for one. Neither objective alone defines a model: E_f vanishes whenever every
φ^q is the chain's own equilibrium, whatever l and k are, and E_x does not involve k at all.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from ..chain import PRBModel, chain_functions

#: Angle scale of E_x* (rad).
THETA_REF = 1.0


@functools.cache
def load_terms(n: int) -> ca.Function:
    """Scaled residuals of one load for an n-DoF chain (SX), the building block of the NLP.

    ``terms(phi, w, p, phi0, l, k, offset, scale) → (r, e)`` with ``scale = [τ_ref, S, θ_ref]``,
    ``r = (K(φ − φ0) − J(φ)ᵀw)/τ_ref`` (n) and ``e = [(x − x̂)/S, (y − ŷ)/S, (θ − θ̂)/θ_ref]`` (3),
    where p = [x, y, θ] is the continuum tip pose and p̂(φ) the chain's (Eq. 6).
    """
    phi, phi0, l, k = (ca.SX.sym(name, n) for name in ("phi", "phi0", "l", "k"))
    w, p, scale = ca.SX.sym("w", 3), ca.SX.sym("p", 3), ca.SX.sym("scale", 3)
    offset = ca.SX.sym("offset")
    fns = chain_functions(n)
    par = ca.vertcat(l, k, phi0, offset, 0)
    r = fns["residual"](phi, w, par) / scale[0]
    tip = fns["fk"](phi, par)
    e = ca.vertcat((p[0] - tip[0]) / scale[1], (p[1] - tip[1]) / scale[1], (p[2] - tip[2]) / scale[2])
    return ca.Function("coupled_load_terms", [phi, w, p, phi0, l, k, offset, scale], [r, e],
                       ["phi", "w", "p", "phi0", "l", "k", "offset", "scale"], ["r", "e"])


def torque_scale(wrenches: np.ndarray, S: float) -> float:
    """τ_ref = max_q (‖(f_x, f_y)^q‖·S + |m^q|) (N·mm), the largest base moment a load can apply."""
    W = np.asarray(wrenches, dtype=float)
    return float((np.hypot(W[:, 0], W[:, 1]) * S + np.abs(W[:, 2])).max())


def objectives(model: PRBModel, phi, wrenches, tips, S: float, tau_ref: float | None = None) -> dict:
    """E_f, E_x of Eq. (8) and their scaled forms for a model and per-load joint angles φ^q.

    Evaluates the same CasADi expressions the NLP of :func:`fit_prb_coupled` minimises, so it can
    score any model (for instance Algorithm 2's, with its own IK) on Algorithm 1's objectives.

    Parameters
    ----------
    model : PRBModel
        Without a rigid base segment (``base_length`` 0).
    phi : array_like (N, n)
        Joint angles φ^q per load.
    wrenches, tips : array_like (N, 3)
        Tip wrenches w^q and continuum tip poses p^q.
    S : float
        Member length (mm).
    tau_ref : float, optional
        Torque scale of E_f* (default :func:`torque_scale`).

    Returns
    -------
    dict
        ``E_f`` (N²·mm²), ``E_x`` (mm² + rad²), ``E_f_scaled``, ``E_x_scaled`` (dimensionless),
        ``E_x_position`` (mean squared tip position error, mm²), ``E_x_angle`` (rad²).
    """
    n = model.dof
    if model.base_length != 0:
        raise ValueError("objectives() needs a model without a rigid base segment (base_length 0)")
    P = np.atleast_2d(np.asarray(phi, dtype=float))
    W = np.atleast_2d(np.asarray(wrenches, dtype=float))
    T = np.atleast_2d(np.asarray(tips, dtype=float))
    N = P.shape[0]
    if P.shape != (N, n) or W.shape != (N, 3) or T.shape != (N, 3):
        raise ValueError(f"phi must be N×{n} and wrenches, tips N×3 for the same N; got {P.shape}, {W.shape}, "
                         f"{T.shape}")
    tau = torque_scale(W, S) if tau_ref is None else float(tau_ref)
    f = load_terms(n).map(N)
    R, E = f(P.T, W.T, T.T, model.phi0, model.lengths, model.stiffness, model.tip_offset, [tau, S, THETA_REF])
    R, E = np.asarray(R), np.asarray(E)
    ex_pos = float(((E[:2] * S) ** 2).sum() / N)
    ex_ang = float(((E[2] * THETA_REF) ** 2).sum() / N)
    return {
        "E_f": float((R**2).sum() * tau**2 / N),
        "E_x": ex_pos + ex_ang,
        "E_f_scaled": float((R**2).sum() / (N * n)),
        "E_x_scaled": float((E**2).sum() / (3 * N)),
        "E_x_position": ex_pos,
        "E_x_angle": ex_ang,
    }
