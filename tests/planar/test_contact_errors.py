"""Bad input to the obstacles and the contact solve: one clear line each."""

from __future__ import annotations

import numpy as np
import pytest

import prbcas
from prbcas.obstacles import Circle, Point, Wall


@pytest.mark.parametrize("make, match", [
    (lambda: Wall([0.0, 1.0], [0.0, 0.0]), "Wall normal must be a nonzero direction"),
    (lambda: Wall([0.0, np.nan], [0.0, 1.0]), "Wall point must be two finite numbers"),
    (lambda: Point([np.nan, 0.0]), "Point center must be two finite numbers"),
    (lambda: Point([1.0, 0.0], -1.0), "Point radius must be a non-negative"),
    (lambda: Point([1.0, 0.0], np.nan), "Point radius must be a non-negative"),
    (lambda: Circle([0.0, 0.0], 0.0), "Circle radius must be a positive"),
    (lambda: Circle([0.0, 0.0], 5.0, inside="yes"), "Circle inside must be True or False"),
    (lambda: Point([True, 0.0]), "Point center must be two finite numbers"),
])
def test_obstacles_refuse_bad_input(make, match):
    with pytest.raises(ValueError, match=match) as err:
        make()
    assert "\n" not in str(err.value)


def test_gaps_and_normals():
    """The gaps of the module notes at hand-computed points."""
    pts = np.array([[3.0, 4.0], [0.0, 1.0]])
    np.testing.assert_allclose(Point([0.0, 0.0], 1.0).gaps(pts), [4.0, 0.0])
    np.testing.assert_allclose(Circle([0.0, 0.0], 10.0).gaps(pts), [5.0, 9.0])
    np.testing.assert_allclose(Wall([0.0, 2.0], [0.0, -2.0]).gaps(pts), [-2.0, 1.0])
    np.testing.assert_allclose(Circle([0.0, 0.0], 10.0).normal(pts)[0], [-0.6, -0.8])


def test_an_obstacle_the_unloaded_member_penetrates_is_refused():
    beam = prbcas.Beam.catheter()
    with pytest.raises(ValueError, match="penetrated by the unloaded member") as err:
        prbcas.solve_beam(beam, [0.0, 0.01, 0.0], obstacles=[Point([25.0, 0.5], 1.0)])
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="penetrated by the unloaded member"):
        prbcas.solve_beam(beam, [0.0, 0.01, 0.0], obstacles=[Wall([0.0, 1.0], [0.0, -1.0]), Point([25.0, 0.0])])


def test_obstacles_must_be_obstacles_and_the_member_planar():
    beam = prbcas.Beam.catheter()
    with pytest.raises(ValueError, match="obstacles must be prbcas.obstacles"):
        prbcas.solve_beam(beam, [0.0, 0.01, 0.0], obstacles=[(1.0, 2.0)])
    rod = prbcas.spatial.Rod(50.0, 17.185, 13.2)
    with pytest.raises(ValueError, match="solves a planar prbcas.Beam.*prbcas.spatial.solve_rod"):
        prbcas.solve_beam(rod, [0.0, 0.01, 0.0], obstacles=[Wall([0.0, 5.0], [0.0, -1.0])])
    with pytest.raises(ValueError, match="guess must be a prbcas.BeamSolution"):
        prbcas.solve_beam(beam, [0.0, 0.01, 0.0], guess=np.zeros(80), obstacles=[Wall([0.0, 5.0], [0.0, -1.0])])


def test_chain_equilibrium_takes_obstacles_and_spatial_rod_refuses_them():
    from prbcas.planar.chain.contact import chain_contact_equilibrium
    from prbcas.spatial import Rod, solve_rod

    beam = prbcas.Beam.catheter()
    model = prbcas.fit_prb(beam, prbcas.LoadSet.polar(f=(0, 0.004, 3), psi=(0, 6.28, 5), m=0.0), 3)
    wall = [Wall((0.0, -2.0), (0.0, 1.0))]
    w = [0.0, -0.02, 0.0]
    via_model = model.equilibrium(w, obstacles=wall)
    direct = chain_contact_equilibrium(model, w, wall)
    assert via_model.success and np.array_equal(via_model.phi, direct.phi) and via_model.contacts
    with pytest.raises(ValueError, match="not combined"):
        model.equilibrium(w, obstacles=wall, distributed=(0.0, -1e-4))
    with pytest.raises(ValueError, match="planar only"):
        solve_rod(Rod.from_beam(beam, GJ=10.0), [0, 0, 0, 0, 0, 0], obstacles=wall)
