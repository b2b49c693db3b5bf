"""``prbcas.solve_beams`` with obstacles: each load as ``solve_beam`` gives it; without obstacles the plain sweep."""

from __future__ import annotations

import numpy as np

import prbcas
from prbcas.planar import solve as planar_solve

S = 50.0


def test_sweep_against_a_wall_matches_the_single_solves_and_the_tip_statics():
    beam = prbcas.Beam.catheter()
    wall = prbcas.Wall((0.0, 5.0), (0.0, -1.0))
    W = np.array([[0.0, 0.001, 0.0], [0.0, 0.01, 0.0], [0.0, 0.05, 0.0]])
    res = prbcas.solve_beams(beam, W, obstacles=[wall])
    assert len(res) == 3 and res.success.all() and res.stable == [True, True, True]
    assert res.contacts[0] == []  # 0.001 N: the tip rises 2.4 mm, short of the wall
    for q in (1, 2):
        one = prbcas.solve_beam(beam, W[q], obstacles=[wall])
        np.testing.assert_allclose(res.tips[q], one.tip, rtol=0, atol=1e-9 * S)
        c = res.contacts[q][0]
        assert c.kind == "tip" and abs(res.tips[q][1] - 5.0) <= 1e-9
        # the statics of the whole member: the base moment balances the tip force and the wall's push
        arm = res[q].tip[0]
        assert abs(res[q].moment([0.0])[0] - (W[q, 1] + c.force[1]) * arm) <= 1e-9 * W[q, 1] * S


def test_sweep_without_obstacles_is_the_plain_sweep():
    beam = prbcas.Beam.catheter()
    W = np.array([[0.0, 0.001, 0.0], [0.002, 0.01, 0.1]])
    a = prbcas.solve_beams(beam, W)
    b = planar_solve.solve_beams(beam, W)
    assert np.array_equal(a.Z, b.Z)
