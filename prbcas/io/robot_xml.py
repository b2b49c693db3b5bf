"""The XML both member kinds write their rigid chains in: numbers, the document, shared MJCF and URDF parts.

Numbers are written as the shortest text that reads back to the same double (:func:`num`,
:func:`vec`), so the files lose nothing. The element builders below write what the planar
(:mod:`prbcas.planar.mjcf`, :mod:`prbcas.planar.urdf`) and spatial (:mod:`prbcas.spatial.mjcf`,
:mod:`prbcas.spatial.urdf`) files have in common, attribute for attribute in the same order: the
MJCF head (compiler, option, units), world, segment capsules, inertials and tip site; the URDF
robot element, origins, revolute joints with limits, inertial links, cylinder visuals, the fixed tip
and the Gazebo spring blocks.
"""

from __future__ import annotations

import re
import unicodedata
import xml.etree.ElementTree as ET

#: XML namespace of the ``<prbcas:…>`` elements of a URDF.
NAMESPACE = "https://github.com/prbcas/prbcas/urdf"
#: Colours of the segments and of the base segment.
SEGMENT_RGBA, BASE_RGBA, TIP_RGBA = "0.2 0.45 0.8 1", "0.5 0.5 0.5 1", "0.85 0.2 0.2 1"


#: Characters an XML 1.0 document cannot hold (outside #x9 | #xA | #xD | [#x20-#xD7FF] | [#xE000-#xFFFD] |
#: [#x10000-#x10FFFF]): control characters such as NUL, lone surrogates, U+FFFE and U+FFFF.
_NOT_XML = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def check_xml_name(name, what: str = "name") -> str:
    """``name`` if it is a non-empty string an XML attribute carries unchanged, else a one-line ValueError.

    Refused: a name of only white space, any control character (NUL, tab, newline, DEL,
    U+0080-U+009F, ...: an XML parser drops or rewrites them in an attribute, or cannot read them at
    all), a lone surrogate and the non-characters U+FFFE/U+FFFF, which no XML document can hold.
    """
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"{what} must be a non-empty string, got {name!r}")
    for i, ch in enumerate(name):
        if _NOT_XML.match(ch) or unicodedata.category(ch) in ("Cc", "Cs"):
            raise ValueError(f"{what} must not contain control characters or lone surrogates: character "
                             f"{i} is U+{ord(ch):04X} in {name[:60]!r}")
    return name


def num(value) -> str:
    """A float as the shortest text that reads back to the same double (no rounding in the files)."""
    return repr(float(value))


def vec(values) -> str:
    """Space-separated :func:`num` of each value."""
    return " ".join(num(v) for v in values)


def xml_text(root: ET.Element) -> str:
    """The indented document of ``root`` with an XML declaration, as UTF-8 text.

    Raises ValueError if any text or attribute holds a character that no XML document can hold
    (ElementTree writes them unchecked, giving a file that is not well-formed).
    """
    ET.indent(root, space="  ")
    text = '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    bad = _NOT_XML.search(text)
    if bad:
        raise ValueError(f"the XML would hold U+{ord(bad.group()):04X}, which no XML document can hold "
                         f"(near {text[max(0, bad.start() - 40):bad.start()]!r})")
    return text


def robot_document(model, build, units, name: str, **options) -> str:
    """The document of ``build(model, units, name=name, **options)``, a writer's root element; ``name``
    (the robot's or MuJoCo model's) must be a non-empty string without control characters
    (:func:`check_xml_name`)."""
    check_xml_name(name)
    return xml_text(build(model, units, name=name, **options))


# -- MJCF --------------------------------------------------------------------------------------------
def mjcf_head(name: str, comment: str, chain, timestep: float, integrator: str):
    """``<mujoco>`` with the comment, ``<compiler>`` (radians, explicit inertias), ``<option>`` and the
    ``<custom>`` text ``prbcas_units``; returns (root, custom) for the caller to add to."""
    root = ET.Element("mujoco", model=name)
    root.append(ET.Comment(comment))
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    ET.SubElement(root, "option", timestep=num(timestep), integrator=integrator, gravity=vec(chain.gravity))
    custom = ET.SubElement(root, "custom")
    ET.SubElement(custom, "text", name="prbcas_units",
                  data=" ".join(f"{k}={v.split(' ')[0]}" for k, v in chain.labels.items()))
    return root, custom


def mjcf_world(root: ET.Element, chain) -> ET.Element:
    """``<worldbody>`` with the ``base`` site at the origin."""
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "site", name="base", pos="0 0 0", size=num(chain.radius))
    return world


