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


# -- the tests --------------------------------------------------------------------------------------
import pytest  # noqa: E402

from prbcas import Beam, estimate_contact_forces, solve_beam  # noqa: E402
from prbcas.estimation.contact_model import ContactModel  # noqa: E402

TUBE = Beam.tube(100.0, 50e3, 1.0, 0.5)  # S = 100 mm, EI = 2301 N·mm², force scale EI/S² = 0.23 N
S, EI = TUBE.length, float(TUBE.EI(0.0))
ARCS20 = np.linspace(5.0, 100.0, 20)


def _check(est, arcs, forces, tip=None):
    """The issue's bounds: arcs within 1e-4·S, forces within 1e-5 of their size."""
    assert est.success, est.message
    assert est.observable.all() and est.prior is None, est.message
    assert np.abs(est.arc - arcs).max() <= 1e-4 * S, est.arc - arcs
    size = np.abs(forces).max()
    assert np.abs(est.forces - forces).max() <= 1e-5 * size, est.forces - forces
    if tip is not None:
        assert np.abs(est.tip_wrench - tip).max() <= 1e-5 * np.abs(tip).max(), est.tip_wrench - tip


@pytest.mark.parametrize("known", [True, False], ids=["arcs-known", "arcs-unknown"])
def test_one_contact_noise_free_points(known):
    f = np.array([0.15, 0.4])
    at = shoot(S, EI, [63.0], [f])
    est = estimate_contact_forces(TUBE, at(ARCS20)[:, :2], ARCS20 if known else None, 1e-4)
    _check(est, [63.0], f[None])
    assert est.covariance.shape == (3, 3) and est.std.shape == (3,) and est.tip_wrench.tolist() == [0, 0, 0]


def test_one_contact_noise_free_curvatures_with_weight_and_free_tip():
    """A fibre's curvatures, a known weight, and the tip wrench estimated too."""
    f, tip, q = np.array([-0.2, 0.5]), np.array([0.05, -0.1, 2.0]), np.array([0.0, -2e-3])
    at = shoot(S, EI, [41.0], [f], tip=tip, q=q)
    sk = np.linspace(1.0, 99.0, 30)
    est = estimate_contact_forces(TUBE, curvatures=at(sk)[:, 3], curvature_s=sk, sigma_curvature=1e-6,
                                  tip="free", distributed=q)
    _check(est, [41.0], f[None], tip)
    assert est.covariance.shape == (6, 6)


def test_two_contacts_noise_free_points():
    f = np.array([[0.15, 0.4], [-0.3, -0.2]])
    at = shoot(S, EI, [35.0, 80.0], f)
    est = estimate_contact_forces(TUBE, at(ARCS20)[:, :2], ARCS20, 1e-4, contacts=2)
    _check(est, [35.0, 80.0], f)


def test_forward_model_against_shooting_and_solve_beam():
    """The segmented spectral elastica against the shooting and prbcas.solve_beam (knot at the load)."""
    f, tip = np.array([0.1, 0.3]), np.array([0.05, -0.02, 1.0])
    model = ContactModel(1)
    p = np.r_[40.0, f, tip, 0.0, 0.0]
    z, ok = model.solve(p, np.array([S, EI, 0.0]))
    assert ok
    s = np.linspace(0.0, S, 9)
    out = model.observe(z, p, np.array([S, EI, 0.0]), s, derivatives=False)[0]
    ref = shoot(S, EI, [40.0], [f], tip=tip)(s)
    assert np.abs(out[:2].T - ref[:, :2]).max() <= 1e-11 * S
    assert np.abs(out[3] - ref[:, 3]).max() <= 1e-9 * np.abs(ref[:, 3]).max()
    sol = solve_beam(TUBE, tip, point_loads=[(40.0, *f, 0.0)])
    assert np.abs(out[:3].T - sol.shape(s)).max() <= 1e-11 * S


def test_arc_derivative_against_central_differences():
    """d[x, y, θ, θ′]/ds_c by the implicit-function theorem against central differences of converged
    solves (step h = 1e-4·S: truncation ~h²·|d³/ds³| ~ 1e-8, rounding ~1e-13/h ~ 1e-9, relative)."""
    model, c = ContactModel(1), np.array([S, EI, 0.0])
    p = np.r_[55.0, 0.2, -0.3, 0.0, 0.0, 0.0, 0.0, 0.0]
    s = np.array([20.0, 54.0, 56.0, 90.0, 100.0])
    z, _ = model.solve(p, c)
    _, d = model.observe(z, p, c, s)
    h = 1e-4 * S
    vals = []
    for sign in (1, -1):
        q = p.copy()
        q[0] += sign * h
        zq, ok = model.solve(q, c, z)
        assert ok
        vals.append(model.observe(zq, q, c, s, derivatives=False)[0])
    fd = (vals[0] - vals[1]) / (2 * h)
    assert np.abs(d[..., 0] - fd).max() <= 1e-6 * np.abs(fd).max(), np.abs(d[..., 0] - fd).max()
