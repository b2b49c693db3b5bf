"""Loads along a planar member against the small-deflection closed forms of a cantilever.

Uniform load q: tip deflection q L⁴/(8EI); point force P at a: P a²(3L − a)/(6EI); point moment M
at a: M a(2L − a)/(2EI) (Euler-Bernoulli, linear). The elastica's first nonlinear correction to the
tip deflection δ is relative O((δ/L)²) with a coefficient of order one; with δ/L = 1e-4 the
tolerance 10·(δ/L)² (1e-7 relative) bounds it with margin and is far above the solver's tolerance
(the discretisation error of the tip is superconvergent, O(h^2d), and round-off is 1e-13 relative).
Also Greenhill's buckling weight of a standing column, q_cr = 7.837·EI/L³: the stability check must
call the straight column stable just below it and unstable just above.
"""

from __future__ import annotations

import numpy as np
import pytest

import prbcas

L = 100.0
EPS = 1e-4  # δ/L
TOL = 10 * EPS**2


@pytest.fixture(scope="module")
def beam():
    return prbcas.Beam.tube(L, 50e3, 1.0, 0.5)


def _EI(beam):
    return float(beam.EI(np.array([1.0]))[0])


def test_uniform_load(beam):
    EI = _EI(beam)
    q = EPS * L * 8 * EI / L**4
    sol = prbcas.solve_beam(beam, [0.0, 0.0, 0.0], distributed=(0.0, -q))
    assert sol.success
    assert -sol.tip[1] == pytest.approx(q * L**4 / (8 * EI), rel=TOL)


def test_uniform_load_as_profile_and_along_x(beam):
    """The same load as a profile string of s, and a lateral load turned by 90° (beam along x: qx
    only stretches it, no deflection to first order)."""
    EI = _EI(beam)
    q = EPS * L * 8 * EI / L**4
    sol = prbcas.solve_beam(beam, [0.0, 0.0, 0.0], distributed=("0*s", f"-{q!r} + 0*s"))
    assert -sol.tip[1] == pytest.approx(q * L**4 / (8 * EI), rel=TOL)
    axial = prbcas.solve_beam(beam, [0.0, 0.0, 0.0], distributed=(q, 0.0))
    assert abs(axial.tip[1]) < 1e-12 * L


@pytest.mark.parametrize("a", [37.0, 50.0, 81.3, 100.0])
def test_point_force(beam, a):
    EI = _EI(beam)
    P = EPS * L * 6 * EI / (a * a * (3 * L - a))
    sol = prbcas.solve_beam(beam, [0.0, 0.0, 0.0], point_loads=[(a, 0.0, -P, 0.0)])
    assert sol.success
    assert -sol.tip[1] == pytest.approx(P * a * a * (3 * L - a) / (6 * EI), rel=TOL)


@pytest.mark.parametrize("a", [23.4, 50.0, 100.0])
def test_point_moment(beam, a):
    EI = _EI(beam)
    M = EPS * L * 2 * EI / (a * (2 * L - a))
    sol = prbcas.solve_beam(beam, [0.0, 0.0, 0.0], point_loads=[(a, 0.0, 0.0, M)])
    assert sol.success
    assert sol.tip[1] == pytest.approx(M * a * (2 * L - a) / (2 * EI), rel=TOL)
    assert sol.tip[2] == pytest.approx(M * a / EI, rel=TOL)  # the slope beyond a: M a/EI


def test_superposition_of_point_loads_and_weight(beam):
    """Linear theory superposes: two point forces, a moment and a uniform load together."""
    EI = _EI(beam)
    q, P1, P2, M = (EPS * EI / L**3) * np.array([2.0, 1.5, -0.7, 0.4 * L])
    a1, a2, am = 30.0, 72.5, 55.0
    sol = prbcas.solve_beam(beam, [0.0, 0.0, 0.0], distributed=(0.0, -q),
                            point_loads=[(a1, 0.0, -P1, 0.0), (a2, 0.0, -P2, 0.0), (am, 0.0, 0.0, M)])
    ref = (-q * L**4 / (8 * EI) - P1 * a1**2 * (3 * L - a1) / (6 * EI) - P2 * a2**2 * (3 * L - a2) / (6 * EI)
           + M * am * (2 * L - am) / (2 * EI))
    scale = q * L**4 / (8 * EI) + abs(P1) * L**3 / (3 * EI) + abs(P2) * L**3 / (3 * EI) + abs(M) * L**2 / (2 * EI)
    assert abs(sol.tip[1] - ref) <= TOL * scale


def test_greenhill_buckling_weight(beam):
    """A column standing on its base under its own weight (gravity along −x) buckles at
    q_cr = 7.837·EI/L³: the straight column is accepted just below and refused as unstable above."""
    q_cr = 7.837 * _EI(beam) / L**3
    below = prbcas.solve_beam(beam, [0.0, 0.0, 0.0], distributed=(-0.98 * q_cr, 0.0))
    above = prbcas.solve_beam(beam, [0.0, 0.0, 0.0], distributed=(-1.02 * q_cr, 0.0))
    assert below.success and below.status is prbcas.Status.SUCCESS
    assert not above.success and above.status is prbcas.Status.UNSTABLE
    assert "unstable" in above.message and "\n" not in above.message
    sweep = prbcas.solve_beams(beam, prbcas.LoadSet(np.zeros((2, 3)), distributed=[[-0.98 * q_cr, 0.0],
                                                                                   [-1.02 * q_cr, 0.0]]))
    assert list(sweep.success) == [True, False] and sweep.status[1] is prbcas.Status.UNSTABLE
