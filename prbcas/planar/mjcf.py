"""A planar PRB model as MJCF, the model format of the MuJoCo physics engine.

The chain of :mod:`prbcas.planar.robot_layout` becomes nested ``<body>`` elements, one per segment along
its local +x axis, each with one ``<joint type="hinge" axis="0 0 1">`` at its origin (the start of
the segment, paper Fig. 2) and ``<site name="tip">`` at the chain's tip:

* ``stiffness`` = k_i and ``springref`` = φ0_i: MuJoCo's passive joint spring −k_i(q_i − φ0_i) is the
  PRB's torsional spring, so ``qfrc_passive`` (``qfrc_spring``) is −K(φ − φ0) of Eq. (7).
* ``ref`` = φ0_i, with the body written turned by φ0_i about z: MuJoCo's joint variable ``qpos[i]`` is
  then the prbcas angle φ_i itself (not φ_i − φ0_i), ``qpos0`` (what ``mj_resetData`` gives) is the
  unloaded shape, and the XML's own pose is the unloaded chain.
* ``tip`` sits l_n along link_n's x axis, turned by the tip offset φ_{n+1} about z, so its frame is
  the tip pose p̂ = [x̂, ŷ, θ̂_{n+1}] of Eq. (6): position ``site_xpos``, angle atan2 of ``site_xmat``.
* ``<compiler angle="radian">``: every angle in the file is in radians.

Units are prbcas's (mm, N, N·mm/rad; mass in t) or SI with ``units="si"``: see
:mod:`prbcas.io.robot_layout`, which also documents the regularising inertia of a massless model and
why it leaves the statics exact. A tip wrench [fx, fy, m] is applied at the site with
``mujoco.mj_applyFT(model, data, [fx, fy, 0], [0, 0, m], data.site_xpos[tip], body, data.qfrc_applied)``
(recompute the point after each ``mj_step1`` when simulating: the site moves).

Simulation: a massless PRB model has no dynamics of its own (the regularising inertia's undamped
oscillations, periods below a millisecond, mean nothing and make explicit stepping unstable). So by
default (``damping=None``) a massless model's joints get the damping d_i = k_i·τ_d,
τ_d = :data:`prbcas.io.mjcf.DEFAULT_RELAXATION_TIME` = 10 ms >> τ_r = 0.1 ms: with the default
integrator ``implicitfast``, which treats joint damping implicitly, MuJoCo then runs the quasi-static
gradient flow d q̇ = −∇V of the PRB's potential and settles at its equilibrium (e.g. in
``mujoco.viewer`` under a mouse force). The time step must resolve the relaxation times d_i/k_i (the
springs are explicit: stable below about 2·d_i/k_i, less under loads that stiffen the chain); the
default 0.1 ms is 1% of τ_d. With ``linear_density``, or for a model with its own inertia
(:meth:`PRBModel.with_inertia`, docs/dynamics.md), the default damping is 0 (the member's own
dynamics; ``damping=`` still sets one) and the time step must resolve the chain's periods (its highest
frequency ``model.modes(model.dof)[-1]``; microseconds for a CTR tube).

Mass under gravity: with ``linear_density`` ρ, link i carries the member's mass on the arc it stands for,
ρ·(σ_i − σ_{i−1}) (σ the joints' arc positions, :func:`prbcas.planar.chain.member_loads.chain_arcs`), with
its centre of mass at mid-link: the chain maps a load at arc s to the same fraction of the link holding s,
so the weight of that arc, whose centroid is at mid-arc, acts at mid-link, and the settled MJCF model is
the chain's equilibrium under ``model.equilibrium(w, distributed=ρA·g)``. For arc links (σ_i − σ_{i−1} =
l_i) this is the uniform rod ρ·l_i; chord links (shorter than their arcs) get the arc's mass, not ρ·l_i.
The rigid base segment's arc (0, σ_0] is part of the clamp (its weight does no work on the chain either).

Geometry (capsules of ``radius``) is visual only: contype and conaffinity are 0 (a PRB chain is not a
contact model).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from ..io.robot_layout import REGULARISING_TIME
from ..io.robot_xml import BASE_RGBA, mjcf_capsule, mjcf_head, mjcf_inertial, mjcf_tip, mjcf_world, num, vec
from .chain import PRBModel
from .robot_layout import RigidChain, rigid_chain


def _quat_z(angle: float) -> str:
    """MuJoCo quaternion (w, x, y, z) of a rotation by ``angle`` (rad) about z."""
    return vec((math.cos(0.5 * angle), 0.0, 0.0, math.sin(0.5 * angle)))


def planar_chain_mjcf(chain: RigidChain, name: str, timestep: float, integrator: str) -> ET.Element:
    """The ``<mujoco>`` element of a planar rigid chain (module notes)."""
    labels = chain.labels
    root, _ = mjcf_head(name, (
        f" prbcas PRB model: units length {labels['length']}, force {labels['force']}, "
        f"stiffness {labels['stiffness']}, damping {labels['damping']}, mass {labels['mass']}, "
        f"time {labels['time']}, angles {labels['angle']}. qpos = prbcas phi; springref = phi0. "
        + ("Massless PRB: regularising inertia k*tau^2 about each joint, tau = "
           f"{chain.regularising_time:g} s (statics exact). " if chain.massless else "")), chain, timestep, integrator)
    world = mjcf_world(root, chain)
    if chain.base_length > 0:
        mjcf_capsule(world, "base_segment", (chain.base_length, 0, 0), chain.radius, BASE_RGBA)
    parent = world
    for body in chain.bodies:
        (joint,) = body.joints  # planar: one hinge about z per segment
        el = ET.SubElement(parent, "body", name=body.name, pos=vec(body.offset), quat=_quat_z(joint.reference))
        attrs = {"name": joint.name, "type": "hinge", "axis": vec(joint.axis), "ref": num(joint.reference),
                 "springref": num(joint.reference), "stiffness": num(joint.stiffness)}
        if joint.damping > 0:
            attrs["damping"] = num(joint.damping)
        ET.SubElement(el, "joint", attrs)
        mjcf_inertial(el, body)
        mjcf_capsule(el, f"segment_{body.name.split('_')[-1]}", (body.length, 0, 0), chain.radius)
        parent = el
    mjcf_tip(parent, chain, _quat_z(chain.tip_angle))
    return root


def planar_mjcf_root(model: PRBModel, units, *, linear_density, gravity, damping, radius, timestep, integrator,
                     regularising_time=REGULARISING_TIME, name="prbcas_prb", relaxation_time: float,
                     joints: str = "ball") -> ET.Element:
    """Build the planar model's MJCF tree (:func:`prbcas.io.mjcf.to_mjcf` validates the other options).

    ``joints`` is :func:`~prbcas.io.mjcf.to_mjcf`'s ``spatial_joints``, refused unless left at its
    default; ``damping=None`` gives a massless model the damping k_i·``relaxation_time``.
    """
    if joints != "ball":
        raise ValueError(f"spatial_joints applies to spatial models; a planar model has hinges about z "
                         f"(got spatial_joints={joints!r})")
    if damping is None:  # a model with mass (its own inertia or linear_density) has its own dynamics: undamped
        massless = linear_density is None and getattr(model, "inertia", None) is None
        damping = relaxation_time * model.stiffness if massless else 0.0
    chain = rigid_chain(model, units, linear_density=linear_density, gravity=gravity,
                        damping=damping, radius=radius, regularising_time=regularising_time)
    return planar_chain_mjcf(chain, name, float(timestep), integrator)
