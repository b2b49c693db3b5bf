"""A member MuJoCo can hold loads: the regularising inertia of a tiny massless chain is raised to the
floor MuJoCo accepts (prbcas.io.robot_layout.REGULARISING_FLOOR), and the statics stay exact."""

from __future__ import annotations

import numpy as np
import pytest

import prbcas

mujoco = pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def micro_model():
    beam = prbcas.Beam(0.1, EI=1e-9)  # a 0.1 mm flexure, EI 1e-9 N·mm²
    loads = prbcas.LoadSet.grid(fy=(0.0, 1e-8, 3), m=(0.0, 1e-9, 2))
    return prbcas.fit_prb(beam, loads, dof=3)


@pytest.mark.parametrize("units", ["mm", "si"])
def test_a_micro_flexure_loads_in_mujoco_and_its_springs_hold_the_prb_equilibrium(micro_model, units):
    m = mujoco.MjModel.from_xml_string(prbcas.to_mjcf(micro_model, units=units))  # refused before
    assert (m.body_mass[1:] >= 1e-12).all()
    d = mujoco.MjData(m)
    w = np.array([0.0, 5e-9, 0.0])  # N
    phi = micro_model.equilibrium(w).phi
    d.qpos[:] = phi
    mujoco.mj_forward(m, d)
    # at prbcas's equilibrium the joint springs balance the tip load's joint torques Jᵀw (the statics
    # do not depend on the inertia); in SI the moments are N·m, prbcas's N·mm / 1000
    tau = micro_model.jacobian(phi).T @ w * (1e-3 if units == "si" else 1.0)
    np.testing.assert_allclose(-d.qfrc_passive, tau, rtol=1e-9, atol=1e-12 * np.abs(tau).max())


@pytest.mark.parametrize("units", ["mm", "si"])
def test_a_micro_spatial_chain_loads_in_mujoco(units):
    rod = prbcas.spatial.Rod(0.1, 1e-9, 7.7e-10)
    loads = prbcas.spatial.SpatialLoadSet.spherical(f=(0.0, 1e-8, 2), directions=6, m=(0.0, 1e-9, 2))
    model = prbcas.spatial.fit_prb(rod, loads, dof=3, undetermined="continuum")
    m = mujoco.MjModel.from_xml_string(prbcas.to_mjcf(model, units=units))  # refused before
    assert (m.body_mass[1:] >= 1e-12).all() and (m.body_inertia[1:] >= 1e-12).all()
