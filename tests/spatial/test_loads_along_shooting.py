"""Spatial rod with loads along it against an independent large-deflection shooting solution (scipy).

The reference integrates the Kirchhoff rod's equations in rotation-matrix form,

    p′ = R e3,  R′ = R û,  m′ = −p′ × n(s),  u = K⁻¹ Rᵀ m + u0,

with solve_ivp (DOP853, rtol 1e-12) piecewise between the load arcs, the internal force written out by
hand from the loads (n(s) = F + Σ_{s_j > s} f_j + ∫_s^S q, the integral of a linear q in closed form),
the moment jumping by −m_j at each s_j, and the base moment m(0) found by scipy.optimize.root so that
m(S) = M. Nothing of prbcas is used but the Rod for K and u0. The tolerance 1e-6·S (position) and 1e-6
(frame entries) is the issue's; the integrator's own error is ~1e-10·S.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import root

from prbcas import Mesh
from prbcas.spatial import Rod, solve_rod

BASE = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # d1 = +y, d2 = +z, d3 = +x


def hat(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def internal_force(s, S, tip, points, q0, q1):
    """n(s) for a tip force, point forces [(s_j, f_j)] and q(σ) = q0 + q1 σ (N/mm)."""
    n = np.asarray(tip[:3], float) + q0 * (S - s) + q1 * (S * S - s * s) / 2.0
    for sj, w in points:
        if sj > s:
            n = n + np.asarray(w[:3], float)
    return n


def shoot(rod: Rod, tip, points, q0=(0.0, 0.0, 0.0), q1=(0.0, 0.0, 0.0)):
    """(tip position, tip frame) of the rod by shooting on m(0)."""
    S = rod.length
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    arcs = sorted({0.0, S, *[sj for sj, _ in points]})

    def rhs(s, y):
        R, m = y[3:12].reshape(3, 3), y[12:15]
        k = rod.stiffness([s])[0]
        u = (R.T @ m) / k + rod.curvature([s])[0]
        n = internal_force(s, S, tip, points, q0, q1)
        dp = R[:, 2]
        return np.concatenate([dp, (R @ hat(u)).ravel(), -np.cross(dp, n)])

    def run(m0):
        y = np.concatenate([np.zeros(3), BASE.ravel(), m0])
        for a, b in zip(arcs[:-1], arcs[1:]):
            y = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
            jump = sum((np.asarray(w[3:6], float) for sj, w in points if sj == b and b < S), np.zeros(3))
            y[12:15] -= jump
        return y

    m_tip = np.asarray(tip[3:6], float) + sum((np.asarray(w[3:6], float) for sj, w in points if sj == S),
                                              np.zeros(3))
    guess = m_tip + sum((np.cross([sj, 0, 0], w[:3]) + w[3:6] for sj, w in points), np.zeros(3))
    guess = guess + np.cross([S, 0, 0], tip[:3])
    sol = root(lambda m0: run(m0)[12:15] - m_tip, guess, method="hybr", options={"xtol": 1e-13})
    assert sol.success, sol.message
    y = run(sol.x)
    return y[0:3], y[3:12].reshape(3, 3)


ROD_CASES = {
    "ctr": Rod.ctr_inner_tube(),
    "straight anisotropic": Rod(30.0, (60.0, 120.0), 50.0),
    "pretwisted curved": Rod(25.0, 80.0, 60.0, curvature=(0.01, 0.03, 0.05)),
}


@pytest.mark.parametrize("name", sorted(ROD_CASES))
def test_point_and_distributed_loads_match_shooting(name):
    """Several out-of-plane point wrenches and a linear distributed force, large deflection."""
    rod = ROD_CASES[name]
    S = rod.length
    tip = np.array([0.01, -0.02, 0.03, 0.05, -0.02, 0.04])
    points = [(0.3 * S, np.array([0.0, 0.05, -0.04, 0.1, 0.0, -0.05])),
              (0.55 * S, np.array([-0.02, 0.0, 0.06, 0.0, 0.08, 0.0])),
              (0.8 * S, np.array([0.03, -0.03, 0.0, -0.06, 0.0, 0.1]))]
    q0, q1 = np.array([0.0, -0.002, 0.003]), np.array([0.0001, 0.0, -0.0001])
    dist = (f"{q0[0]} + {q1[0]}*s", f"{q0[1]} + {q1[1]}*s", f"{q0[2]} + {q1[2]}*s")
    sol = solve_rod(rod, tip, solver="newton", point_loads=[(s, *w) for s, w in points], distributed=dist)
    assert sol.success, sol.message
    p_ref, R_ref = shoot(rod, tip, points, q0, q1)
    p_unloaded, _ = shoot(rod, np.zeros(6), [])
    assert np.linalg.norm(p_ref - p_unloaded) > 0.15 * S  # large deflection from the unloaded tip
    assert abs(p_ref[2]) > 0.05 * S  # out of plane
    assert np.abs(sol.tip_position - p_ref).max() <= 1e-6 * S
    assert np.abs(sol.tip_rotation - R_ref).max() <= 1e-6


def test_point_load_at_the_tip_and_numbers_as_distributed():
    """A point wrench at s = S adds to the tip wrench; numbers as distributed components."""
    rod = ROD_CASES["ctr"]
    S = rod.length
    tip = np.array([0.0, 0.02, -0.01, 0.0, 0.03, 0.0])
    points = [(S, np.array([0.01, 0.0, 0.02, 0.02, 0.0, -0.01])), (0.5 * S, np.array([0.0, 0.0, 0.05, 0, 0, 0]))]
    q0 = np.array([0.001, 0.0, -0.002])
    sol = solve_rod(rod, tip, solver="ipopt", point_loads=[(s, *w) for s, w in points], distributed=tuple(q0))
    assert sol.success, sol.message
    p_ref, R_ref = shoot(rod, tip, points, q0)
    assert np.abs(sol.tip_position - p_ref).max() <= 1e-6 * S
    assert np.abs(sol.tip_rotation - R_ref).max() <= 1e-6


def test_internal_moment_and_shape_along_the_rod():
    """The moment state jumps by the point moment at its arc; the base moment matches the statics."""
    rod = Rod(20.0, 100.0, 80.0)
    mz = 0.5
    sol = solve_rod(rod, np.zeros(6), solver="newton", point_loads=[(8.0, 0, 0, 0, 0, 0, mz)],
                    mesh=Mesh(intervals=8))
    assert sol.success, sol.message
    m = sol.moment([0.0, 7.9, 8.0, 8.1, 20.0])
    # a pure moment: m = (0, 0, mz) on [0, 8), 0 beyond; at the arc itself m(8⁺), as n(s_j) leaves f_j out
    np.testing.assert_allclose(m[:2], [[0, 0, mz]] * 2, atol=1e-10)
    np.testing.assert_allclose(m[2:], np.zeros((3, 3)), atol=1e-10)
    # constant curvature mz/EI up to 8 mm: an arc of radius EI/mz, then straight
    r, a = 100.0 / mz, 8.0 / (100.0 / mz)
    p8 = np.array([r * np.sin(a), r * (1 - np.cos(a)), 0.0])
    np.testing.assert_allclose(sol.shape([8.0])[0], p8, atol=1e-9)
    np.testing.assert_allclose(sol.tip_position, p8 + 12.0 * np.array([np.cos(a), np.sin(a), 0.0]), atol=1e-9)
