"""Spatial joint rotations past π: the fit, the chain's springs and MuJoCo's springs continue the angle.

References: the planar fit and the planar chain (:class:`prbcas.PRBModel`), whose joint angles are
real numbers with no branch; an in-plane spatial case must reduce to them exactly.
"""

import numpy as np
import pytest

import prbcas
from prbcas.spatial import Rod, SpatialLoadSet, SpatialPRBModel, fit_prb
from prbcas.spatial.fit import chain_configuration
from prbcas.spatial.rotations import exp_np, log_so3, unwrap_rotation_vector

L, EI = 100.0, 1e3
KAPPA = np.deg2rad(356.0) / L  # an in-plane member that turns 356°


@pytest.fixture(scope="module")
def fits():
    """The planar and the spatial 2-DoF fit of the 356° member on in-plane loads (joint 2 turns 178° unloaded,
    past 180° under several loads)."""
    beam = prbcas.Beam(L, EI, curvature=KAPPA)
    rod = Rod(L, EI, 0.8 * EI, curvature=KAPPA)
    planar = prbcas.LoadSet.grid(fx=(-0.05, 0.05, 3), fy=(-0.05, 0.05, 3), m=(-2, 2, 3))
    with pytest.warns(prbcas.FitWarning):
        ref = prbcas.fit_prb(beam, planar, 2)
    sol = prbcas.spatial.solve_rods(rod, SpatialLoadSet.from_planar(planar))
    model = fit_prb(rod, solution=sol, dof=2, undetermined="continuum")
    return ref, model, sol, prbcas.solve_beams(beam, planar)


def test_spatial_fit_of_a_356_degree_member_is_the_planar_fit(fits):
    """Joint angles to 1e-8 rad (both continuum models agree to ~1e-12·S), stiffnesses to 1e-6 relative."""
    ref, model, sol, planar_sol = fits
    phi, _ = chain_configuration(sol, model.lengths, L)
    from prbcas.planar.fit.joints import inverse_kinematics
    s = np.array([0.0, L / 2, L])
    planar_phi = inverse_kinematics(planar_sol.shape(s))
    assert np.abs(phi).max() > np.pi  # the case at issue: a loaded joint past π
    assert np.abs(phi[..., 1] - planar_phi).max() <= 1e-8
    assert np.abs(phi[..., [0, 2]]).max() <= 1e-8
    assert np.abs(model.phi0[:, 1] - ref.phi0).max() <= 1e-8
    assert abs(model.tip_offset[1] - ref.tip_offset) <= 1e-8
    assert np.allclose(model.stiffness[:, 1], ref.stiffness, rtol=1e-6, atol=0)


def in_plane_pair(phi0_2=3.0):
    """A planar chain and its spatial twin (bending about d2 = the planar joint; anisotropic springs)."""
    l, k, phi0, off = np.array([4.0, 6.0]), np.array([30.0, 20.0]), np.array([0.3, phi0_2]), 0.2
    planar = prbcas.PRBModel(l, k, phi0, off)
    K = np.column_stack([1.7 * k, k, 0.6 * k])
    spatial = SpatialPRBModel(l, K, np.column_stack([0 * phi0, phi0, 0 * phi0]), [0.0, off, 0.0])
    return planar, spatial


def test_spring_torque_of_a_joint_past_pi_is_the_planar_one():
    """At φ_2 = 3.9 rad (past π) the spatial residual K(φ − φ0) − Jᵀw and torque are the planar ones."""
    planar, spatial = in_plane_pair()
    w = np.array([0.3, -0.4, 0.7])
    ws = SpatialLoadSet.from_planar(w[None]).wrenches[0]
    for phi in (np.array([0.5, 3.9]), np.array([-0.2, -3.6]), np.array([1.0, 7.0])):
        q = np.column_stack([0 * phi, phi, 0 * phi])
        tau = spatial.torques(q, ws)
        assert np.abs(tau[:, [0, 2]]).max() <= 1e-12
        assert np.allclose(tau[:, 1], planar.torques(phi, w), rtol=1e-12, atol=1e-12)
        r = spatial._fn("residual")(q.ravel(), ws, spatial.parameters)
        expect = planar.stiffness * (phi - planar.phi0) - planar.torques(phi, w)
        assert np.allclose(np.asarray(r).reshape(-1, 3)[:, 1], expect, rtol=1e-12, atol=1e-12)


