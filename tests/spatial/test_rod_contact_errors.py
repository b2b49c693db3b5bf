"""The spatial rod's obstacles: bad input gets one line; without contact the solve is the free one, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

import prbcas
from prbcas.obstacles import Circle, Cylinder, Point, Wall
from prbcas.spatial import Rod, solve_rod

ROD = Rod(50.0, 17.185, 13.2)
W = [0.0, 0.01, 0.01, 0.0, 0.0, 0.0]


@pytest.mark.parametrize("make, match", [
    (lambda: Wall([0.0, 1.0, 0.0], [0.0, 0.0, 0.0]), "Wall normal must be a nonzero direction"),
    (lambda: Wall([0.0, 1.0, 0.0], [0.0, 1.0]), "Wall point and normal must all be planar"),
    (lambda: Point([np.nan, 0.0, 1.0], 1.0), "Point center must be three finite numbers"),
    (lambda: Point([1.0, 0.0, 0.0, 2.0]), "two \\(planar\\) or three \\(spatial\\) finite numbers"),
    (lambda: Cylinder([0.0, 0.0], [1.0, 0.0, 0.0], 5.0), "Cylinder point must be three finite numbers"),
    (lambda: Cylinder([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 5.0), "Cylinder axis must be a nonzero direction"),
    (lambda: Cylinder([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], 0.0), "Cylinder radius must be a positive"),
    (lambda: Circle([0.0, 0.0, 0.0], 5.0), "Circle center must be two finite numbers"),
])
def test_spatial_obstacles_refuse_bad_input(make, match):
    with pytest.raises(ValueError, match=match) as err:
        make()
    assert "\n" not in str(err.value)


def test_spatial_gaps_and_normals():
    """The gaps of prbcas.obstacles at hand-computed points."""
    pts = np.array([[0.0, 3.0, 4.0], [1.0, 0.0, 0.0]])
    np.testing.assert_allclose(Point([0.0, 0.0, 0.0], 1.0).gaps(pts), [4.0, 0.0])
    np.testing.assert_allclose(Wall([0.0, 0.0, 2.0], [0.0, 0.0, -3.0]).gaps(pts), [-2.0, 2.0])
    tube = Cylinder([5.0, 0.0, 0.0], [2.0, 0.0, 0.0], 10.0)
    np.testing.assert_allclose(tube.gaps(pts), [5.0, 10.0])
    np.testing.assert_allclose(tube.normal(pts)[0], [0.0, -0.6, -0.8])
    np.testing.assert_allclose(Cylinder([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], 1.0, inside=False).gaps(pts), [4.0, -1.0])


@pytest.mark.parametrize("call, match", [
    (lambda: solve_rod(ROD, W, obstacles=[Wall((0.0, 5.0), (0.0, -1.0))]), "two-dimensional \\(planar only\\)"),
    (lambda: prbcas.solve_beam(prbcas.Beam.catheter(), [0.0, 0.01, 0.0], obstacles=[Point((25.0, 3.0, 0.0), 1.0)]),
     "three-dimensional: a planar member takes planar obstacles"),
    (lambda: solve_rod(ROD, W, obstacles=[Point((25.0, 0.5, 0.0), 1.0)]), "penetrated by the unloaded rod"),
    (lambda: solve_rod(ROD, W, obstacles=[Cylinder((0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 20.0)]),
     "penetrated by the unloaded rod"),
    (lambda: solve_rod(ROD, W, obstacles=[Point((25.0, 5.0, 0.0))]), "give the Point a radius"),
    (lambda: solve_rod(ROD, W, obstacles=[(1.0, 2.0, 3.0)]), "obstacles must be prbcas.obstacles Point/Wall/Cylinder"),
    (lambda: solve_rod(ROD, W, obstacles=[Wall((0.0, 0.0, 10.0), (0.0, 0.0, -1.0))], guess=np.zeros(3)),
     "guess must be a prbcas.spatial.RodSolution"),
    (lambda: solve_rod(ROD, [0.0, np.nan, 0.0, 0.0, 0.0, 0.0], obstacles=[Wall((0.0, 0.0, 10.0), (0.0, 0.0, -1.0))]),
     "finite"),
])
def test_bad_contact_input_gets_one_line(call, match):
    with pytest.raises(ValueError, match=match) as err:
        call()
    assert "\n" not in str(err.value)


def test_without_obstacles_and_without_contact_the_free_solve_bit_for_bit():
    free = solve_rod(ROD, W)
    none = solve_rod(ROD, W, obstacles=None)
    assert np.array_equal(free.z, none.z) and type(none) is type(free)
    far = solve_rod(ROD, W, obstacles=[Wall((0.0, 0.0, 30.0), (0.0, 0.0, -1.0)), Point((0.0, -20.0, 0.0), 2.0)])
    assert far.success and far.contacts == [] and far.penetration == 0.0
    assert np.array_equal(far.z, free.z)
