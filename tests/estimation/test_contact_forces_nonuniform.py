"""Contact forces on a non-uniform member (EI(s) and κ0(s) varying along the arc) against an independent
scipy shooting.

The reference integrates x′ = cos θ, y′ = sin θ, θ′ = M/EI(s) + κ0(s), M′ = −(cos θ n_y − sin θ n_x) with
the internal force n(s) = Σ_{s_c > s} f_c (DOP853, rtol 1e-13) and shoots on M(0) for M(S) = 0 (brentq):
nothing of it is shared with the estimator's spectral segments. Noise-free observations of it must give
the arcs within 1e-4·S and the forces within 1e-5 of their size (the issue's bound); the estimator's own
discretisation error is ~1e-12·S, so the bound is loose.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from prbcas import Beam, estimate_contact_forces
from prbcas.estimation.contact_model import ContactModel, member_constants

S = 100.0
EI_TEXT, KAPPA_TEXT = "2301*(1.5 - s/200)", "0.002*(1 + s/100)"  # EI from 3451 to 2301 N·mm², κ0 from 2 to 4 /m
BEAM = Beam(S, EI_TEXT, KAPPA_TEXT)


def _EI(s):
    return 2301.0 * (1.5 - s / 200.0)


def _kappa(s):
    return 0.002 * (1.0 + s / 100.0)


def shoot(arcs, forces, rtol=1e-13):
    """s ↦ (x, y, θ, θ′) of the clamped member with point forces ``forces`` at ``arcs`` (tip free of load)."""
    arcs, forces = np.asarray(arcs, float), np.asarray(forces, float).reshape(-1, 2)
    cuts = np.r_[0.0, np.sort(arcs), S]

    def integrate(m0, dense=False):
        y0, pieces = np.array([0.0, 0.0, 0.0, m0]), []
        for a, b in zip(cuts[:-1], cuts[1:]):
            n = sum((f for c, f in zip(arcs, forces) if c > 0.5 * (a + b)), np.zeros(2))

            def rhs(s, y, n=n):
                return [np.cos(y[2]), np.sin(y[2]), y[3] / _EI(s) + _kappa(s),
                        -(np.cos(y[2]) * n[1] - np.sin(y[2]) * n[0])]

            sol = solve_ivp(rhs, (a, b), y0, method="DOP853", rtol=rtol, atol=1e-14 * S, dense_output=dense)
            pieces.append((a, b, sol))
            y0 = sol.y[:, -1]
        return y0, pieces

    m_lin = sum(f[1] * a for a, f in zip(arcs, forces))
    span = 2.0 * abs(m_lin) + 0.5 * 2301.0 / S
    m0 = brentq(lambda m: integrate(m)[0][3], m_lin - span, m_lin + span, xtol=1e-15 * 2301.0 / S, rtol=1e-15)
    _, pieces = integrate(m0, dense=True)

    def at(s):
        out = np.zeros((len(s), 4))
        for i, si in enumerate(s):
            a, b, sol = next(p for p in pieces if p[0] <= si <= p[1])
            out[i] = sol.sol(si)
            out[i, 3] = out[i, 3] / _EI(si) + _kappa(si)
        return out

    return at


def test_profiles_are_the_members():
    """The constants of the segments: the member's EI(s), κ0(s) and their slopes at the quadrature points."""
    model = ContactModel(1, uniform=False)
    p = np.r_[40.0, np.zeros(7)]
    c = member_constants(BEAM, model, p, [S, 2000.0, 0.003])
    nq = 2 * (model.N + 2)
    sq = c[3 + 4 * nq:]
    np.testing.assert_allclose(sq, model.quadrature_arcs(p, S))
    np.testing.assert_allclose(c[3:3 + nq], _EI(sq), rtol=1e-14)
    np.testing.assert_allclose(c[3 + nq:3 + 2 * nq], -2301.0 / 200.0, rtol=1e-7)
    np.testing.assert_allclose(c[3 + 2 * nq:3 + 3 * nq], _kappa(sq), rtol=1e-14)
    np.testing.assert_allclose(c[3 + 3 * nq:3 + 4 * nq], 0.002 / 100.0, rtol=1e-6)


def _check(est, arcs, forces):
    forces = np.asarray(forces, float).reshape(-1, 2)
    assert est.success, est.message
    assert np.abs(est.arc - arcs).max() <= 1e-4 * S, (est.arc, arcs)
    size = np.linalg.norm(forces, axis=1)
    assert (np.linalg.norm(est.forces - forces, axis=1) <= 1e-5 * size).all(), (est.forces, forces)


def test_one_contact_from_points_on_a_tapered_precurved_member():
    f = np.array([-0.05, 0.2])
    s = np.linspace(5.0, S, 20)
    pts = shoot([60.0], [f])(s)[:, :2]
    _check(estimate_contact_forces(BEAM, pts, s, 1e-3), [60.0], [f])


def test_two_contacts_from_curvatures():
    arcs, forces = [30.0, 75.0], [np.array([0.03, -0.25]), np.array([-0.02, 0.15])]
    s = np.linspace(2.5, S, 40)
    ref = shoot(arcs, forces)(s)
    est = estimate_contact_forces(BEAM, curvatures=ref[:, 3], curvature_s=s, sigma_curvature=1e-5, contacts=2)
    _check(est, arcs, forces)


def test_one_contact_from_points_of_unknown_arc():
    """s=None: the point arcs are eliminated by variable projection on the non-uniform member too."""
    f = np.array([0.0, -0.15])
    s = np.linspace(10.0, S, 10)
    pts = shoot([45.0], [f])(s)[:, :2]
    _check(estimate_contact_forces(BEAM, pts, None, 1e-3), [45.0], [f])


def test_uniform_members_are_unchanged():
    """A uniform member keeps the uniform model (three constants), so its results are those of before."""
    from prbcas.estimation.contact_problem import ContactProblem
    from prbcas.estimation.observations import Observations

    obs = Observations.build(S, np.zeros((5, 2)), np.linspace(20, S, 5), 0.01, None, None, None)
    uniform = ContactProblem(Beam(S, 2301.0), obs, 1, False, np.zeros(3), np.zeros(2))
    assert uniform.model.uniform and uniform.constants(np.zeros(8)).shape == (3,)
    assert not ContactProblem(BEAM, obs, 1, False, np.zeros(3), np.zeros(2)).model.uniform
