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

The contact solve returns a line contact as the constrained minimisation's discrete forces at its
check arcs (docs/contact.md): the test measures how they converge as the mesh (and with it the
check arcs, three per node gap) is refined: tip and total force at second order or better in the
check spacing h, the lift-off arc (the largest discrete force, which carries R_a) within h, no
pulling force, and a penetration of about 1e-6 mm between the check arcs that refinement does not
remove: it is reported (``success`` False).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

import prbcas

BEAM = prbcas.Beam.catheter()
EI, S = BEAM.EI(0.0), 50.0
H, Q = 5.0, 0.002
WALL = prbcas.Wall((0.0, -H), (0.0, 1.0))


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


@pytest.fixture(scope="module")
def reference():
    return shoot_lying()


@pytest.fixture(scope="module")
def discrete():
    out = {}
    for n in (8, 16, 32):
        sol = prbcas.solve_beam(BEAM, [0.0, 0.0, 0.0], prbcas.Mesh(intervals=n), obstacles=[WALL],
                                distributed=(0.0, -Q))
        out[n] = sol
    return out


def test_the_reference_lies_flat_beyond_a_free_part_above_the_wall(reference):
    s_a, r_a, _, _, m0 = reference
    assert 0.0 < s_a < S and r_a > 0.0  # a lift-off inside the span, the wall pushing
    # y at arc s of the same free part: shot to s with the same internal force (0, R_a − q (s_a − ·))
    ys = [_free([m0, s, r_a - Q * (s_a - s)])[3] for s in np.linspace(1.0, s_a - 1.0, 9)]
    assert np.all(np.array(ys) > -H)


def test_line_contact_converges_to_the_shooting_reference(reference, discrete):
    s_a, r_a, tip, total, _ = reference
    err_tip, err_force, spacing = [], [], []
    for sol in discrete.values():
        assert all(c.kind == "line" for c in sol.contacts)
        assert not sol.success and "line contact" in sol.message  # the penetration between check arcs is reported
        s = np.array([c.s for c in sol.contacts])
        f = np.array([c.force for c in sol.contacts])
        h = float(np.diff(s).max())
        spacing.append(h)
        assert np.all(f[:, 1] >= 0.0) and np.allclose(f[:, 0], 0.0, atol=1e-15)  # along the wall's normal, pushing
        assert sol.penetration <= 1e-5  # mm: about 1e-6 mm between the check arcs (module notes)
        assert abs(s[np.argmax(f[:, 1])] - s_a) <= h  # the lift-off point force sits within a check spacing
        near = np.abs(s - s_a) <= 2.0  # the point force at lift-off: the window's force less the distributed part
        print("R_a", float(f[near, 1].sum()) - Q * 2.0, r_a)
        assert abs(float(f[near, 1].sum()) - Q * 2.0 - r_a) <= 1.5 * Q * h
        err_tip.append(float(np.linalg.norm(sol.tip[:2] - tip[:2])))
        err_force.append(abs(float(f[:, 1].sum()) - total))
    rate_tip = np.log(np.array(err_tip[:-1]) / err_tip[1:]) / np.log(np.array(spacing[:-1]) / spacing[1:])
    rate_force = np.log(np.array(err_force[:-1]) / err_force[1:]) / np.log(np.array(spacing[:-1]) / spacing[1:])
    print("spacing", spacing, "tip error", err_tip, "force error", err_force, "rates", rate_tip, rate_force)
    assert np.all(rate_tip >= 2.0) and np.all(rate_force >= 2.0), (rate_tip, rate_force)
    assert err_tip[-1] <= 1e-5 * S and err_force[-1] <= 1e-5 * total
