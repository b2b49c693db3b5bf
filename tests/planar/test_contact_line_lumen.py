"""A line contact along a lumen's wall (a Circle kept inside) against an independent shooting reference.

The catheter (S = 50 mm, clamped at the origin along x) under q = (0, −q) N/mm inside the lumen of
radius R = 100 mm centred at C = (25, 95) (a bowl under the member) lies along the bowl's wall over
[s_a, s_b]. There its curvature is the wall's, 1/R, so its moment is EI/R and its internal force is
tangential, n = n_t t; along the wall n_t' = −q·t, so n_t(s_a) = n_t(s_b) + q·(r(s_b) − r(s_a)) with
r on the circle, r(s) = C + R e(ψ_a + (s − s_a)/R). Below s_a the internal force is
n(s) = n_t(s_a) t(s_a) + R_a ν(s_a) + q (s_a − s) (ν = −e(ψ_a) the inward normal, R_a the point force
at lift-off). The references use only this (not the contact solve's distributed reaction λ):

* the contact reaches the tip when the tip moment is EI/R (q = 0.002, M = EI/R): n_t(s_b = S) = 0
  (no tip force); :func:`shoot_to_tip` solves (m(0), s_a, R_a, ψ_a) from θ(s_a) = ψ_a + π/2,
  m(s_a) = EI/R, r(s_a) = C + R e(ψ_a); the tip is C + R e(ψ_S), θ = ψ_S + π/2.
* with a larger tip moment (q = 0.004, M = 0.1805 N·mm) the end lifts off inside the span at s_b:
  the tip part, shot from (s_b, θ_b, m = EI/R, r_b) under n(s) = q (S − s), must reach m(S) = M, and
  n_t(s_b) = q (S − s_b)·t(s_b); :func:`shoot_lift_off` solves (m(0), s_a, R_a, ψ_a, s_b) together.

The total contact force is n(0) − q S (F = 0). Integration by ``solve_ivp`` (DOP853, rtol 1e-12),
``fsolve`` to 1e-13; the test asks 1e-9 (tip and arcs relative to S, forces relative).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

import prbcas

BEAM = prbcas.Beam.catheter()
EI, S = BEAM.EI(0.0), 50.0
R, C = 100.0, np.array([25.0, 95.0])
LUMEN = prbcas.Circle(C, R, inside=True)
TOL = 1e-9


def _e(psi):
    return np.array([np.cos(psi), np.sin(psi)])


def _t(psi):
    return np.array([-np.sin(psi), np.cos(psi)])


def _shoot(y0, s0, s1, n_of_s, dense=False):
    def rhs(s, y):
        n = n_of_s(s)
        return [y[1] / EI, -(np.cos(y[0]) * n[1] - np.sin(y[0]) * n[0]), np.cos(y[0]), np.sin(y[0])]

    return solve_ivp(rhs, (s0, s1), y0, method="DOP853", rtol=1e-12, atol=1e-14, dense_output=dense)


def _free_part(m0, s_a, r_a, psi, n_t_a, q):
    n_a = n_t_a * _t(psi) - r_a * _e(psi)
    return _shoot([0.0, m0, 0.0, 0.0], 0.0, s_a, lambda s: n_a + q * (s_a - s)).y[:, -1], n_a


def _at_lift_off(state, psi):
    th, m, x, y = state
    p = C + R * _e(psi)
    return [np.sin(th - psi - np.pi / 2), (m - EI / R) / EI, (x - p[0]) / S, (y - p[1]) / S]


def shoot_to_tip(qy):
    """(s_a, R_a, ψ_a, tip, total force) of the contact reaching the tip (module notes)."""
    q = np.array([0.0, -qy])

    def eqs(u):
        m0, s_a, r_a, psi = u
        n_t_a = q @ (R * _e(psi + (S - s_a) / R) - R * _e(psi))
        return _at_lift_off(_free_part(m0, s_a, r_a, psi, n_t_a, q)[0], psi)

    u, _, ier, msg = fsolve(eqs, [-1.0, 42.0, 0.02, -1.4], xtol=1e-13, full_output=True)
    assert ier == 1 and np.max(np.abs(eqs(u))) < 1e-12, msg
    m0, s_a, r_a, psi = u
    n_t_a = q @ (R * _e(psi + (S - s_a) / R) - R * _e(psi))
    n_a = _free_part(m0, s_a, r_a, psi, n_t_a, q)[1]
    psi_s = psi + (S - s_a) / R
    return s_a, r_a, psi, np.r_[C + R * _e(psi_s), psi_s + np.pi / 2], n_a + q * s_a - q * S


def _tip_part(s_b, psi_b, q, dense=False):
    r_b = C + R * _e(psi_b)
    return _shoot([psi_b + np.pi / 2, EI / R, r_b[0], r_b[1]], s_b, S, lambda s: q * (S - s), dense)


def shoot_lift_off(qy, m_tip):
    """(s_a, R_a, ψ_a, s_b, R_b, tip part (solve_ivp), total force) of the lift-off inside the span."""
    q = np.array([0.0, -qy])

    def n_t_a(s_a, psi, s_b):
        psi_b = psi + (s_b - s_a) / R
        return (q * (S - s_b)) @ _t(psi_b) + q @ (R * _e(psi_b) - R * _e(psi))

    def eqs(u):
        m0, s_a, r_a, psi, s_b = u
        a = _at_lift_off(_free_part(m0, s_a, r_a, psi, n_t_a(s_a, psi, s_b), q)[0], psi)
        return a + [(_tip_part(s_b, psi + (s_b - s_a) / R, q).y[1, -1] - m_tip) / EI]

    u, _, ier, msg = fsolve(eqs, [-1.0, 35.0, 0.04, -1.4, 48.0], xtol=1e-13, full_output=True)
    assert ier == 1 and np.max(np.abs(eqs(u))) < 1e-12, msg
    m0, s_a, r_a, psi, s_b = u
    psi_b = psi + (s_b - s_a) / R
    n_a = _free_part(m0, s_a, r_a, psi, n_t_a(s_a, psi, s_b), q)[1]
    r_b = -float((q * (S - s_b)) @ -_e(psi_b))  # R_b = −n(s_b⁺)·ν(s_b)
    return s_a, r_a, psi, s_b, r_b, _tip_part(s_b, psi_b, q, dense=True), n_a + q * s_a - q * S


def _solve(qy, m_tip):
    return prbcas.solve_beam(BEAM, [0.0, 0.0, m_tip], prbcas.Mesh(intervals=16), obstacles=[LUMEN],
                             distributed=(0.0, -qy))


def _check(sol, s_a, r_a, total, tip):
    assert sol.success and sol.penetration <= 1e-9, sol.message
    (c,) = sol.contacts
    assert c.kind == "line"
    err = [abs(c.interval[0] - s_a) / S, np.max(np.abs(sol.tip - tip)) / S,
           abs(np.linalg.norm(c.end_forces[0]) - r_a) / r_a, np.linalg.norm(c.force - total) / np.linalg.norm(total)]
    s = np.linspace(0.0, S, 20001)
    assert float(np.max(-LUMEN.gaps(sol.shape(s)))) <= 1e-9
    lam = c.distribution(np.linspace(*c.interval, 201))
    assert np.all(lam > 0.0)
    return c, err


def test_a_lumen_contact_reaching_the_tip_matches_the_shooting_reference():
    s_a, r_a, psi, tip, total = shoot_to_tip(0.002)
    assert 0.0 < s_a < S and r_a > 0.0
    c, err = _check(_solve(0.002, EI / R), s_a, r_a, total, tip)
    assert c.interval[1] == S and np.allclose(c.end_forces[1], 0.0, atol=1e-15)  # no tip force
    assert np.allclose(c.point, C + R * _e(psi), rtol=0.0, atol=TOL * S)
    print("lumen to the tip: s_a, tip, R_a, total errors", err)
    assert max(err) <= TOL, err


def test_a_lumen_contact_lifting_off_inside_the_span_matches_the_shooting_reference():
    m_tip = 0.1805
    s_a, r_a, psi, s_b, r_b, part, total = shoot_lift_off(0.004, m_tip)
    assert 0.0 < s_a < s_b < S and r_a > 0.0 and r_b > 0.0
    ss = np.linspace(s_b, S, 401)[1:]
    assert np.all(R - np.linalg.norm(part.sol(ss)[2:].T - C, axis=1) > 0.0)  # the tip part stays inside
    tip = np.r_[part.y[2:, -1], part.y[0, -1]]
    c, err = _check(_solve(0.004, m_tip), s_a, r_a, total, tip)
    err += [abs(c.interval[1] - s_b) / S, abs(np.linalg.norm(c.end_forces[1]) - r_b) / r_b]
    print("lumen lift-off: s_a, tip, R_a, total, s_b, R_b errors", err)
    assert max(err) <= TOL, err


def test_without_the_tip_moment_the_lumen_touches_at_points():
    sol = _solve(0.002, 0.0)  # the curvature 1/R cannot reach a free tip: a point and a tip contact
    assert sol.success and [c.kind for c in sol.contacts] == ["point", "tip"]
