"""Planar and spatial PRB fits of the same member under the same in-plane loads along it agree.

The CTR inner tube (curved in its plane) under tip forces, a point wrench at 13.5 mm and a distributed force,
all in the plane, embedded in 3D by SpatialLoadSet.from_planar. In-plane loads give the spatial joints
φ = (0, φ_planar, 0) and the planar torques, so the spatial fit's d2-bending stiffness, φ0 and the chain's
equilibria are the planar fit's, to the agreement of the two continuum solvers (~1e-12·S; tolerances
1e-6 relative on stiffness, 1e-8 rad on angles, as the brief of the comparison asks).
"""

import numpy as np
import pytest

import prbcas
from prbcas.spatial import Rod, SpatialLoadSet, evaluate, fit_prb


def planar_loads():
    base = prbcas.LoadSet.grid(fx=(-5e-3, 5e-3, 3), fy=(-5e-3, 5e-3, 3), m=0.0)
    N = len(base)
    rng = np.random.default_rng(3)
    points = {13.5: np.c_[rng.uniform(-2e-3, 2e-3, (N, 2)), rng.uniform(-0.05, 0.05, N)]}
    return prbcas.LoadSet(base.wrenches, point_loads=points, distributed=rng.uniform(-2e-4, 2e-4, (N, 2)))


@pytest.fixture(scope="module")
def fits():
    beam, rod, loads = prbcas.Beam.ctr_inner_tube(), Rod.ctr_inner_tube(), planar_loads()
    spatial = SpatialLoadSet.from_planar(loads)
    return (beam, prbcas.fit_prb(beam, loads, 3), loads), (rod, fit_prb(rod, spatial, 3, undetermined="continuum"),
                                                            spatial)


def test_the_fitted_models_agree(fits):
    (_, planar, _), (_, spatial, _) = fits
    assert planar.info["loads_along_member"] and spatial.info["loads_along_member"]
    assert np.allclose(spatial.stiffness[:, 1], planar.stiffness, rtol=1e-6, atol=0)
    assert np.abs(spatial.phi0[:, 1] - planar.phi0).max() <= 1e-8
    assert np.abs(spatial.phi0[:, [0, 2]]).max() <= 1e-8
    assert np.allclose(spatial.info["joint_arc_lengths"], planar.info["joint_arc_lengths"], rtol=0, atol=1e-12)


def test_their_equilibria_under_the_loads_along_the_member_agree(fits):
    (_, planar, loads), (_, spatial, spatial_loads) = fits
    p, s = planar.equilibrium(loads), spatial.equilibrium(spatial_loads)
    assert np.all(p.success) and np.all(s.success)
    assert np.abs(s.phi[:, :, 1] - p.phi).max() <= 1e-8
    assert np.abs(s.phi[:, :, [0, 2]]).max() <= 1e-8


def test_their_errors_agree(fits):
    (beam, planar, loads), (rod, spatial, spatial_loads) = fits
    ep, es = prbcas.evaluate(planar, beam, loads), evaluate(spatial, rod, spatial_loads)
    assert es["e_x"] == pytest.approx(ep["e_x"], rel=1e-6) and es["e_y"] == pytest.approx(ep["e_y"], rel=1e-6)
    assert es["e_z"] <= 1e-9
    assert es["e_q"] == pytest.approx(ep["e_q"], rel=1e-6)
