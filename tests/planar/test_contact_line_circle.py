"""A line contact along a circle (a lumen's wall, a round post) against an independent shooting reference.

The catheter (S = 50 mm, clamped at the origin along x) under q = (0, −q) N/mm lies along a circle of
radius R centred at C over [s_a, s_b]: inside the lumen R = 100 mm, C = (25, 95) (a bowl under the
member, run anticlockwise, σ = +1), or over the post R = 100 mm, C = (35, −105) (run clockwise,
σ = −1). On the interval r(s) = C + R e(ψ(s)), ψ = ψ_a + σ (s − s_a)/R, the tangent t = σ(−sin ψ, cos ψ),
θ = ψ + σπ/2; the curvature is σ/R, so the moment is σ EI/R and the internal force is tangential,
n = n_t t; along the circle n_t' = −q·t, so n_t(s_a) = n(s_b⁺)·t(s_b) + q·(r(s_b) − r(s_a)). Below s_a
n(s) = n_t(s_a) t(s_a) + R_a ν(s_a) + q (s_a − s), ν the normal (−e(ψ) in a lumen, e(ψ) on a post) and
R_a the point force at lift-off. The references use only this, not the contact solve's distributed
reaction λ, and solve by ``fsolve`` (to 1e-13; ``solve_ivp`` DOP853, rtol 1e-12):

* to the tip (the lumen, q = 0.002, tip moment M = EI/R): n(S⁺) = 0; (m(0), s_a, R_a, ψ_a) from
  θ(s_a) = ψ_a + π/2, m(s_a) = EI/R, r(s_a) = C + R e(ψ_a); the tip is C + R e(ψ_S), θ = ψ_S + π/2.
* lifting off inside the span at s_b (the lumen with q = 0.004, M = 0.1805 N·mm; the post with q = 0.01,
  M = 0): the tip part, shot from (s_b, θ_b, m = σEI/R, r_b) under n(s) = q (S − s), must reach
  m(S) = M; n(s_b⁺) = q (S − s_b), R_b = −n(s_b⁺)·ν(s_b); (m(0), s_a, R_a, ψ_a, s_b) together.

The total contact force is n(0) − q S (no tip force). The test asks 1e-9 (tip and arcs relative to S,
forces relative).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

import prbcas

BEAM = prbcas.Beam.catheter()
EI, S = BEAM.EI(0.0), 50.0
R = 100.0
LUMEN = prbcas.Circle((25.0, 95.0), R, inside=True)
POST = prbcas.Point((35.0, -105.0), R)
TOL = 1e-9


class Arc:
    """The circle of an obstacle run in the sense σ: e, t, ν and ψ(s)."""

    def __init__(self, obstacle):
        self.C = obstacle.center
        self.sigma = 1.0 if isinstance(obstacle, prbcas.Circle) and obstacle.inside else -1.0

    def e(self, psi):
        return np.array([np.cos(psi), np.sin(psi)])

    def t(self, psi):
        return self.sigma * np.array([-np.sin(psi), np.cos(psi)])

    def nu(self, psi):
        return -self.sigma * self.e(psi)

    def r(self, psi):
        return self.C + R * self.e(psi)

    def psi(self, psi_a, s, s_a):
        return psi_a + self.sigma * (s - s_a) / R


def _shoot(y0, s0, s1, n_of_s, dense=False):
    def rhs(s, y):
        n = n_of_s(s)
        return [y[1] / EI, -(np.cos(y[0]) * n[1] - np.sin(y[0]) * n[0]), np.cos(y[0]), np.sin(y[0])]

    return solve_ivp(rhs, (s0, s1), y0, method="DOP853", rtol=1e-12, atol=1e-14, dense_output=dense)


def _free_part(arc, m0, s_a, r_a, psi, n_t_a, q):
    n_a = n_t_a * arc.t(psi) + r_a * arc.nu(psi)
    return _shoot([0.0, m0, 0.0, 0.0], 0.0, s_a, lambda s: n_a + q * (s_a - s)).y[:, -1], n_a


def _at_lift_off(arc, state, psi):
    th, m, x, y = state
    p = arc.r(psi)
    return [np.sin(th - psi - arc.sigma * np.pi / 2), (m - arc.sigma * EI / R) / EI, (x - p[0]) / S, (y - p[1]) / S]


def _tip_part(arc, s_b, psi_b, q, dense=False):
    r_b = arc.r(psi_b)
    return _shoot([psi_b + arc.sigma * np.pi / 2, arc.sigma * EI / R, r_b[0], r_b[1]], s_b, S,
                  lambda s: q * (S - s), dense)


def shoot(obstacle, qy, m_tip, start, to_tip):
    """(s_a, R_a, ψ_a, s_b, R_b, tip pose, total force) of the configuration of the module notes."""
    arc, q = Arc(obstacle), np.array([0.0, -qy])

    def n_t_a(s_a, psi, s_b):
        psi_b = arc.psi(psi, s_b, s_a)
        return (q * (S - s_b)) @ arc.t(psi_b) + q @ (arc.r(psi_b) - arc.r(psi))

    def eqs(u):
        m0, s_a, r_a, psi = u[:4]
        s_b = S if to_tip else u[4]
        out = _at_lift_off(arc, _free_part(arc, m0, s_a, r_a, psi, n_t_a(s_a, psi, s_b), q)[0], psi)
        if not to_tip:
            out.append((_tip_part(arc, s_b, arc.psi(psi, s_b, s_a), q).y[1, -1] - m_tip) / EI)
        return out

    u, _, ier, msg = fsolve(eqs, start, xtol=1e-13, full_output=True)
    assert ier == 1 and np.max(np.abs(eqs(u))) < 1e-12, msg
    m0, s_a, r_a, psi = u[:4]
    s_b = S if to_tip else u[4]
    psi_b = arc.psi(psi, s_b, s_a)
    n_a = _free_part(arc, m0, s_a, r_a, psi, n_t_a(s_a, psi, s_b), q)[1]
    r_b = -float((q * (S - s_b)) @ arc.nu(psi_b))
    if to_tip:
        tip = np.r_[arc.r(psi_b), psi_b + arc.sigma * np.pi / 2]
    else:
        part = _tip_part(arc, s_b, psi_b, q, dense=True)
        ss = np.linspace(s_b, S, 401)[1:]
        assert np.all(obstacle.gaps(part.sol(ss)[2:].T) > 0.0)  # the tip part clears the obstacle
        tip = np.r_[part.y[2:, -1], part.y[0, -1]]
    return s_a, r_a, psi, s_b, r_b, tip, n_a + q * s_a - q * S


def _check(obstacle, qy, m_tip, ref):
    s_a, r_a, psi, s_b, r_b, tip, total = ref
    assert 0.0 < s_a < s_b <= S and r_a > 0.0 and r_b >= 0.0
    sol = prbcas.solve_beam(BEAM, [0.0, 0.0, m_tip], prbcas.Mesh(intervals=16), obstacles=[obstacle],
                            distributed=(0.0, -qy))
    assert sol.success and sol.penetration <= 1e-9, sol.message
    (c,) = sol.contacts
    assert c.kind == "line"
    err = [abs(c.interval[0] - s_a) / S, abs(c.interval[1] - s_b) / S, np.max(np.abs(sol.tip - tip)) / S,
           abs(np.linalg.norm(c.end_forces[0]) - r_a) / r_a, np.linalg.norm(c.force - total) / np.linalg.norm(total),
           np.linalg.norm(c.point - Arc(obstacle).r(psi)) / S]
    if r_b > 0.0:
        err.append(abs(np.linalg.norm(c.end_forces[1]) - r_b) / r_b)
    else:
        assert np.allclose(c.end_forces[1], 0.0, atol=1e-15)
    s = np.linspace(0.0, S, 20001)
    assert float(np.max(-obstacle.gaps(sol.shape(s)))) <= 1e-9
    assert np.all(c.distribution(np.linspace(*c.interval, 201)) > 0.0)
    print("s_a, s_b, tip, R_a, total, point[, R_b] errors", err)
    assert max(err) <= TOL, err


def test_a_lumen_contact_reaching_the_tip_matches_the_shooting_reference():
    ref = shoot(LUMEN, 0.002, EI / R, [-1.0, 42.0, 0.02, -1.4], to_tip=True)
    _check(LUMEN, 0.002, EI / R, ref)


def test_a_lumen_contact_lifting_off_inside_the_span_matches_the_shooting_reference():
    ref = shoot(LUMEN, 0.004, 0.1805, [-1.0, 35.0, 0.04, -1.4, 48.0], to_tip=False)
    _check(LUMEN, 0.004, 0.1805, ref)


def test_a_member_draped_over_a_post_matches_the_shooting_reference():
    ref = shoot(POST, 0.01, 0.0, [-2.0, 31.0, 0.1, 1.6, 44.0], to_tip=False)
    _check(POST, 0.01, 0.0, ref)


def test_without_the_tip_moment_the_lumen_touches_at_points():
    sol = prbcas.solve_beam(BEAM, [0.0, 0.0, 0.0], prbcas.Mesh(intervals=16), obstacles=[LUMEN],
                            distributed=(0.0, -0.002))  # the curvature 1/R cannot reach a free tip
    assert sol.success and [c.kind for c in sol.contacts] == ["point", "tip"]
