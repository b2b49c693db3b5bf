"""A line contact (the member lying along a wall) against an independent shooting reference.

The configuration: the catheter (S = 50 mm) clamped at the origin along x under its own weight-like
uniform load q = (0, −0.002) N/mm, above the wall y = −5 mm. Its end lies flat on the wall over
[s_a, S]: there θ = 0, the curvature and the moment are zero, the wall carries the load by a
distributed reaction q per mm, and the internal force is zero (nothing beyond carries a moment).
At the lift-off arc s_a the wall adds a point force R_a ŷ. The free part [0, s_a] is the elastica of
Eq. (1)-(3) with internal force n(s) = (0, R_a − q (s_a − s)); :func:`shoot_lying` integrates it
from the clamp (``scipy.integrate.solve_ivp``, DOP853, rtol 1e-12) and solves (m(0), s_a, R_a) by
``scipy.optimize.fsolve`` from θ(s_a) = 0, m(s_a) = 0, y(s_a) = −5. The tip is then
(x(s_a) + S − s_a, −5, 0) and the total wall force R_a + q (S − s_a). It shares nothing with the
contact solve.

With an upward tip force F_y the end lifts off inside the span at s_b: on [s_a, s_b] the internal
force is still zero, so the free part [0, s_a] and (s_a, R_a) are those of the lying configuration,
R_b = q (S − s_b) − F_y balances the part beyond, and :func:`shoot_tip_part` shoots that part from
(s_b, θ = 0, m = 0, y = −5) under n(s) = (0, F_y − q (S − s)) for m(S) = 0.

The contact solve refines a line contact exactly (:mod:`prbcas.planar.contact_line`). The reference
is good to about 1e-12 (relative) and the contact conditions are solved to 1e-11·S: the test asks
1e-9 (tip relative to S, s_a relative to S, forces relative), the issue's 1e-6·S and 1e-5 with room.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, fsolve

import prbcas

BEAM = prbcas.Beam.catheter()
EI, S = BEAM.EI(0.0), 50.0
H, Q = 5.0, 0.002
WALL = prbcas.Wall((0.0, -H), (0.0, 1.0))
FY = 0.003  # N, the tip force that lifts the end off the wall
TOL = 1e-9


def _free(u):
    m0, s_a, r_a = u

    def rhs(s, y):
        return [y[1] / EI, -(r_a - Q * (s_a - s)) * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])]

    return solve_ivp(rhs, (0.0, s_a), [0.0, m0, 0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]


def shoot_lying():
    """(s_a, R_a, tip [x, y, θ], total wall force, m(0)) of the lying configuration of the module notes."""
    def eqs(u):
        a = _free(u)
        return [a[0], a[1] / EI, (a[3] + H) / S]

    u, _, ier, msg = fsolve(eqs, [-1.0, 40.0, 0.01], xtol=1e-13, full_output=True)
    assert ier == 1 and np.max(np.abs(eqs(u))) < 1e-12, msg
    a = _free(u)
    return u[1], u[2], np.array([a[2] + S - u[1], -H, 0.0]), u[2] + Q * (S - u[1]), u[0]


def _tip_part(s_b, dense=False):
    def rhs(s, y):
        return [y[1] / EI, -(FY - Q * (S - s)) * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])]

    return solve_ivp(rhs, (s_b, S), [0.0, 0.0, 0.0, -H], method="DOP853", rtol=1e-12, atol=1e-14,
                     dense_output=dense)


def shoot_tip_part():
    """(s_b, R_b, the tip part's solve_ivp result from x(s_b) = 0) of the lift-off inside the span."""
    s_b = brentq(lambda sb: _tip_part(sb).y[1, -1], S - 6.0 * FY / Q, S - 0.5 * FY / Q, xtol=1e-14, rtol=1e-15)
    return s_b, Q * (S - s_b) - FY, _tip_part(s_b, dense=True)


@pytest.fixture(scope="module")
def reference():
    return shoot_lying()


@pytest.fixture(scope="module")
def lying():
    return {n: prbcas.solve_beam(BEAM, [0.0, 0.0, 0.0], prbcas.Mesh(intervals=n), obstacles=[WALL],
                                 distributed=(0.0, -Q)) for n in (8, 16)}


def test_the_reference_lies_flat_beyond_a_free_part_above_the_wall(reference):
    s_a, r_a, _, _, m0 = reference
    assert 0.0 < s_a < S and r_a > 0.0  # a lift-off inside the span, the wall pushing
    # y at arc s of the same free part: shot to s with the same internal force (0, R_a − q (s_a − ·))
    ys = [_free([m0, s, r_a - Q * (s_a - s)])[3] for s in np.linspace(1.0, s_a - 1.0, 9)]
    assert np.all(np.array(ys) > -H)


def test_line_contact_on_a_wall_matches_the_shooting_reference(reference, lying):
    s_a, r_a, tip, total, _ = reference
    for sol in lying.values():
        assert sol.success, sol.message
        assert sol.penetration <= 1e-9
        (c,) = sol.contacts
        assert c.kind == "line" and c.obstacle == 0 and c.interval[1] == S
        err = (abs(c.s - s_a) / S, abs(c.interval[0] - s_a) / S, np.max(np.abs(sol.tip - tip)) / S,
               abs(c.end_forces[0][1] - r_a) / r_a, abs(c.force[1] - total) / total)
        print("s_a, tip, R_a, total errors", err)
        assert max(err) <= TOL, err
        assert np.allclose(c.point, [sol.tip[0] - (S - s_a), -H], atol=TOL * S)
        assert np.allclose(c.resultant, c.force) and abs(c.force[0]) <= 1e-15
        assert np.allclose(c.end_forces[0][0], 0.0) and np.allclose(c.end_forces[1], 0.0, atol=1e-15)  # F = 0
        s = np.linspace(c.interval[0], S, 9)
        assert np.allclose(c.distribution(s), Q, rtol=1e-14)  # λ = −q·ν on a straight wall
        assert np.allclose(c.distribution([0.5 * s_a]), 0.0)
        # the solve's own loads: R_a at s_a, the reaction with q in the distributed force
        assert any(abs(p[0] - c.s) < 1e-12 and abs(p[2] - c.end_forces[0][1]) < 1e-15 for p in sol.point_loads)


def test_no_penetration_on_a_fine_sampling(lying):
    sol = lying[16]
    s = np.linspace(0.0, S, 20001)
    assert float(np.max(-WALL.gaps(sol.shape(s)))) <= 1e-9


def test_a_tip_force_lifts_the_end_off_inside_the_span(reference):
    s_a, r_a, _, _, _ = reference
    s_b, r_b, part = shoot_tip_part()
    assert s_a < s_b < S and r_b > 0.0 and np.all(part.y[3] >= -H)
    sol = prbcas.solve_beam(BEAM, [0.0, FY, 0.0], prbcas.Mesh(intervals=16), obstacles=[WALL],
                            distributed=(0.0, -Q))
    assert sol.success and sol.penetration <= 1e-9, sol.message
    (c,) = sol.contacts
    x_b = part.y[2, -1]  # the tip part from x(s_b) = 0: the tip is x(s_b) + that
    tip = np.array([c.point[0] + (s_b - s_a) + x_b, part.y[3, -1], part.y[0, -1]])
    err = (abs(c.interval[0] - s_a) / S, abs(c.interval[1] - s_b) / S, np.max(np.abs(sol.tip - tip)) / S,
           abs(c.end_forces[0][1] - r_a) / r_a, abs(c.end_forces[1][1] - r_b) / r_b,
           abs(c.force[1] - (r_a + r_b + Q * (s_b - s_a))) / c.force[1])
    print("s_a, s_b, tip, R_a, R_b, total errors", err)
    assert max(err) <= TOL, err
    assert sol.tip[1] > -H  # lifted


def test_a_varying_section_keeps_the_discrete_line_contact():
    tapered = prbcas.Beam(50.0, f"{EI}*(1 + 0.2*s/50)", 0.0)
    sol = prbcas.solve_beam(tapered, [0.0, 0.0, 0.0], prbcas.Mesh(intervals=8), obstacles=[WALL],
                            distributed=(0.0, -Q))
    assert not sol.success and "discrete forces" in sol.message
    assert len(sol.contacts) > 4 and all(c.kind == "line" and c.interval is None for c in sol.contacts)


def held_column_mu(s_a, r_a, m0, points=800):
    """The smallest eigenvalue (N) of the lying member's second variation, by finite differences on the reference.

    On the wall the member cannot move but slide along it, so an admissible δθ vanishes on [s_a, S] and at the
    clamp, and keeps y(s_a): ∫₀^{s_a} cos θ δθ ds = 0 (x(s_a) may slide). The energy of the free part,
    ∫½EIθ′² − n_y sin θ with n_y = R_a − q (s_a − s) (the loads beyond and the lift-off force), has the second
    variation ∫EI δθ′² + n_y sin θ δθ² ds; μ is its minimum over ∫δθ² = 1 (second-order differences, the
    constraint projected out with scipy's null space)."""
    from scipy.linalg import eigh, null_space

    def rhs(s, y):
        return [y[1] / EI, -(r_a - Q * (s_a - s)) * np.cos(y[0])]

    h = s_a / points
    s = h * np.arange(1, points)
    theta = solve_ivp(rhs, (0.0, s_a), [0.0, m0], method="DOP853", rtol=1e-12, atol=1e-14, t_eval=s).y[0]
    K = (EI / h) * (2 * np.eye(s.size) - np.eye(s.size, k=1) - np.eye(s.size, k=-1))
    K += np.diag(h * (r_a - Q * (s_a - s)) * np.sin(theta))
    Z = null_space(h * np.cos(theta)[None, :])
    return float(eigh(Z.T @ K @ Z, h * (Z.T @ Z), eigvals_only=True)[0])


def test_the_lying_member_is_a_stable_constrained_minimum_with_the_second_variation_of_a_reference(reference,
                                                                                                  lying):
    s_a, r_a, _, _, m0 = reference
    mu_ref = held_column_mu(s_a, r_a, m0)
    # the small-angle limit: the clamped-clamped θ problem with ∫δθ = 0, whose lowest mode is sin(2πs/s_a)
    assert mu_ref == pytest.approx(EI * (2 * np.pi / s_a) ** 2, rel=0.05)
    for n, sol in lying.items():
        assert sol.stable and sol.success and not sol.stability.weak
        # the finite differences' error is about (2π h/s_a)²/12 ≈ 5e-6 relative; the collocation's is smaller
        assert sol.min_eigenvalue == pytest.approx(mu_ref, rel=2e-5), n
