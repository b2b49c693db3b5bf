"""Large deflections under loads along a planar member against an independent shooting solution.

The reference (:func:`shoot`) integrates the strong form of the elastica with dead loads, Eq. (1)-(3):
the internal force is known in closed form, n(s) = F + Σ_{s_j > s} f_j + q·(S − s) (uniform q), so

    θ′ = m/EI + κ0,  m′ = n_x sin θ − n_y cos θ,  x′ = cos θ,  y′ = sin θ,

from the clamped base with the unknown base moment m(0), piecewise between the load points by
``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-12; the internal moment drops by m_j across s_j), and
m(0) by ``scipy.optimize.newton`` so that m(S) is the tip moment. It shares nothing with the
collocation (an energy minimiser on polynomials). The tolerance is the issue's 1e-6·S; the two
agree to about 1e-10·S (the shooting's own accuracy), so 1e-6·S is a loose bound.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import newton

import prbcas

S = 100.0


def shoot(EI, kappa0, tip, points=(), q=(0.0, 0.0), at=()):
    """[x, y, θ, m] at the arcs ``at`` (len(at), 4) and the tip pose (3,): see the module notes."""
    points = sorted(points)
    q, F = np.asarray(q, dtype=float), np.asarray(tip[:2], dtype=float)

    def n_of(s):
        return F + q * (S - s) + sum((np.array(p[1:3]) for p in points if p[0] > s), np.zeros(2))

    def rhs(s, y):
        n = n_of(s)
        return [y[1] / EI + kappa0, n[0] * np.sin(y[0]) - n[1] * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])]

    cuts = sorted({0.0, *[p[0] for p in points if p[0] < S], S})

    def run(m0):
        y, sols = np.array([0.0, m0, 0.0, 0.0]), []
        for a, b in zip(cuts[:-1], cuts[1:]):
            sol = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=1e-12, atol=1e-13, dense_output=True)
            sols.append(sol)
            y = sol.y[:, -1].copy()
            y[1] -= sum(p[3] for p in points if p[0] == b and b < S)
        return y, sols

    m_tip = tip[2] + sum(p[3] for p in points if p[0] == S)
    m0 = newton(lambda m: run(m)[0][1] - m_tip, tip[2] + sum(p[3] for p in points), tol=1e-13, maxiter=200)
    end, sols = run(m0)
    rows = []
    for s in at:
        k = max(i for i, a in enumerate(cuts[:-1]) if a <= s)
        v = sols[k].sol(s) if s > cuts[k] or k == 0 else sols[k - 1].sol(s)  # the moment before the jump
        rows.append([v[2], v[3], v[0], v[1]])
    return np.array(rows), np.array([end[2], end[3], end[0]])


CASES = {
    "straight": dict(kappa0=0.0, tip=[0.1, -0.2, 1.0], q=(0.001, -0.003),
                     points=[(30.0, 0.2, 0.1, -2.0), (71.3, -0.1, 0.3, 1.0), (88.0, -0.15, -0.25, 0.0)]),
    "curved": dict(kappa0=0.008, tip=[-0.05, 0.1, -0.5], q=(-0.002, -0.004),
                   points=[(12.5, 0.3, -0.2, 1.5), (64.2, 0.0, -0.4, -1.0), (S, 0.1, 0.05, 0.5)]),
}


@pytest.fixture(scope="module")
def beams():
    return {name: prbcas.Beam.tube(S, 50e3, 1.0, 0.5, curvature=c["kappa0"]) for name, c in CASES.items()}


def _EI(beam):
    return float(beam.EI(np.array([1.0]))[0])


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("mesh", [None, prbcas.Mesh(24, 6)])
def test_tip_and_shape_at_the_load_points(beams, name, mesh):
    c, beam = CASES[name], beams[name]
    arcs = [p[0] for p in c["points"]]
    rows, tip = shoot(_EI(beam), c["kappa0"], c["tip"], c["points"], c["q"], at=arcs)
    sol = prbcas.solve_beam(beam, c["tip"], mesh, point_loads=c["points"], distributed=c["q"])
    assert sol.success
    assert abs(tip[2]) > 0.3  # large deflection: the tip turns by a good fraction of a radian
    assert np.abs(sol.tip[:2] - tip[:2]).max() <= 1e-6 * S
    assert abs(sol.tip[2] - tip[2]) <= 1e-6
    assert np.abs(sol.shape(arcs)[:, :2] - rows[:, :2]).max() <= 1e-6 * S
    assert np.abs(sol.shape(arcs)[:, 2] - rows[:, 2]).max() <= 1e-6


def test_internal_moment_and_force(beams):
    """m(s) by the statics of the solution (point forces, moments and the distributed force beyond s)
    against the shooting's state m(s); n(s) against its closed form."""
    c, beam = CASES["straight"], beams["straight"]
    at = [5.0, 29.0, 31.0, 50.0, 75.0, 95.0]
    rows, _ = shoot(_EI(beam), 0.0, c["tip"], c["points"], c["q"], at=at)
    sol = prbcas.solve_beam(beam, c["tip"], point_loads=c["points"], distributed=c["q"])
    scale = _EI(beam) / S
    assert np.abs(sol.moment(at) - rows[:, 3]).max() <= 1e-6 * scale
    n = sol.internal_force([50.0, 80.0])
    q = np.array(c["q"])
    assert np.allclose(n[0], np.array(c["tip"][:2]) + q * 50.0 + [-0.25, 0.05], rtol=0, atol=1e-12)
    assert np.allclose(n[1], np.array(c["tip"][:2]) + q * 20.0 + [-0.15, -0.25], rtol=0, atol=1e-12)
    assert sol.point_loads == sorted(tuple(map(float, p)) for p in c["points"])
    assert sol.distributed == pytest.approx(c["q"])


def test_sweep_matches_single_solves(beams):
    """A load set with point loads (per load) and a distributed force (per load): each sweep result is
    the solve of that load alone, and the shooting agrees."""
    beam = beams["straight"]
    rng = np.random.default_rng(3)
    N = 12
    W = np.column_stack([rng.uniform(-0.2, 0.2, N), rng.uniform(-0.2, 0.2, N), rng.uniform(-2, 2, N)])
    P1 = np.column_stack([rng.uniform(-0.2, 0.2, N), rng.uniform(-0.2, 0.2, N), np.zeros(N)])
    Q = np.column_stack([np.zeros(N), rng.uniform(-0.004, 0.004, N)])
    loads = prbcas.LoadSet(W, point_loads={40.0: P1, 70.0: np.array([0.0, 0.1, 0.5])}, distributed=Q)
    res = prbcas.solve_beams(beam, loads)
    assert res.success.all()
    for k in (0, 5, 11):
        pts = [(40.0, *P1[k]), (70.0, 0.0, 0.1, 0.5)]
        one = prbcas.solve_beam(beam, W[k], point_loads=pts, distributed=Q[k])
        assert np.abs(res.tips[k] - one.tip).max() <= 1e-9 * S
        _, tip = shoot(_EI(beam), 0.0, W[k], pts, Q[k])
        assert np.abs(res.tips[k, :2] - tip[:2]).max() <= 1e-6 * S
        assert res[k].point_loads == [tuple(map(float, p)) for p in pts]
    assert np.abs(res.moment([60.0])[:, 0] - np.array([res[k].moment([60.0])[0] for k in range(N)])).max() < 1e-9
