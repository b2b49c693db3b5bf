"""An independent reference for the contact estimator's tests: the planar elastica with point forces by
scipy shooting (solve_ivp, DOP853, on the pieces between the contacts; the base moment by a root finder).

EI θ′ = m, m′ = −(cos θ n_y − sin θ n_x), x′ = cos θ, y′ = sin θ, θ(0) = 0, m(S) = m_tip, with the
internal force n(s) = F + Σ_{s_c > s} f_c + q (S − s) of dead loads in the base frame.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq


def _internal(s, arcs, forces, F, q, S):
    n = np.array(F, float) + np.asarray(q, float) * (S - s)
    for a, f in zip(arcs, forces):
        if a > s:
            n = n + f
    return n


def shoot(S, EI, arcs, forces, tip=(0.0, 0.0, 0.0), q=(0.0, 0.0), rtol=1e-13):
    """A callable s ↦ (x, y, θ, κ) of the equilibrium (arrays for an array s)."""
    arcs = np.asarray(arcs, float)
    forces = np.asarray(forces, float).reshape(-1, 2)
    order = np.argsort(arcs)
    arcs, forces = arcs[order], forces[order]
    cuts = np.r_[0.0, arcs[arcs < S], S]

    def integrate(m0, dense=False):
        y0, pieces = np.array([0.0, 0.0, 0.0, m0]), []
        for a, b in zip(cuts[:-1], cuts[1:]):
            mid = 0.5 * (a + b)
            nx, ny = _internal(mid, arcs, forces, tip[:2], (0.0, 0.0), S)

            def rhs(s, y, nx=nx, ny=ny):
                qx, qy = q[0] * (S - s), q[1] * (S - s)
                return [np.cos(y[2]), np.sin(y[2]), y[3] / EI,
                        -(np.cos(y[2]) * (ny + qy) - np.sin(y[2]) * (nx + qx))]

            sol = solve_ivp(rhs, (a, b), y0, method="DOP853", rtol=rtol, atol=1e-14 * max(1.0, S), dense_output=dense)
            pieces.append((a, b, sol))
            y0 = sol.y[:, -1]
        return y0, pieces

    def miss(m0):
        return integrate(m0)[0][3] - tip[2]

    m_lin = tip[2] + tip[1] * S + sum(f[1] * a for a, f in zip(arcs, forces)) + q[1] * S**2 / 2
    span = 2.0 * abs(m_lin) + 0.5 * EI / S
    m0 = brentq(miss, m_lin - span, m_lin + span, xtol=1e-15 * EI / S, rtol=1e-15, maxiter=200)
    _, pieces = integrate(m0, dense=True)

    def at(s):
        s = np.atleast_1d(np.asarray(s, float))
        out = np.zeros((s.size, 4))
        for i, si in enumerate(s):
            for a, b, sol in pieces:
                if a <= si <= b:
                    out[i] = sol.sol(si)
                    break
        out[:, 3] /= EI
        return out

    return at
