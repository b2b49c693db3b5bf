"""A spatial PRB model as URDF: each spherical joint is three revolute joints (Cardan x-y-z).

URDF has no ball joint and one joint per link, so spherical joint i becomes revolute joints
``joint_i_1`` (axis x = d1), ``joint_i_2`` (y = d2), ``joint_i_3`` (z = d3) joined by two massless
links ``link_i_a`` and ``link_i_b``; ``link_i`` carries segment i, whose frame is the PRB's segment
frame F_i (segment along local +z, :mod:`prbcas.spatial.robot_layout`). ``joint_1_1``'s origin turns the
base into the clamp's frame F_0 (``rpy`` of [d1 d2 d3] = [y z x]); ``joint_{i+1}_1`` sits l_i along
link_i's z; ``tip_joint`` (fixed) puts ``tip`` l_n along link_n's z, turned by exp(φ̂_{n+1}).

The coordinate map (exact, not an approximation)
------------------------------------------------
The URDF joint variables of joint i are Cardan angles q_i = (a, b, c) with
exp(φ̂_i) = Rx(a) Ry(b) Rz(c), so

    q_i = cardan_xyz(exp(φ̂_i)),   φ_i = log(Rx(a) Ry(b) Rz(c))

(:func:`urdf_configuration`, :func:`phi_of_urdf`). Forward kinematics are then identical; the map
is a diffeomorphism for |b| < π/2 (a Cardan triplet's gimbal lock at a 90° bend about d2 within one
joint, far beyond a fitted PRB joint's range; refused with a clear error). Velocities map by
ω_i = E(q_i) q̇_i = J_r(φ_i) φ̇_i, so the tip Jacobian with respect to φ is the URDF one times
blockdiag(E(q_i)⁻¹ J_r(φ_i)) (:func:`phi_rate_map`); at q = 0 that map is the identity.

Springs
-------
The PRB spring is diagonal on φ, not on q: its stiffness on the Cardan angles is
(∂φ/∂q)ᵀ K (∂φ/∂q), which is diagonal only at φ = 0. It is written where tools read it:

* ``<prbcas:spherical_spring joints="joint_i_1 joint_i_2 joint_i_3" stiffness="k1 k2 k3"
  reference="φ0" coordinates="rotation_vector">`` (exact; the custom namespace of
  :mod:`prbcas.io.robot_xml`, ignored by urdfdom, Pinocchio and ROS);
* ``<gazebo reference="joint_i_j"><springStiffness>k_ij</springStiffness><springReference>`` the
  Cardan angle of φ0: per-axis springs, an **approximation**: the unloaded shape is exact; under
  loads the equilibria agree to first order (error O(ε²)) only for a straight member (φ0 = 0), and
  with an error of first order for a precurved one (the missing off-diagonal stiffness; 8% of the
  tip deflection for the 4-DoF CTR model with the same per-axis springs in MuJoCo, see
  :mod:`prbcas.spatial.mjcf`). Not verified in Gazebo (not installed).

Limits: a and c within ±π, b within ±(π/2 − 1e-6) (the gimbal lock), ``effort`` the largest spring
torque k_ij·π (resp. k_ij·π/2); ``velocity`` a placeholder as for planar models.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from ..io import robot_xml as rx
from .chain import SpatialPRBModel
from .robot_layout import (
    SpatialRigidChain,
    cardan_configuration,
    cardan_rate_matrix,
    cardan_xyz,
    phi_of_cardan,
    right_jacobian,
    roll_pitch_yaw,
    rotation_matrix,
    spatial_rigid_chain,
)

#: Cardan axes of the revolute triplet, in the order composed: x (d1), y (d2), z (d3).
TRIPLET_AXES = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
#: What the file's comment says after the units.
COMMENT = ("Spherical joint i = revolute joint_i_1 (x), joint_i_2 (y), joint_i_3 (z): Cardan angles with "
           "exp(phi_i) = Rx Ry Rz (phi_i the prbcas rotation vector). Exact springs in <prbcas:spherical_spring> "
           "(diagonal K on phi); the <gazebo> per-axis springs are a first-order approximation. ")
#: Half-range of the middle (y) angle: just inside the Cardan singularity at ±π/2.
MIDDLE_LIMIT = 0.5 * math.pi - 1e-6


def urdf_configuration(phi) -> np.ndarray:
    """URDF joint variables (3n: a, b, c per joint) of joint rotation vectors φ (n, 3)."""
    return cardan_configuration(phi)


def phi_of_urdf(q) -> np.ndarray:
    """Joint rotation vectors (n, 3) of URDF joint variables (3n)."""
    return phi_of_cardan(q)


def phi_rate_map(phi) -> np.ndarray:
    """dq/dφ (3n × 3n, block diagonal E(q_i)⁻¹ J_r(φ_i)): J_prbcas = J_urdf · phi_rate_map(φ)."""
    phi = np.asarray(phi, dtype=float).reshape(-1, 3)
    q = cardan_configuration(phi).reshape(-1, 3)
    out = np.zeros((phi.size, phi.size))
    for i, (qi, p) in enumerate(zip(q, phi)):
        out[3 * i:3 * i + 3, 3 * i:3 * i + 3] = np.linalg.solve(cardan_rate_matrix(qi), right_jacobian(p))
    return out


def spatial_chain_urdf(chain: SpatialRigidChain, model: SpatialPRBModel, name: str, velocity_limit: float,
                       namespace: str) -> ET.Element:
    """The ``<robot>`` element of a spatial rigid chain (module notes)."""
    root = rx.urdf_robot(name, chain, "spatial ", COMMENT, namespace)
    labels = chain.labels
    ET.SubElement(root, f"{{{namespace}}}model", kind="spatial-prb", units=chain.units, dof=str(model.dof),
                  tip_offset=rx.vec(model.tip_offset), length_unit=labels["length"], stiffness_unit=labels["stiffness"],
                  coordinates="rotation_vector; urdf q_i = cardan_xyz(exp(phi_i))")
    ET.SubElement(ET.SubElement(root, "material", name="prbcas_segment"), "color", rgba=rx.SEGMENT_RGBA)
    ET.SubElement(root, "link", name="base")
    parent = "base"
    springs = []
    for i, body in enumerate(chain.bodies):
        parent = _triplet(root, chain, i, parent, velocity_limit, springs)
        spec = body.joint
        names = " ".join(f"joint_{i + 1}_{j + 1}" for j in range(3))
        ET.SubElement(root, f"{{{namespace}}}spherical_spring", joints=names, stiffness=rx.vec(spec.stiffness),
                      reference=rx.vec(spec.reference), coordinates="rotation_vector", unit=labels["stiffness"])
        link = rx.urdf_link(root, body)  # URDF cylinders lie along z, as the segment
        rx.urdf_cylinder(link, (0.0, 0.0, 0.5 * body.length), (0.0, 0.0, 0.0), body.length, chain.radius,
                      "prbcas_segment")
    rx.urdf_tip(root, parent, chain.tip_position, roll_pitch_yaw(chain.tip_rotation))
    rx.urdf_gazebo_springs(root, springs)
    return root


def _triplet(root, chain: SpatialRigidChain, i: int, parent: str, velocity_limit: float, springs: list) -> str:
    """Spherical joint i as revolute joints joint_i_1..3 (x, y, z) joined by the massless links
    link_i_a and link_i_b; appends their (name, k, Cardan φ0) to ``springs``, returns link_i's name."""
    body = chain.bodies[i]
    spec = body.joint
    q0 = cardan_xyz(rotation_matrix(spec.reference))
    children = [f"link_{i + 1}_a", f"link_{i + 1}_b", body.name]
    for j in range(3):
        name = f"joint_{i + 1}_{j + 1}"
        if j == 0:
            xyz, rpy = body.offset, (roll_pitch_yaw(chain.base_rotation) if i == 0 else (0.0, 0.0, 0.0))
        else:
            xyz, rpy = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        joint = rx.urdf_revolute(root, name, parent, children[j], TRIPLET_AXES[j], xyz, rpy)
        half = MIDDLE_LIMIT if j == 1 else math.pi
        rx.urdf_limit(joint, -half, half, spec.stiffness[j] * half, velocity_limit, spec.damping)
        springs.append((name, spec.stiffness[j], q0[j]))
        if j < 2:
            ET.SubElement(root, "link", name=children[j])  # massless: no <inertial>
        parent = children[j]
    return parent


def spatial_urdf_root(model: SpatialPRBModel, units, *, linear_density, damping, radius, regularising_time,
                      name, velocity_limit, namespace, joint_limits=None) -> ET.Element:
    """Build the spatial model's URDF tree (:func:`prbcas.io.urdf.to_urdf` validates the other options;
    ``joint_limits`` is refused: the Cardan angles get the fixed limits of the module notes)."""
    if joint_limits is not None:
        raise ValueError("joint_limits applies to planar models; a spatial model's Cardan angles get "
                         "fixed limits (±π, ±π/2 for the middle one)")
    chain = spatial_rigid_chain(model, units, linear_density=linear_density, damping=damping, radius=radius,
                                regularising_time=regularising_time)
    return spatial_chain_urdf(chain, model, name, velocity_limit, namespace)
