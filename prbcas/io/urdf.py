"""A PRB model as URDF, for Pinocchio, ROS (RViz, MoveIt) and Gazebo.

The chain of :mod:`prbcas.io.rigid_chain` becomes links ``base``, ``link_1`` … ``link_n`` and ``tip``,
joined by ``<joint type="revolute">`` ``joint_1`` … ``joint_n`` about ``<axis xyz="0 0 1">`` and a fixed
``tip_joint``:

* Joint i's ``<origin>`` is a pure translation (l_{i-1} along the parent's x; l0 for joint 1) with
  ``rpy="0 0 0"``, so the URDF joint variable q_i **is** the prbcas angle φ_i (not φ_i − φ0_i): forward
  kinematics at q = φ equal :meth:`PRBModel.tip` and the tip Jacobian equals :meth:`PRBModel.jacobian`.
  The URDF's zero configuration is therefore the straight chain; the unloaded shape is q = φ0.
* ``tip_joint`` (fixed) puts the ``tip`` link l_n along link_n's x, turned by the tip offset φ_{n+1}
  about z (``rpy="0 0 φ_{n+1}"``): its frame is the tip pose of Eq. (6).
* Limits (``<limit lower upper>``): φ0_i ± π by default (a half turn either way from the unloaded
  angle, the whole range in which a relative angle is unique), or the given range (e.g. the range of
  the fitted φ over the training loads). ``effort`` is the largest spring torque inside the limits,
  k_i·max(φ0_i − lower, upper − φ0_i); ``velocity`` (:data:`DEFAULT_VELOCITY_LIMIT`) is a placeholder
  that a static PRB model does not determine (URDF requires one).

URDF has no joint springs. The stiffness k_i and reference φ0_i are written twice, where tools read them:

* ``<gazebo reference="joint_i"><springStiffness>k_i</springStiffness><springReference>φ0_i``: the
  SDFormat extension that the URDF→SDF converter of Gazebo (classic and new) turns into the joint's
  ``axis/dynamics/spring_stiffness`` and ``spring_reference``; Gazebo reads them in SI, so use
  ``units="si"`` for Gazebo (and for ROS tools, which assume metres, REP 103);
* ``<prbcas:spring stiffness="k_i" reference="φ0_i" unit="...">`` inside each ``<joint>``, a custom
  element in the namespace :data:`NAMESPACE` (urdfdom, hence Pinocchio and ROS, ignore unknown
  elements), plus ``<prbcas:model>`` with the units, DoF, tip offset and base length.

``prbcas export --format urdf`` also writes the JSON model file beside the URDF. Joint damping, when
given, is the standard ``<dynamics damping>`` (Pinocchio reads it into ``model.damping``). Mass is as
in MJCF: the regularising inertia by default, or ``linear_density``.

Spatial chains: :func:`to_urdf` of a :class:`prbcas.spatial.SpatialPRBModel` writes each spherical
joint as three revolute joints (Cardan x-y-z) joined by two massless links, with the exact map
between the URDF variables and the rotation vectors φ and the springs as documented in
:mod:`prbcas.spatial.urdf`.
"""

from __future__ import annotations

import math
import numbers
import xml.etree.ElementTree as ET

from ..planar.chain import PRBModel
from .rigid_chain import REGULARISING_TIME, RigidChain, num, rigid_chain, vec

#: XML namespace of the ``<prbcas:…>`` elements.
NAMESPACE = "https://github.com/prbcas/prbcas/urdf"
#: Placeholder joint velocity limit (rad/s): a static PRB model does not determine one.
DEFAULT_VELOCITY_LIMIT = 10.0


def _p(tag: str) -> str:
    return f"{{{NAMESPACE}}}{tag}"


def _origin(parent, xyz, rpy=(0.0, 0.0, 0.0)) -> None:
    ET.SubElement(parent, "origin", xyz=vec(xyz), rpy=vec(rpy))


def _cylinder_visual(link, length: float, radius: float, material: str) -> None:
    visual = ET.SubElement(link, "visual")
    _origin(visual, (0.5 * length, 0.0, 0.0), (0.0, 0.5 * math.pi, 0.0))  # URDF cylinders lie along z
    geometry = ET.SubElement(visual, "geometry")
    ET.SubElement(geometry, "cylinder", radius=num(radius), length=num(length))
    ET.SubElement(visual, "material", name=material)


