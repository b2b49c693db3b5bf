"""In-plane contact of the spatial rod: the same as the planar member's contact solve.

The catheter's rod (:meth:`Rod.from_beam`) under an in-plane tip force against a wall and a post lying in
the plane z = 0 (3-vector obstacles) against the planar member's own contact solve (``prbcas.solve_beam``,
IPOPT's constrained energy minimisation then root finding on the planar collocation: nothing shared with
the rod's collocation or its active-set iteration). Both are exact to the collocations' accuracy, far below
the tolerance 1e-8·S of the tip and the contact arcs, and 1e-8 (relative) of the forces.
"""

from __future__ import annotations

import numpy as np
import pytest

import prbcas
from prbcas.obstacles import Point, Wall
from prbcas.spatial import Rod, solve_rod


@pytest.mark.parametrize("fy", [0.05, 0.1])
def test_wall_and_post_in_the_plane_match_the_planar_contact_solve(fy):
    """Without the obstacles the rod would go 24 mm (fy = 0.05 N) and 28 mm (0.1 N) beyond the wall: the rod's
    solve applies the load in steps, each from the last one's contacts."""
    beam = prbcas.Beam.catheter()
    S = beam.length
    rod = Rod.from_beam(beam, GJ=10.0)
    planar = prbcas.solve_beam(beam, [fy / 2, fy, 0.0], obstacles=[Wall((0.0, 8.0), (0.0, -1.0)),
                                                                   Point((25.0, 3.0), 1.0)])
    spatial = solve_rod(rod, [fy / 2, fy, 0.0, 0.0, 0.0, 0.0], obstacles=[Wall((0.0, 8.0, 0.0), (0.0, -1.0, 0.0)),
                                                                          Point((25.0, 3.0, 0.0), 1.0)])
    assert planar.success and spatial.success, spatial.message
    assert spatial.penetration <= 1e-9
    assert [c.kind for c in spatial.contacts] == [c.kind for c in planar.contacts] == ["point", "tip"]
    assert abs(spatial.tip_position[2]) <= 1e-12 * S  # stays in the plane
    assert np.abs(spatial.tip_position[:2] - np.asarray(planar.tip_position)[:2]).max() <= 1e-8 * S
    for a, b in zip(planar.contacts, spatial.contacts):
        assert a.obstacle == b.obstacle and abs(a.s - b.s) <= 1e-8 * S
        assert np.abs(b.force[:2] - a.force).max() <= 1e-8 * np.linalg.norm(a.force) and abs(b.force[2]) < 1e-12
        np.testing.assert_allclose(b.point[:2], a.point, atol=1e-8 * S)
