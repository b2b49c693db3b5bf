"""Independent reference for the spatial rod: SciPy shooting on the Cosserat ODEs (the benchmarks' copy of
``tests/spatial_references.py``, so that no benchmark imports from the tests).

State y = (p, R (row-major 3×3), m) with m the internal moment in the base frame; n ≡ F (dead
force). p′ = R e3, R′ = R û, u = K⁻¹ Rᵀ m + u0, m′ = −(R e3) × F, from p(0) = 0, R(0) = [y z x];
the unknown m(0) is found by a root solve of m(S) − M = 0. Nothing of prbcas's discretisation is
used (rotation matrices, not quaternions; an adaptive Runge-Kutta integrator, not collocation).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import root

R_BASE = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def shoot(S, stiffness, curvature, wrench, rtol=1e-12, atol=1e-13, guess=None):
    """Tip position, tip rotation and the root solve's report for a clamped rod under a dead wrench.

    Parameters
    ----------
    S : float
    stiffness, curvature : callables s → (3,) arrays: diag K and u0 in the material frame.
    wrench : (6,) [F, M] in the base frame.
    guess : (3,), optional
        Starting m(0) (e.g. the previous load's, in a sweep); default a rigid estimate.

    Returns
    -------
    p(S), R(S), and the ``scipy.optimize.root`` result (its ``x`` is m(0)).
    """
    F, M = np.asarray(wrench[:3], float), np.asarray(wrench[3:], float)

    def rhs(s, y):
        R = y[3:12].reshape(3, 3)
        m = y[12:15]
        u = R.T @ m / stiffness(s) + curvature(s)
        U = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
        d3 = R[:, 2]
        return np.concatenate([d3, (R @ U).ravel(), -np.cross(d3, F)])

    def integrate(m0):
        y0 = np.concatenate([np.zeros(3), R_BASE.ravel(), m0])
        return solve_ivp(rhs, (0.0, S), y0, method="DOP853", rtol=rtol, atol=atol)

    def residual(m0):
        return integrate(m0).y[12:15, -1] - M

    # starting guess: the moment of the loads about the straight rod's base (a rigid estimate)
    if guess is None:
        guess = M + np.cross(np.array([S, 0.0, 0.0]), F)
    sol = root(residual, guess, method="hybr", options={"xtol": 1e-13})
    y = integrate(sol.x).y[:, -1]
    return y[0:3], y[3:12].reshape(3, 3), sol
