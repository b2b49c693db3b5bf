"""Point contacts of the planar continuum against an independent shooting solution.

The reference (:func:`shoot_contact`) integrates the strong form of the elastica, Eq. (1)-(3), from
the clamped base with ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-12), the internal force being
n = F + f before the contact arc and F after it, f = λ(cos φ, sin φ) the contact force. Its
unknowns (m(0), s_c, λ, φ) are found by ``scipy.optimize.fsolve`` from the conditions: r(s_c) on the
obstacle (r(s_c) = c + R(cos φ, sin φ): the contact point of a disc of radius R whose normal carries
the force), the force normal to the tangent (φ = θ(s_c) − π/2 here: the obstacle is above the member
and pushes it down), and m(S) = m_tip. A tip contact against a wall y = y_w has unknowns (m(0), λ) and
conditions y(S) = y_w, m(S) = m_tip. It shares nothing with the contact solve (an energy
minimisation under constraints, then root finding on the collocation). Tolerances are the issue's:
1e-6·S in the tip, 1e-5 (relative) in the contact arc and force.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

import prbcas
from prbcas.obstacles import Circle, Point, Wall

EI, S = prbcas.Beam.catheter().EI(0.0), 50.0


def _integrate(m0, F, f, s_c):
    """[θ, m, x, y] at s_c (before the jump of n) and at S."""
    def rhs(n):
        return lambda s, y: [y[1] / EI, n[0] * np.sin(y[0]) - n[1] * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])]

    y0 = np.array([0.0, m0, 0.0, 0.0])
    a = solve_ivp(rhs(F + f), (0.0, s_c), y0, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
    if s_c >= S:
        return a, a
    b = solve_ivp(rhs(F), (s_c, S), a, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
    return a, b


def shoot_contact(wrench, center, radius, guess):
    """(s_c, force (2,), tip [x, y, θ]) of a span contact with the disc (``center``, ``radius``) above."""
    F, m_tip = np.asarray(wrench[:2], dtype=float), wrench[2]
    c = np.asarray(center, dtype=float)

    def eqs(u):
        m0, s_c, lam, phi = u
        f = lam * np.array([np.cos(phi), np.sin(phi)])
        a, b = _integrate(m0, F, f, s_c)
        return [a[2] - c[0] - radius * np.cos(phi), a[3] - c[1] - radius * np.sin(phi),
                phi - (a[0] - np.pi / 2), b[1] - m_tip]

    u, info, ier, msg = fsolve(eqs, guess, xtol=1e-13, full_output=True)
    assert ier == 1 and np.max(np.abs(eqs(u))) < 1e-10, msg
    m0, s_c, lam, phi = u
    _, b = _integrate(m0, F, lam * np.array([np.cos(phi), np.sin(phi)]), s_c)
    return s_c, lam * np.array([np.cos(phi), np.sin(phi)]), np.array([b[2], b[3], b[0]])


def shoot_tip_wall(wrench, y_wall, guess):
    """(force (2,), tip) of a tip contact with the wall y = y_wall above (the force along −y)."""
    F, m_tip = np.asarray(wrench[:2], dtype=float), wrench[2]

    def eqs(u):
        m0, lam = u
        _, b = _integrate(m0, F + np.array([0.0, -lam]), np.zeros(2), S)
        return [b[3] - y_wall, b[1] - m_tip]

    u, info, ier, msg = fsolve(eqs, guess, xtol=1e-13, full_output=True)
    assert ier == 1, msg
    _, b = _integrate(u[0], F + np.array([0.0, -u[1]]), np.zeros(2), S)
    return np.array([0.0, -u[1]]), np.array([b[2], b[3], b[0]])


def shoot_tip_lumen(wrench, center, radius, guess):
    """(force (2,), tip) of a tip contact inside the lumen (``center``, ``radius``): unknowns (m(0), λ, φ),
    conditions r(S) = c − R(cos φ, sin φ) (the force along the inward normal) and m(S) = m_tip."""
    F, m_tip, c = np.asarray(wrench[:2], dtype=float), wrench[2], np.asarray(center, dtype=float)

    def eqs(u):
        m0, lam, phi = u
        _, b = _integrate(m0, F + lam * np.array([np.cos(phi), np.sin(phi)]), np.zeros(2), S)
        return [b[2] - c[0] + radius * np.cos(phi), b[3] - c[1] + radius * np.sin(phi), b[1] - m_tip]

    u, info, ier, msg = fsolve(eqs, guess, xtol=1e-13, full_output=True)
    assert ier == 1 and np.max(np.abs(eqs(u))) < 1e-10, msg
    f = u[1] * np.array([np.cos(u[2]), np.sin(u[2])])
    _, b = _integrate(u[0], F + f, np.zeros(2), S)
    return f, np.array([b[2], b[3], b[0]])


@pytest.fixture(scope="module")
def beam():
    return prbcas.Beam.catheter()


def _check_contact(sol, s_ref, f_ref, tip_ref, obstacle):
    assert sol.success, sol.message
    assert len(sol.contacts) == 1
    c = sol.contacts[0]
    assert abs(c.s - s_ref) <= 1e-5 * S
    assert np.linalg.norm(c.force - f_ref) <= 1e-5 * np.linalg.norm(f_ref)
    assert np.linalg.norm(sol.tip[:2] - tip_ref[:2]) <= 1e-6 * S
    assert abs(sol.tip[2] - tip_ref[2]) <= 1e-6
    # complementarity: no penetration on a fine sampling, the force pushes
    s = np.linspace(0.0, S, 20001)
    if not (isinstance(obstacle, Point) and obstacle.radius == 0.0):
        assert obstacle.gaps(sol.shape(s)).min() >= -1e-9
    else:  # a pin: the contact point is the pin, and the member stays on the side it came from
        assert np.linalg.norm(c.point - obstacle.center) <= 1e-9
    assert sol.penetration <= 1e-9


@pytest.mark.parametrize("radius", [1.0, 0.0])
def test_span_contact_matches_shooting(beam, radius):
    w, center = [0.0, 0.05, 0.0], [30.0, 3.0]
    sol = prbcas.solve_beam(beam, w, obstacles=[Point(center, radius)])
    c = sol.contacts[0]
    m0_guess = sol.moment([0.0])[0]
    phi = np.arctan2(c.force[1], c.force[0])
    s_ref, f_ref, tip_ref = shoot_contact(w, center, radius, [m0_guess, c.s, np.linalg.norm(c.force), phi])
    assert c.kind == "point" and np.dot(c.force, [0.0, -1.0]) > 0
    _check_contact(sol, s_ref, f_ref, tip_ref, Point(center, radius))


def test_tip_contact_against_a_wall_matches_shooting(beam):
    w, wall = [0.0, 0.05, 0.0], Wall([0.0, 5.0], [0.0, -1.0])
    sol = prbcas.solve_beam(beam, w, obstacles=[wall])
    c = sol.contacts[0]
    f_ref, tip_ref = shoot_tip_wall(w, 5.0, [sol.moment([0.0])[0], -c.force[1]])
    assert c.kind == "tip" and c.s == S
    _check_contact(sol, S, f_ref, tip_ref, wall)


def test_untouched_obstacle_and_no_obstacles_leave_the_solve_unchanged(beam):
    w, loads = [0.01, 0.02, 0.1], [(20.0, 0.0, 0.01, 0.0)]
    plain = prbcas.planar.solve.solve_beam(beam, w, point_loads=loads)
    same = prbcas.solve_beam(beam, w, point_loads=loads)
    assert np.array_equal(same.z, plain.z)
    far = prbcas.solve_beam(beam, w, point_loads=loads, obstacles=[Wall([0.0, -30.0], [0.0, 1.0])])
    assert far.success and far.contacts == []
    np.testing.assert_allclose(far.tip, plain.tip, rtol=0, atol=1e-12 * S)


@pytest.mark.parametrize("fy", [0.05, 0.2])
def test_tip_contact_inside_a_lumen_matches_shooting(beam, fy):
    """A compressed tip held by the vessel wall (unstable under the same dead load: the wall holds it)."""
    w, lumen = [0.0, fy, 0.0], Circle([25.0, -10.0], 30.0)
    sol = prbcas.solve_beam(beam, w, obstacles=[lumen])
    c = sol.contacts[0]
    f_ref, tip_ref = shoot_tip_lumen(w, lumen.center, lumen.radius,
                                     [sol.moment([0.0])[0], c.magnitude, np.arctan2(c.force[1], c.force[0])])
    assert c.kind == "tip"
    _check_contact(sol, S, f_ref, tip_ref, lumen)


def shoot_span_wall(wrench, y_wall, guess):
    """(s_c, force, tip) of a contact in the span with the wall y = y_wall below: unknowns (m(0), s_c, λ),
    conditions y(s_c) = y_wall, θ(s_c) = 0 (tangent to the wall), m(S) = m_tip; the force (0, λ)."""
    F, m_tip = np.asarray(wrench[:2], dtype=float), wrench[2]

    def eqs(u):
        m0, s_c, lam = u
        a, b = _integrate(m0, F, np.array([0.0, lam]), s_c)
        return [a[3] - y_wall, a[0], b[1] - m_tip]

    u, info, ier, msg = fsolve(eqs, guess, xtol=1e-13, full_output=True)
    assert ier == 1 and np.max(np.abs(eqs(u))) < 1e-10, msg
    _, b = _integrate(u[0], F, np.array([0.0, u[2]]), u[1])
    return u[1], np.array([0.0, u[2]]), np.array([b[2], b[3], b[0]])


def test_span_contact_on_a_wall_matches_shooting(beam):
    """A tip moment curls the member back up after it touches the wall below: a point of tangency in the span."""
    w, wall = [0.0, -0.05, 1.0], Wall([0.0, -1.0], [0.0, 1.0])
    sol = prbcas.solve_beam(beam, w, obstacles=[wall])
    c = sol.contacts[0]
    s_ref, f_ref, tip_ref = shoot_span_wall(w, -1.0, [sol.moment([0.0])[0], c.s, c.force[1]])
    assert c.kind == "point" and 0 < c.s < S
    _check_contact(sol, s_ref, f_ref, tip_ref, wall)