def mjcf_capsule(parent, name: str, end, radius: float, rgba: str = SEGMENT_RGBA) -> None:
    """A visual-only capsule (no contacts) from the body origin to ``end``."""
    ET.SubElement(parent, "geom", name=name, type="capsule", fromto=vec((0, 0, 0, *end)),
                  size=num(radius), contype="0", conaffinity="0", group="1", rgba=rgba)


def mjcf_inertial(el, body) -> None:
    """The body's ``<inertial>``: centre of mass, mass and principal moments."""
    ET.SubElement(el, "inertial", pos=vec(body.com), mass=num(body.mass), diaginertia=vec(body.inertia))


def mjcf_tip(parent, chain, quat: str) -> None:
    """The ``tip`` site at the chain's tip position, turned by ``quat`` (MuJoCo's w, x, y, z)."""
    ET.SubElement(parent, "site", name="tip", pos=vec(chain.tip_position), quat=quat,
                  size=num(1.5 * chain.radius), rgba=TIP_RGBA)


# -- URDF --------------------------------------------------------------------------------------------
def urdf_robot(name: str, chain, what: str, notes: str, namespace: str = NAMESPACE) -> ET.Element:
    """``<robot>`` with ``prbcas:`` bound to ``namespace`` and the comment "prbcas {what}PRB model", the
    chain's units, then ``notes``."""
    ET.register_namespace("prbcas", namespace)
    root = ET.Element("robot", name=name)
    labels = chain.labels
    root.append(ET.Comment(f" prbcas {what}PRB model: units length {labels['length']}, stiffness "
                           f"{labels['stiffness']}, mass {labels['mass']}, angles {labels['angle']}. {notes}"))
    return root


def urdf_origin(parent, xyz, rpy=(0.0, 0.0, 0.0)) -> None:
    """``<origin xyz rpy>``."""
    ET.SubElement(parent, "origin", xyz=vec(xyz), rpy=vec(rpy))


def urdf_revolute(root, name: str, parent: str, child: str, axis, xyz, rpy=(0.0, 0.0, 0.0)) -> ET.Element:
    """A revolute ``<joint>`` about ``axis`` at ``xyz``/``rpy`` in ``parent``'s frame (limits to follow)."""
    joint = ET.SubElement(root, "joint", name=name, type="revolute")
    urdf_origin(joint, xyz, rpy)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    ET.SubElement(joint, "axis", xyz=vec(axis))
    return joint


def urdf_limit(joint, lower: float, upper: float, effort: float, velocity: float, damping: float) -> None:
    """``<limit>``, and ``<dynamics damping>`` when ``damping`` > 0."""
    ET.SubElement(joint, "limit", lower=num(lower), upper=num(upper), effort=num(effort), velocity=num(velocity))
    if damping > 0:
        ET.SubElement(joint, "dynamics", damping=num(damping), friction="0")


def urdf_link(root, body) -> ET.Element:
    """The body's ``<link>`` with its ``<inertial>`` (centre of mass, mass, principal moments)."""
    link = ET.SubElement(root, "link", name=body.name)
    inertial = ET.SubElement(link, "inertial")
    urdf_origin(inertial, body.com)
    ET.SubElement(inertial, "mass", value=num(body.mass))
    ixx, iyy, izz = body.inertia
    ET.SubElement(inertial, "inertia", ixx=num(ixx), ixy="0", ixz="0", iyy=num(iyy), iyz="0", izz=num(izz))
    return link


def urdf_cylinder(link, xyz, rpy, length: float, radius: float, material: str) -> None:
    """A ``<visual>`` cylinder (URDF cylinders lie along their local z) placed by ``xyz``/``rpy``."""
    visual = ET.SubElement(link, "visual")
    urdf_origin(visual, xyz, rpy)
    ET.SubElement(ET.SubElement(visual, "geometry"), "cylinder", radius=num(radius), length=num(length))
    ET.SubElement(visual, "material", name=material)


def urdf_tip(root, parent: str, xyz, rpy) -> None:
    """The fixed ``tip_joint`` and the ``tip`` link at ``xyz``/``rpy`` in ``parent``'s frame."""
    tip_joint = ET.SubElement(root, "joint", name="tip_joint", type="fixed")
    urdf_origin(tip_joint, xyz, rpy)
    ET.SubElement(tip_joint, "parent", link=parent)
    ET.SubElement(tip_joint, "child", link="tip")
    ET.SubElement(root, "link", name="tip")


def urdf_gazebo_springs(root, springs) -> None:
    """One ``<gazebo reference>`` block per (joint name, stiffness, reference) of ``springs``."""
    for name, stiffness, reference in springs:
        gz = ET.SubElement(root, "gazebo", reference=name)
        ET.SubElement(gz, "springStiffness").text = num(stiffness)
        ET.SubElement(gz, "springReference").text = num(reference)
