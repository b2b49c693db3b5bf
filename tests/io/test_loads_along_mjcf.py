"""MJCF under gravity: the export of a planar PRB model with ``linear_density`` and ``gravity``, settled in
MuJoCo, is the chain's equilibrium under the same distributed weight (``model.equilibrium(0,
distributed=ρA·g)``); a chord link carries the member's mass on its arc, at mid-link.

Two independent checks against the chain's equilibrium (prbcas's O(n) Newton, accepted at a residual of
``ChainOptions.residual_tol`` = 1e-10 of max k·(1 + ‖Δφ‖∞) + ‖τ‖∞):

* **static**: the MJCF model held at the chain's φ, at rest: MuJoCo's spring torque minus its gravity
  bias force (qfrc_passive − qfrc_bias) is zero to that acceptance bound (MuJoCo's own round-off is
  ~1e-16 of it);
* **settled**: stepped from the unloaded shape with joint damping k·τ_d (overdamped: τ_d at least twice
  the whole member's √(I/k_min)) until max|q̇|·τ_d < 1e-11 rad. In the overdamped flow the distance left
  to the equilibrium is ‖H⁻¹D q̇‖ ≈ |q̇|·τ_d times ‖H⁻¹K‖, which the weight keeps within a factor of a few
  of 1 here; the tolerance on |qpos − φ| is 1e-9 rad, 100× the stopping value.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import prbcas

mujoco = pytest.importorskip("mujoco")

G = 9.80665
#: kg/m: heavy enough that the weight turns joint 1 by ~0.05 rad (the check is then not trivial).
RHO = 0.2
#: Settling: stop when max|q̇|·τ_d is below this (rad); tolerance on the angles (rad).
SETTLED, ANGLE_TOL = 1e-11, 1e-9
DIRECTIONS = [(0.0, -1.0), (1.0, 0.0), (-0.6, -0.8)]


def arc_model():
    """A curved 3-link chain of the CTR tube's size (27 mm), arc links."""
    return prbcas.PRBModel([9.0, 9.0, 9.0], [30.0, 25.0, 20.0], [0.3, 0.3, 0.3])


def chord_model():
    """The same joints on the member with chord links (shorter than their 9 mm arcs)."""
    return prbcas.PRBModel([8.97, 8.96, 8.95], [30.0, 25.0, 20.0], [0.3, 0.3, 0.3],
                           info={"links": "chord", "joint_arc_lengths": [0.0, 9.0, 18.0, 27.0]})


def weight(direction):
    return RHO * G * 1e-3 * np.asarray(direction)  # kg/m · m/s² = N/m → N/mm


def mj_model(model, direction):
    member_inertia = RHO * 27.0 * 1e-6 * 27.0**2 / 3.0  # t·mm² about the clamp
    tau = max(0.01, 2.0 * math.sqrt(member_inertia / model.stiffness.min()))
    xml = prbcas.to_mjcf(model, linear_density=RHO, gravity=(G * direction[0], G * direction[1], 0.0),
                         damping=tau * model.stiffness, timestep=2e-5)
    return mujoco.MjModel.from_xml_string(xml), tau


def settle(m, tau):
    data = mujoco.MjData(m)
    for _ in range(200):
        mujoco.mj_step(m, data, nstep=2000)
        if np.abs(data.qvel).max() * tau < SETTLED:
            return data
    pytest.fail(f"not settled: max|qvel| = {np.abs(data.qvel).max():.3g} rad/s")


@pytest.mark.parametrize("make", [arc_model, chord_model])
@pytest.mark.parametrize("direction", DIRECTIONS)
def test_the_mjcf_export_under_gravity_holds_and_settles_at_the_chains_equilibrium(make, direction):
    model = make()
    eq = model.equilibrium([0.0, 0.0, 0.0], distributed=tuple(weight(direction)))
    assert eq.success and eq.stable
    assert np.abs(eq.phi - model.phi0).max() > 1e-3  # the weight bends the chain
    m, tau = mj_model(model, direction)

    held = mujoco.MjData(m)
    held.qpos[:] = eq.phi
    mujoco.mj_forward(m, held)
    torque = model.stiffness * (eq.phi - model.phi0)
    bound = 1e-10 * (model.stiffness.max() * (1 + np.abs(eq.phi - model.phi0).max()) + np.abs(torque).max())
    assert np.abs(held.qfrc_passive - held.qfrc_bias).max() <= bound

    data = settle(m, tau)
    assert np.abs(data.qpos - eq.phi).max() <= ANGLE_TOL


def test_a_chord_link_carries_the_members_mass_on_its_arc_at_mid_link():
    model = chord_model()
    m, _ = mj_model(model, (0.0, -1.0))
    arcs = np.diff(model.info["joint_arc_lengths"])
    np.testing.assert_allclose(m.body_mass[1:], RHO * arcs * 1e-6, rtol=1e-12)  # kg/m · mm → t
    np.testing.assert_allclose(m.body_ipos[1:, 0], 0.5 * model.lengths, rtol=1e-12)
    np.testing.assert_allclose(m.body_mass[1:].sum(), RHO * 27.0 * 1e-6, rtol=1e-12)


def test_arc_links_and_massless_exports_keep_their_masses():
    """Arc links: ρ·l_i; no linear density: the regularising mass 3·k·τ_r²/l² of every export before."""
    arc = mujoco.MjModel.from_xml_string(prbcas.to_mjcf(arc_model(), linear_density=RHO))
    np.testing.assert_allclose(arc.body_mass[1:], RHO * 9.0 * 1e-6, rtol=1e-12)
    model = chord_model()
    bare = mujoco.MjModel.from_xml_string(prbcas.to_mjcf(model))
    np.testing.assert_allclose(bare.body_mass[1:], 3.0 * model.stiffness * 1e-4**2 / model.lengths**2, rtol=1e-12)


def test_urdf_chord_links_carry_the_members_mass_on_their_arcs_like_the_mjcf():
    """URDF and MJCF are written from one rigid chain: the same link masses ρ·(σ_i − σ_{i−1})."""
    import xml.etree.ElementTree as ET

    model = chord_model()
    root = ET.fromstring(prbcas.to_urdf(model, linear_density=RHO))
    masses = [float(link.find("inertial/mass").get("value")) for link in root.iter("link")
              if link.get("name", "").startswith("link_")]
    arcs = np.diff(model.info["joint_arc_lengths"])
    np.testing.assert_allclose(masses, RHO * arcs * 1e-6, rtol=1e-12)  # kg/m · mm → t
