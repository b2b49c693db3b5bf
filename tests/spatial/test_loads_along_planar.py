"""In-plane loads along a spatial rod: the same as the planar member's, to the references' accuracy.

A planar Beam's rod (:meth:`Rod.from_beam`) under in-plane point wrenches (fx, fy, 0, 0, 0, m) and an in-plane
distributed force (qx, qy, 0) stays in the plane (z and the out-of-plane frame entries at round-off) and
matches an independent planar shooting solution of the elastica with the same loads,

    θ′ = κ0 + m/EI,  (x, y)′ = (cos θ, sin θ),  m′ = −(x′ n_y − y′ n_x),  m(s_j⁺) = m(s_j⁻) − m_j,  m(S) = M,

integrated by scipy (DOP853, rtol 1e-12) piecewise between the load arcs, m(0) from scipy.optimize.brentq.
Once ``prbcas.solve_beam`` takes ``point_loads`` and ``distributed`` the planar continuum is compared too.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import prbcas
from prbcas import Beam
from prbcas.spatial import Rod, SpatialLoadSet, solve_rod, solve_rods

BEAMS = {"straight": Beam(40.0, 120.0, 0.0), "curved": Beam(27.0, 40.0, 1.0 / 27.0)}
TIP = np.array([0.02, -0.03, 0.05])  # fx, fy, m
POINTS = [(0.35, (0.0, 0.08, -0.05)), (0.7, (-0.04, 0.0, 0.1))]  # (fraction of S, (fx, fy, m))
Q = (0.001, -0.002)  # N/mm


def planar_shooting(beam: Beam, tip, points, q):
    """(x, y, θ) at the tip of the elastica under the loads (module notes)."""
    S = beam.length
    q = np.asarray(q, float)

    def n(s):
        out = np.asarray(tip[:2], float) + q * (S - s)
        for sj, w in points:
            if sj > s:
                out = out + np.asarray(w[:2], float)
        return out

    def rhs(s, y):
        th, m = y[2], y[3]
        c, si = np.cos(th), np.sin(th)
        nx, ny = n(s)
        return [c, si, float(beam.curvature(np.array([s]))[0]) + m / float(beam.EI(np.array([s]))[0]),
                -(c * ny - si * nx)]

    arcs = sorted({0.0, S, *[sj for sj, _ in points]})

    def run(m0):
        y = np.array([0.0, 0.0, 0.0, m0])
        for a, b in zip(arcs[:-1], arcs[1:]):
            y = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
            y[3] -= sum(w[2] for sj, w in points if sj == b and b < S)
        return y

    m_tip = tip[2] + sum(w[2] for sj, w in points if sj == S)
    m0 = brentq(lambda m0: run(m0)[3] - m_tip, -5.0, 5.0, xtol=1e-14)
    return run(m0)[:3]


@pytest.mark.parametrize("name", sorted(BEAMS))
def test_in_plane_loads_match_the_planar_elastica(name):
    beam = BEAMS[name]
    S = beam.length
    rod = Rod.from_beam(beam, GJ=0.8 * float(beam.EI(np.array([0.0]))[0]))
    points = [(f * S, w) for f, w in POINTS]
    sol = solve_rod(rod, [TIP[0], TIP[1], 0, 0, 0, TIP[2]], solver="newton",
                    point_loads=[(s, w[0], w[1], 0, 0, 0, w[2]) for s, w in points], distributed=(*Q, 0.0))
    assert sol.success, sol.message
    x, y, th = planar_shooting(beam, TIP, points, Q)
    x0, y0, _ = planar_shooting(beam, np.zeros(3), [], (0.0, 0.0))
    assert np.hypot(x - x0, y - y0) > 0.1 * S  # large deflection from the unloaded tip
    p, R = sol.tip_position, sol.tip_rotation
    assert abs(p[2]) <= 1e-13 * S and np.abs(R[2, [0, 2]]).max() <= 1e-13  # stays in the plane
    assert np.abs(p[:2] - [x, y]).max() <= 1e-9 * S
    assert abs(np.arctan2(R[1, 2], R[0, 2]) - th) <= 1e-9


def test_planar_load_set_embedded_along_the_rod():
    """SpatialLoadSet.from_planar of a planar LoadSet with loads along: the same tips as one solve each."""
    beam = BEAMS["curved"]
    S = beam.length
    rod = Rod.from_beam(beam, GJ=70.0)
    tips = np.array([[0.0, 0.01, 0.0], [0.02, -0.03, 0.05]])
    planar = prbcas.LoadSet(tips, point_loads={0.5 * S: np.array([[0.0, 0.05, 0.0], [0.01, 0.02, -0.03]])},
                            distributed=Q)
    batch = solve_rods(rod, SpatialLoadSet.from_planar(planar))
    assert batch.success.all()
    for i in range(2):
        x, y, _ = planar_shooting(beam, tips[i], [(0.5 * S, planar.point_loads[0.5 * S][i])], Q)
        assert np.abs(batch.tip_positions[i, :2] - [x, y]).max() <= 1e-9 * S


def _solve_beam_takes_loads() -> bool:
    return {"point_loads", "distributed"} <= set(inspect.signature(prbcas.solve_beam).parameters)


@pytest.mark.skipif(not _solve_beam_takes_loads(), reason="prbcas.solve_beam does not take point_loads/distributed "
                    "on this branch yet (the planar continuum with loads along is built in parallel)")
@pytest.mark.parametrize("name", sorted(BEAMS))
def test_planar_and_spatial_continua_agree(name):
    beam = BEAMS[name]
    S = beam.length
    rod = Rod.from_beam(beam, GJ=70.0)
    points = [(f * S, w) for f, w in POINTS]
    planar = prbcas.solve_beam(beam, TIP, point_loads=[(s, *w) for s, w in points], distributed=Q)
    spatial = solve_rod(rod, [TIP[0], TIP[1], 0, 0, 0, TIP[2]], solver="newton",
                        point_loads=[(s, w[0], w[1], 0, 0, 0, w[2]) for s, w in points], distributed=(*Q, 0.0))
    assert planar.success and spatial.success
    assert np.abs(np.asarray(planar.tip_position)[:2] - spatial.tip_position[:2]).max() <= 1e-9 * S
