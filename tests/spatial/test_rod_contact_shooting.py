"""Point contacts of the spatial rod against an independent shooting solution (scipy), out of the plane.

The reference integrates the Kirchhoff rod in rotation-matrix form, p′ = R e3, R′ = R û,
m′ = −p′ × n, u = K⁻¹ Rᵀ m + u0, from the clamp (R(0) = [d1 d2 d3] = [y z x]) with
``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-12), the internal force being n = F + f before the contact
arc and F after it. For a contact in the span with a sphere (c, ρ) its unknowns are (m(0), s_c, f) and its
conditions m(S) = M, r(s_c) − c − ρ f/|f| = 0 (the force along the outward normal at the contact point)
and t(s_c)·f = 0 (tangency); with a wall (p, n̂) the unknowns are (m(0), s_c, λ), f = λ n̂, and the
conditions m(S) = M, n̂·(r(s_c) − p) = 0, n̂·t(s_c) = 0; at the tip (m(0), λ) with n̂·(r(S) − p) = 0; inside a
tube at the tip (m(0), f) with the tip on the tube's wall and f along its inward normal.
``scipy.optimize.fsolve`` solves them (started from prbcas's answer, to land on the same branch; the
residual is checked to 1e-10). It shares nothing with prbcas's contact solve but the Rod's K and u0.
Tolerances are the issue's: 1e-6·S at the tip, 1e-5 (relative) in the contact arc and force.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from prbcas.obstacles import Cylinder, Point, Wall
from prbcas.spatial import Rod, solve_rod, solve_rods

BASE = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
ROD = Rod(50.0, (17.185, 25.0), 13.2)
S = ROD.length
WRENCH = np.array([0.004, 0.012, -0.006, 0.05, -0.02, 0.1])
#: A tip moment that bends the rod back: its largest y is in the span (a wall there is touched in the span).
BACK = np.array([0.004, 0.03, -0.01, 0.05, 0.1, -1.0])


def _hat(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _integrate(wrench, m0, f, s_c):
    """States (p, R, m) at s_c (before the force's jump) and at S under the tip wrench and the force f at s_c."""
    F = wrench[:3]

    def rhs(n):
        def f_(s, y):
            R, m = y[3:12].reshape(3, 3), y[12:15]
            u = R.T @ m / ROD.stiffness([s])[0] + ROD.curvature([s])[0]
            d3 = R[:, 2]
            return np.concatenate([d3, (R @ _hat(u)).ravel(), -np.cross(d3, n)])
        return f_

    y0 = np.concatenate([np.zeros(3), BASE.ravel(), m0])
    a = solve_ivp(rhs(F + f), (0.0, s_c), y0, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
    if s_c >= S:
        return a, a
    return a, solve_ivp(rhs(F), (s_c, S), a, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]


def _solve(eqs, guess):
    u, _info, ier, msg = fsolve(eqs, guess, xtol=1e-13, full_output=True)
    assert ier == 1 and np.max(np.abs(eqs(u))) < 1e-10, msg
    return u


def shoot_sphere(wrench, center, radius, guess):
    """(s_c, f, tip position) of a span contact with the sphere."""
    M = wrench[3:]

    def eqs(u):
        m0, s_c, f = u[:3], u[3], u[4:7]
        a, b = _integrate(wrench, m0, f, s_c)
        return np.concatenate([b[12:15] - M, a[0:3] - center - radius * f / np.linalg.norm(f),
                               [a[3:12].reshape(3, 3)[:, 2] @ f * 100.0]])

    u = _solve(eqs, guess)
    return u[3], u[4:7], _integrate(wrench, u[:3], u[4:7], u[3])[1][0:3]


def shoot_wall(wrench, point, normal, guess, tip: bool):
    """(s_c, f, tip position) of a contact with the wall in the span or (``tip``) at s = S."""
    M, n = wrench[3:], normal / np.linalg.norm(normal)

    def eqs(u):
        s_c = S if tip else u[3]
        lam = u[3] if tip else u[4]
        a, b = _integrate(wrench, u[:3], lam * n, s_c)
        out = [b[12:15] - M, [n @ (a[0:3] - point)]]
        if not tip:
            out.append([n @ a[3:12].reshape(3, 3)[:, 2]])
        return np.concatenate(out)

    u = _solve(eqs, guess)
    s_c, lam = (S, u[3]) if tip else (u[3], u[4])
    return s_c, lam * n, _integrate(wrench, u[:3], lam * n, s_c)[1][0:3]


def _guess(sol, c, tip_wall=False, wall=False):
    m0 = sol.moment([0.0])[0]
    if tip_wall:
        return np.concatenate([m0, [c.magnitude]])
    if wall:
        return np.concatenate([m0, [c.s, c.magnitude]])
    return np.concatenate([m0, [c.s], c.force])


def _free_point(s, wrench=WRENCH):
    free = solve_rod(ROD, wrench)
    assert free.success and abs(free.tip_position[2]) > 0.1 * S  # out of the plane
    return free, free.shape([s])[0], free.frames([s])[0][:, 2]


def _check(sol, c, s_ref, f_ref, tip_ref):
    assert sol.success and sol.penetration <= 1e-9 and sol.stable is None, sol.message  # stability: not tested
    assert np.abs(sol.tip_position - tip_ref).max() <= 1e-6 * S
    assert abs(c.s - s_ref) <= 1e-5 * S
    assert np.abs(c.force - f_ref).max() <= 1e-5 * np.linalg.norm(f_ref)


def test_sphere_in_the_span_matches_shooting():
    free, r, t = _free_point(30.0)
    n = np.cross(t, [0.3, 1.0, -0.5])
    center = r + 2.5 * n / np.linalg.norm(n)  # a sphere of radius 3 the free rod penetrates by 0.5 mm
    sol = solve_rod(ROD, WRENCH, obstacles=[Point(center, 3.0)])
    assert len(sol.contacts) == 1 and sol.contacts[0].kind == "point", sol.contacts
    c = sol.contacts[0]
    s_ref, f_ref, tip_ref = shoot_sphere(WRENCH, center, 3.0, _guess(sol, c))
    _check(sol, c, s_ref, f_ref, tip_ref)
    assert np.linalg.norm(sol.tip_position - free.tip_position) > 0.01 * S  # the sphere moved the rod
    np.testing.assert_allclose(np.linalg.norm(c.point - center), 3.0, atol=1e-9)


@pytest.mark.parametrize("where", ["tip", "span"])
def test_wall_matches_shooting(where):
    wrench = WRENCH if where == "tip" else BACK
    free = _free_point(50.0, wrench)[0]
    if where == "tip":  # a tilted wall across the free tip's path, 1 mm into it
        normal = -np.array([0.2, 0.6, -0.8]) / np.linalg.norm([0.2, 0.6, -0.8])
        point = free.tip_position + 1.0 * normal
    else:  # a wall facing the rod's largest y (out of the plane), 0.3 mm into it: a span contact
        normal = np.array([0.0, -1.0, 0.1]) / np.linalg.norm([0.0, -1.0, 0.1])
        s = np.linspace(0.0, S, 501)
        point = free.shape(s)[np.argmin(free.shape(s) @ normal)] + 0.3 * normal
    sol = solve_rod(ROD, wrench, obstacles=[Wall(point, normal)])
    assert len(sol.contacts) == 1 and sol.contacts[0].kind == ("tip" if where == "tip" else "point"), sol.contacts
    c = sol.contacts[0]
    s_ref, f_ref, tip_ref = shoot_wall(wrench, point, normal, _guess(sol, c, where == "tip", where == "span"),
                                       where == "tip")
    _check(sol, c, s_ref, f_ref, tip_ref)
    assert np.linalg.norm(sol.tip_position - free.tip_position) > 0.005 * S  # the wall moved the rod


def shoot_tube_tip(wrench, point, axis, radius, guess):
    """(f, tip position) of a tip contact inside the tube: unknowns (m(0), f), conditions m(S) = M,
    |P(r(S) − p)| = ρ and f along the inward normal ν = −P(r(S) − p)/ρ (f·e = 0 for the two e across ν)."""
    M, a = wrench[3:], axis / np.linalg.norm(axis)

    def eqs(u):
        _, b = _integrate(wrench, u[:3], u[3:6], S)
        d = b[0:3] - point
        across = d - (d @ a) * a
        nu = -across / np.linalg.norm(across)
        e1 = np.cross(nu, a)
        e2 = np.cross(nu, e1)
        return np.concatenate([b[12:15] - M, [np.linalg.norm(across) - radius, u[3:6] @ e1, u[3:6] @ e2]])

    u = _solve(eqs, guess)
    return u[3:6], _integrate(wrench, u[:3], u[3:6], S)[1][0:3]


def test_tube_lumen_at_the_tip_matches_shooting():
    """A straight tube about the x axis the free tip leaves: the tip held on its wall from inside."""
    free = _free_point(50.0)[0]
    tube = Cylinder((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 0.97 * np.hypot(*free.tip_position[1:]))
    sol = solve_rod(ROD, WRENCH, obstacles=[tube])
    assert [c.kind for c in sol.contacts] == ["tip"], sol.contacts
    c = sol.contacts[0]
    f_ref, tip_ref = shoot_tube_tip(WRENCH, tube.point, tube.axis, tube.radius,
                                    np.concatenate([sol.moment([0.0])[0], c.force]))
    _check(sol, c, S, f_ref, tip_ref)


def test_load_path_through_solve_rods():
    """solve_rods along a load path: free at half the load, then the tip wall of the shooting reference."""
    free = _free_point(50.0)[0]
    normal = -np.array([0.2, 0.6, -0.8]) / np.linalg.norm([0.2, 0.6, -0.8])
    wall = Wall(free.tip_position + 0.5 * normal, normal)
    batch = solve_rods(ROD, np.array([0.3 * WRENCH, WRENCH]), obstacles=[wall])
    assert batch.success.all() and batch.contacts[0] == [] and len(batch.contacts[1]) == 1
    c = batch[1].contacts[0]
    s_ref, f_ref, tip_ref = shoot_wall(WRENCH, wall.point, normal, _guess(batch[1], c, True), True)
    _check(batch[1], c, s_ref, f_ref, tip_ref)
    assert np.abs(batch.tip_positions[1] - tip_ref).max() <= 1e-6 * S
