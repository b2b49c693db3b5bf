"""A planar PRB model as URDF, for Pinocchio, ROS (RViz, MoveIt) and Gazebo.

The chain of :mod:`prbcas.planar.robot_layout` becomes links ``base``, ``link_1`` … ``link_n`` and
``tip``, joined by ``<joint type="revolute">`` ``joint_1`` … ``joint_n`` about ``<axis xyz="0 0 1">``
and a fixed ``tip_joint``:

* Joint i's ``<origin>`` is a pure translation (l_{i-1} along the parent's x; l0 for joint 1) with
  ``rpy="0 0 0"``, so the URDF joint variable q_i **is** the prbcas angle φ_i (not φ_i − φ0_i): forward
  kinematics at q = φ equal :meth:`PRBModel.tip` and the tip Jacobian equals :meth:`PRBModel.jacobian`.
  The URDF's zero configuration is therefore the straight chain; the unloaded shape is q = φ0.
* ``tip_joint`` (fixed) puts the ``tip`` link l_n along link_n's x, turned by the tip offset φ_{n+1}
  about z (``rpy="0 0 φ_{n+1}"``): its frame is the tip pose of Eq. (6).
* Limits (``<limit lower upper>``): φ0_i ± π by default (a half turn either way from the unloaded
  angle, the whole range in which a relative angle is unique), or the given range (e.g. the range of
  the fitted φ over the training loads). ``effort`` is the largest spring torque inside the limits,
  k_i·max(φ0_i − lower, upper − φ0_i); ``velocity`` (:data:`prbcas.io.urdf.DEFAULT_VELOCITY_LIMIT`) is a
  placeholder that a static PRB model does not determine (URDF requires one).

URDF has no joint springs. The stiffness k_i and reference φ0_i are written twice, where tools read them:

* ``<gazebo reference="joint_i"><springStiffness>k_i</springStiffness><springReference>φ0_i``: the
  SDFormat extension that the URDF→SDF converter of Gazebo (classic and new) turns into the joint's
  ``axis/dynamics/spring_stiffness`` and ``spring_reference``; Gazebo reads them in SI, so use
  ``units="si"`` for Gazebo (and for ROS tools, which assume metres, REP 103);
* ``<prbcas:spring stiffness="k_i" reference="φ0_i" unit="...">`` inside each ``<joint>``, a custom
  element in the namespace :data:`prbcas.io.robot_xml.NAMESPACE` (urdfdom, hence Pinocchio and ROS,
  ignore unknown elements), plus ``<prbcas:model>`` with the units, DoF, tip offset and base length.

``prbcas export --format urdf`` also writes the JSON model file beside the URDF. Joint damping, when
given, is the standard ``<dynamics damping>`` (Pinocchio reads it into ``model.damping``). Mass is as
in MJCF: the regularising inertia by default, or ``linear_density`` (:mod:`prbcas.io.robot_layout`), or
the model's own link inertia (:meth:`PRBModel.with_inertia`) when it has one.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from ..io import robot_xml as rx
from .chain import PRBModel
from .robot_layout import RigidChain, rigid_chain


def _p(namespace: str, tag: str) -> str:
    return f"{{{namespace}}}{tag}"


def _segment_visual(link, length: float, radius: float, material: str) -> None:
    # URDF cylinders lie along z: turned onto the segment's x, centred on it
    rx.urdf_cylinder(link, (0.5 * length, 0.0, 0.0), (0.0, 0.5 * math.pi, 0.0), length, radius, material)


def _comment(chain: RigidChain) -> str:
    """What the file's comment says after the units: the joint variables, the springs, the mass."""
    mass = (f" Massless PRB: regularising inertia k*tau^2 about each joint, tau = {chain.regularising_time:g} s."
            if chain.massless else "")
    return ("Joint variable q_i = prbcas phi_i (zero = straight chain, unloaded = phi0). Springs: <prbcas:spring> "
            "in each joint and <gazebo> springStiffness/springReference." + mass + " ")


def planar_chain_urdf(chain: RigidChain, model: PRBModel, name: str, velocity_limit: float,
                      namespace: str) -> ET.Element:
    """The ``<robot>`` element of a planar rigid chain (module notes)."""
    root = rx.urdf_robot(name, chain, "", _comment(chain), namespace)
    labels = chain.labels
    ET.SubElement(root, _p(namespace, "model"), units=chain.units, dof=str(model.dof),
                  tip_offset=rx.num(model.tip_offset), base_length=rx.num(chain.base_length),
                  length_unit=labels["length"], stiffness_unit=labels["stiffness"])
    for material, rgba in (("prbcas_segment", rx.SEGMENT_RGBA), ("prbcas_base", rx.BASE_RGBA)):
        ET.SubElement(ET.SubElement(root, "material", name=material), "color", rgba=rgba)
    base = ET.SubElement(root, "link", name="base")
    if chain.base_length > 0:
        _segment_visual(base, chain.base_length, chain.radius, "prbcas_base")
    parent = "base"
    springs = []
    for body in chain.bodies:
        (spec,) = body.joints  # planar: one revolute joint about z per segment
        joint = rx.urdf_revolute(root, spec.name, parent, body.name, spec.axis, body.offset)
        effort = spec.stiffness * max(spec.reference - spec.lower, spec.upper - spec.reference)
        rx.urdf_limit(joint, spec.lower, spec.upper, effort, velocity_limit, spec.damping)
        ET.SubElement(joint, _p(namespace, "spring"), stiffness=rx.num(spec.stiffness),
                      reference=rx.num(spec.reference), unit=labels["stiffness"])
        springs.append((spec.name, spec.stiffness, spec.reference))
        link = rx.urdf_link(root, body)
        _segment_visual(link, body.length, chain.radius, "prbcas_segment")
        parent = body.name
    rx.urdf_tip(root, parent, chain.tip_position, (0.0, 0.0, chain.tip_angle))
    rx.urdf_gazebo_springs(root, springs)
    return root


def planar_urdf_root(model: PRBModel, units, *, joint_limits, linear_density, damping, radius, regularising_time,
                     name, velocity_limit, namespace) -> ET.Element:
    """Build the planar model's URDF tree (:func:`prbcas.io.urdf.to_urdf` validates the other options)."""
    chain = rigid_chain(model, units, linear_density=linear_density, damping=damping, joint_limits=joint_limits,
                        radius=radius, regularising_time=regularising_time)
    return planar_chain_urdf(chain, model, name, velocity_limit, namespace)