def test_equilibrium_continued_past_pi_is_the_planar_one():
    """A tip moment turning joint 2 from 3.0 rad past π: the spatial equilibrium is the planar one."""
    planar, spatial = in_plane_pair()
    w = np.array([0.0, 0.0, 12.0])
    ref = planar.equilibrium(w)
    eq = spatial.equilibrium(SpatialLoadSet.from_planar(w[None]).wrenches[0])
    assert ref.success and eq.success and eq.phi[1, 1] > np.pi
    assert np.abs(eq.phi[:, 1] - ref.phi).max() <= 1e-9


def test_unwrap_picks_the_branch_nearest_the_reference():
    """exp of the unwrapped vector is the same rotation, and an angle walked past π is recovered."""
    rng = np.random.default_rng(3)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    walked = [0.0]
    for angle in np.linspace(0.0, 9.0, 40):  # past π and 2π
        R = exp_np(angle * axis)
        psi = log_so3(R, reference=walked[-1] * axis)
        assert np.allclose(exp_np(psi), R, atol=1e-12)
        walked.append(float(psi @ axis))
        assert abs(walked[-1] - angle) <= 1e-9
    with pytest.raises(ValueError, match="180"):
        log_so3(exp_np(np.pi * axis))
    assert np.allclose(unwrap_rotation_vector(np.zeros(3), 6.0 * axis), 2 * np.pi * axis)


def test_helix_joints_past_pi_turn_by_the_arc_of_their_segments():
    """An unloaded helix (constant body curvature u0) turns by exp(l û0) between the mid frames of two
    segments of length l, and every segment meets its chord alike, so an interior joint's rotation is
    that turn conjugated: its continued angle is l|u0| = 3.70 rad (past π; the principal branch would
    give 2π − 3.70). Tolerance: the continuum frames' discretisation error (~1e-9 here)."""
    u0, l = np.array([0.02, 0.03, 0.05]), 60.0
    rod = Rod(3 * l, 1e3, 800.0, curvature=tuple(u0))
    sol = prbcas.spatial.solve_rods(rod, SpatialLoadSet(np.zeros((1, 6))))
    phi, _ = chain_configuration(sol.unloaded, np.full(3, l), 3 * l)
    angle = l * np.linalg.norm(u0)
    assert angle > np.pi
    assert np.abs(np.linalg.norm(phi[1:], axis=1) - angle).max() <= 1e-7
    assert np.abs(phi[1] - phi[2]).max() <= 1e-7


@pytest.mark.parametrize("joints", ["ball", "hinge"])
def test_mujoco_springs_hold_a_joint_past_pi_at_the_prb_equilibrium(joints):
    """MJCF export: along prbcas's load path the joint passes π; MuJoCo's passive force + the SpatialSprings
    correction balances the tip wrench (1e-9 relative) at every step; the principal branch does not."""
    mujoco = pytest.importorskip("mujoco", reason="mujoco is not installed (pip install '.[robotics]')")
    from prbcas.spatial.mjcf import SpatialSprings, phi_of, qpos_of

    _, spatial = in_plane_pair()
    m = mujoco.MjModel.from_xml_string(prbcas.to_mjcf(spatial, spatial_joints=joints))
    d = mujoco.MjData(m)
    springs = SpatialSprings(m)
    sid = m.site("tip").id
    w = SpatialLoadSet.from_planar(np.array([[0.0, 0.0, 12.0]])).wrenches[0]

    def net(phi, wrench):
        d.qpos[:], d.qvel[:], d.qfrc_applied[:] = qpos_of(phi, joints), 0.0, 0.0
        mujoco.mj_forward(m, d)
        mujoco.mj_applyFT(m, d, wrench[:3], wrench[3:], d.site_xpos[sid].copy(), int(m.site_bodyid[sid]),
                          d.qfrc_applied)
        total = d.qfrc_passive + springs.correction(d.qpos) + d.qfrc_applied - d.qfrc_bias
        return np.abs(total).max() / np.abs(d.qfrc_applied).max()

    guess = spatial.phi0
    for lam in np.linspace(0.1, 1.0, 10):
        eq = spatial.equilibrium(lam * w, guess=guess)
        assert eq.success
        guess = eq.phi
        assert net(eq.phi, lam * w) <= 1e-9
    assert eq.phi[1, 1] > np.pi + 0.2
    assert np.abs(phi_of(qpos_of(eq.phi, joints), joints, reference=spatial.phi0) - eq.phi).max() <= 1e-12
    assert np.linalg.norm(phi_of(qpos_of(eq.phi, joints), joints)[1]) <= np.pi  # without a reference: principal
    springs.reset(np.zeros_like(spatial.phi0))  # continued from 0: the principal branch, the wrong spring
    assert net(eq.phi, w) > 1e-2