def _chain_urdf(chain: RigidChain, model: PRBModel, name: str, velocity_limit: float) -> ET.Element:
    ET.register_namespace("prbcas", NAMESPACE)
    labels = chain.labels
    root = ET.Element("robot", name=name)
    root.append(ET.Comment(
        f" prbcas PRB model: units length {labels['length']}, stiffness {labels['stiffness']}, mass "
        f"{labels['mass']}, angles {labels['angle']}. Joint variable q_i = prbcas phi_i (zero = straight chain, "
        "unloaded = phi0). Springs: <prbcas:spring> in each joint and <gazebo> springStiffness/springReference."
        + (f" Massless PRB: regularising inertia k*tau^2 about each joint, tau = {chain.regularising_time:g} s."
           if chain.massless else "") + " "))
    ET.SubElement(root, _p("model"), units=chain.units, dof=str(model.dof), tip_offset=num(model.tip_offset),
                  base_length=num(chain.base_length), length_unit=labels["length"],
                  stiffness_unit=labels["stiffness"])
    for material, rgba in (("prbcas_segment", "0.2 0.45 0.8 1"), ("prbcas_base", "0.5 0.5 0.5 1")):
        ET.SubElement(ET.SubElement(root, "material", name=material), "color", rgba=rgba)
    base = ET.SubElement(root, "link", name="base")
    if chain.base_length > 0:
        _cylinder_visual(base, chain.base_length, chain.radius, "prbcas_base")
    parent = "base"
    gazebo_blocks = []
    for body in chain.bodies:
        (spec,) = body.joints  # planar: one revolute joint about z per segment
        joint = ET.SubElement(root, "joint", name=spec.name, type="revolute")
        _origin(joint, body.offset)
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=body.name)
        ET.SubElement(joint, "axis", xyz=vec(spec.axis))
        effort = spec.stiffness * max(spec.reference - spec.lower, spec.upper - spec.reference)
        ET.SubElement(joint, "limit", lower=num(spec.lower), upper=num(spec.upper), effort=num(effort),
                      velocity=num(velocity_limit))
        if spec.damping > 0:
            ET.SubElement(joint, "dynamics", damping=num(spec.damping), friction="0")
        ET.SubElement(joint, _p("spring"), stiffness=num(spec.stiffness), reference=num(spec.reference),
                      unit=labels["stiffness"])
        gazebo_blocks.append(spec)
        link = ET.SubElement(root, "link", name=body.name)
        inertial = ET.SubElement(link, "inertial")
        _origin(inertial, body.com)
        ET.SubElement(inertial, "mass", value=num(body.mass))
        ixx, iyy, izz = body.inertia
        ET.SubElement(inertial, "inertia", ixx=num(ixx), ixy="0", ixz="0", iyy=num(iyy), iyz="0", izz=num(izz))
        _cylinder_visual(link, body.length, chain.radius, "prbcas_segment")
        parent = body.name
    tip_joint = ET.SubElement(root, "joint", name="tip_joint", type="fixed")
    _origin(tip_joint, chain.tip_position, (0.0, 0.0, chain.tip_angle))
    ET.SubElement(tip_joint, "parent", link=parent)
    ET.SubElement(tip_joint, "child", link="tip")
    ET.SubElement(root, "link", name="tip")
    for spec in gazebo_blocks:
        gz = ET.SubElement(root, "gazebo", reference=spec.name)
        ET.SubElement(gz, "springStiffness").text = num(spec.stiffness)
        ET.SubElement(gz, "springReference").text = num(spec.reference)
    return root



#: Root builders of other model types, ``type → build(model, units, **options)``, registered by the
#: package that defines the type (:mod:`prbcas.spatial.urdf` registers the spatial chain), so that
#: this module imports none of them. Filled once, at import of that package.
OTHER_WRITERS: dict = {}


def register_writer(model_type: type, build) -> None:
    """Let :func:`to_urdf` write ``model_type`` models with ``build`` (returns the XML root element)."""
    OTHER_WRITERS[model_type] = build


def to_urdf(model, units: str = "mm", *, joint_limits=None, velocity_limit: float = DEFAULT_VELOCITY_LIMIT,
            linear_density=None, damping=0.0, radius=None, regularising_time: float = REGULARISING_TIME,
            name: str = "prbcas_prb") -> str:
    """URDF text of a PRB model (revolute chain, a ``tip`` link, springs as documented extensions).

    Parameters
    ----------
    model : PRBModel or SpatialPRBModel
        A planar PRB model, or a spatial one (revolute triplets, :mod:`prbcas.spatial.urdf`).
    units : {"mm", "si"}
        "mm": prbcas's mm, N, N·mm/rad (mass in t); "si": m, N, N·m/rad, kg (what ROS and Gazebo
        assume).
    joint_limits : (lower, upper), optional
        Joint limits (rad): numbers or n-vectors that contain φ0. Default φ0 ± π. Planar models only
        (a spatial model's Cardan angles get the limits of :mod:`prbcas.spatial.urdf`).
    velocity_limit : float
        ``<limit velocity>`` (rad/s), a placeholder (see the module docstring).
    linear_density : float or array_like (n,), optional
        Segment mass per length (kg/m). Default: massless with the regularising inertia.
    damping : float or array_like (n,)
        ``<dynamics damping>`` (N·mm·s/rad, converted to ``units``). Default 0 (not written).
    radius : float, optional
        Visual cylinder radius (mm). Default 1% of the total length.
    regularising_time : float
        τ_r (s) of a massless model's regularising inertia k_i·τ_r² (as in MJCF).
    name : str
        The ``<robot name>``.

    Returns
    -------
    str
        The URDF document (with an XML declaration); ``pinocchio.buildModelFromXML`` loads it.

    Raises
    ------
    ValueError
        For a model that is not a PRB model or an option out of its range, saying what is allowed.
    """
    if isinstance(velocity_limit, bool) or not isinstance(velocity_limit, numbers.Real) or not (
            math.isfinite(velocity_limit) and velocity_limit > 0):
        raise ValueError(f"velocity_limit must be a positive number (rad/s), got {velocity_limit!r}")
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"name must be a non-empty string, got {name!r}")
    if isinstance(model, PRBModel):
        chain = rigid_chain(model, units, linear_density=linear_density, damping=damping,
                            joint_limits=joint_limits, radius=radius, regularising_time=regularising_time)
        root = _chain_urdf(chain, model, name, float(velocity_limit))
    elif type(model) in OTHER_WRITERS:  # a spatial chain: its package registered the writer
        if joint_limits is not None:
            raise ValueError("joint_limits applies to planar models; a spatial model's Cardan angles get "
                             "fixed limits (±π, ±π/2 for the middle one)")
        root = OTHER_WRITERS[type(model)](model, units, linear_density=linear_density, damping=damping, radius=radius,
                                 regularising_time=regularising_time, name=name,
                                 velocity_limit=float(velocity_limit), namespace=NAMESPACE)
    else:
        raise ValueError(f"to_urdf needs a prbcas PRBModel or a registered model type "
                         f"({', '.join(t.__name__ for t in OTHER_WRITERS) or 'none'}), got {type(model).__name__}")
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
