"""A PRB model as MJCF, the model format of the MuJoCo physics engine.

The chain of :mod:`prbcas.io.rigid_chain` becomes nested ``<body>`` elements, one per segment along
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
:mod:`prbcas.io.rigid_chain`, which also documents the regularising inertia of a massless model and
why it leaves the statics exact. A tip wrench [fx, fy, m] is applied at the site with
``mujoco.mj_applyFT(model, data, [fx, fy, 0], [0, 0, m], data.site_xpos[tip], body, data.qfrc_applied)``
(recompute the point after each ``mj_step1`` when simulating: the site moves).

Simulation: a massless PRB model has no dynamics of its own (the regularising inertia's undamped
oscillations, periods below a millisecond, mean nothing and make explicit stepping unstable). So by
default (``damping=None``) a massless model's joints get the damping d_i = k_i·τ_d,
τ_d = :data:`DEFAULT_RELAXATION_TIME` = 10 ms >> τ_r = 0.1 ms: with the default integrator
``implicitfast``, which treats joint damping implicitly, MuJoCo then runs the quasi-static gradient
flow d q̇ = −∇V of the PRB's potential and settles at its equilibrium (e.g. in ``mujoco.viewer``
under a mouse force). The time step must resolve the relaxation times d_i/k_i (the springs are
explicit: stable below about 2·d_i/k_i, less under loads that stiffen the chain); the default 0.1 ms
is 1% of τ_d. With ``linear_density`` the default damping is 0 (the member's own dynamics) and the
time step must resolve the segments' periods √(I/k) (microseconds for a CTR tube).

Geometry (capsules of ``radius``) is visual only: contype and conaffinity are 0 (a PRB chain is not a
contact model).

Spatial chains: :func:`to_mjcf` of a :class:`prbcas.spatial.SpatialPRBModel` writes one ``ball``
joint per spherical joint (exact kinematics, qpos = the quaternion of exp(φ̂_i)), with the anisotropic
springs exact through :class:`prbcas.spatial.mjcf.SpatialSprings` (MuJoCo's ball spring is one
scalar); see :mod:`prbcas.spatial.mjcf` for why not a hinge triplet and what is exact.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from ..planar.chain import PRBModel
from .rigid_chain import REGULARISING_TIME, RigidChain, num, rigid_chain, vec

#: Default time step (s) written into ``<option>``.
DEFAULT_TIMESTEP = 1e-4
#: τ_d (s): a massless model's default joint damping is d_i = k_i·τ_d (an overdamped relaxation).
DEFAULT_RELAXATION_TIME = 1e-2


def _quat_z(angle: float) -> str:
    """MuJoCo quaternion (w, x, y, z) of a rotation by ``angle`` (rad) about z."""
    return vec((math.cos(0.5 * angle), 0.0, 0.0, math.sin(0.5 * angle)))


def _capsule(parent, name: str, length: float, radius: float, rgba: str) -> None:
    ET.SubElement(parent, "geom", name=name, type="capsule", fromto=vec((0, 0, 0, length, 0, 0)),
                  size=num(radius), contype="0", conaffinity="0", group="1", rgba=rgba)


def _chain_mjcf(chain: RigidChain, name: str, timestep: float, integrator: str) -> ET.Element:
    labels = chain.labels
    root = ET.Element("mujoco", model=name)
    root.append(ET.Comment(
        f" prbcas PRB model: units length {labels['length']}, force {labels['force']}, "
        f"stiffness {labels['stiffness']}, damping {labels['damping']}, mass {labels['mass']}, "
        f"time {labels['time']}, angles {labels['angle']}. qpos = prbcas phi; springref = phi0. "
        + ("Massless PRB: regularising inertia k*tau^2 about each joint, tau = "
           f"{chain.regularising_time:g} s (statics exact). " if chain.massless else "")))
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    ET.SubElement(root, "option", timestep=num(timestep), integrator=integrator, gravity=vec(chain.gravity))
    custom = ET.SubElement(root, "custom")
    ET.SubElement(custom, "text", name="prbcas_units",
                  data=" ".join(f"{k}={v.split(' ')[0]}" for k, v in labels.items()))
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "site", name="base", pos="0 0 0", size=num(chain.radius))
    if chain.base_length > 0:
        _capsule(world, "base_segment", chain.base_length, chain.radius, "0.5 0.5 0.5 1")
    parent = world
    for body in chain.bodies:
        (joint,) = body.joints  # planar: one hinge about z per segment
        el = ET.SubElement(parent, "body", name=body.name, pos=vec(body.offset), quat=_quat_z(joint.reference))
        attrs = {"name": joint.name, "type": "hinge", "axis": vec(joint.axis), "ref": num(joint.reference),
                 "springref": num(joint.reference), "stiffness": num(joint.stiffness)}
        if joint.damping > 0:
            attrs["damping"] = num(joint.damping)
        ET.SubElement(el, "joint", attrs)
        ET.SubElement(el, "inertial", pos=vec(body.com), mass=num(body.mass), diaginertia=vec(body.inertia))
        _capsule(el, f"segment_{body.name.split('_')[-1]}", body.length, chain.radius, "0.2 0.45 0.8 1")
        parent = el
    ET.SubElement(parent, "site", name="tip", pos=vec(chain.tip_position), quat=_quat_z(chain.tip_angle),
                  size=num(1.5 * chain.radius), rgba="0.85 0.2 0.2 1")
    return root



#: Root builders of other model types, ``type → build(model, units, **options)``, registered by the
#: package that defines the type (:mod:`prbcas.spatial.mjcf` registers the spatial chain), so that
#: this module imports none of them. Filled once, at import of that package.
OTHER_WRITERS: dict = {}


def register_writer(model_type: type, build) -> None:
    """Let :func:`to_mjcf` write ``model_type`` models with ``build`` (returns the XML root element)."""
    OTHER_WRITERS[model_type] = build


def to_mjcf(model, units: str = "mm", *, linear_density=None, gravity=None, damping=None, radius=None,
            timestep: float = DEFAULT_TIMESTEP, integrator: str = "implicitfast",
            regularising_time: float = REGULARISING_TIME, name: str = "prbcas_prb",
            spatial_joints: str = "ball") -> str:
    """MJCF text of a PRB model (hinge chain with joint springs and a ``tip`` site).

    Parameters
    ----------
    model : PRBModel or SpatialPRBModel
        A planar PRB model (hinge chain), or a spatial one (ball joints, :mod:`prbcas.spatial.mjcf`).
    units : {"mm", "si"}
        "mm": prbcas's mm, N, N·mm/rad (mass in t); "si": m, N, N·m/rad, kg.
    linear_density : float or array_like (n,), optional
        Segment mass per length (kg/m). Default: massless, with the regularising inertia of
        :mod:`prbcas.io.rigid_chain`.
    gravity : array_like (3,), optional
        Gravity (m/s²) in the base frame; needs ``linear_density``. Default: zero.
    damping : float or array_like (n,), optional
        Joint damping (N·mm·s/rad, converted to ``units``). Default: k_i·τ_d with
        τ_d = :data:`DEFAULT_RELAXATION_TIME` for a massless model (see the module docstring), 0 with
        ``linear_density``; a spatial model's ball joints get the isotropic τ_d·max_j k_ij.
        Damping has no effect on statics (it acts only on q̇).
    radius : float, optional
        Visual capsule radius (mm). Default 1% of the total length.
    timestep : float
        ``<option timestep>`` (s).
    integrator : {"implicitfast", "implicit", "Euler", "RK4"}
    regularising_time : float
        τ_r (s): a massless model's segments get the inertia k_i·τ_r² about their joints
        (:mod:`prbcas.io.rigid_chain`; no effect on statics).
    name : str
        The ``<mujoco model>`` name.
    spatial_joints : {"ball", "hinge"}
        Spatial models only: one ball joint per spherical joint (default; qpos = quaternions of
        exp(φ̂_i)), or a Cardan hinge triplet (qpos = Cardan angles, native per-axis springs that are
        first-order only). Both have the exact kinematics, and the exact springs with
        :class:`prbcas.spatial.mjcf.SpatialSprings` (:mod:`prbcas.spatial.mjcf`).

    Returns
    -------
    str
        The MJCF document (UTF-8 text with an XML declaration). ``mujoco.MjModel.from_xml_string``
        loads it.

    Raises
    ------
    ValueError
        For a model that is not a PRB model or an option out of its range, saying what is allowed.
    """
    if isinstance(timestep, bool) or not isinstance(timestep, (int, float)) or not (
            math.isfinite(timestep) and timestep > 0):
        raise ValueError(f"timestep must be a positive number of seconds, got {timestep!r}")
    integrators = ("implicitfast", "implicit", "Euler", "RK4")
    if integrator not in integrators:
        raise ValueError(f"integrator must be one of {integrators}, got {integrator!r}")
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"name must be a non-empty string, got {name!r}")
    if isinstance(model, PRBModel):
        if spatial_joints != "ball":
            raise ValueError(f"spatial_joints applies to spatial models; a planar model has hinges about z "
                             f"(got spatial_joints={spatial_joints!r})")
        if damping is None:
            damping = DEFAULT_RELAXATION_TIME * model.stiffness if linear_density is None else 0.0
        chain = rigid_chain(model, units, linear_density=linear_density, gravity=gravity, damping=damping,
                            radius=radius, regularising_time=regularising_time)
        root = _chain_mjcf(chain, name, float(timestep), integrator)
    elif type(model) in OTHER_WRITERS:  # a spatial chain: its package registered the writer
        root = OTHER_WRITERS[type(model)](model, units, linear_density=linear_density, gravity=gravity, damping=damping,
                                 radius=radius, timestep=timestep, integrator=integrator,
                                 regularising_time=regularising_time, name=name,
                                 relaxation_time=DEFAULT_RELAXATION_TIME, joints=spatial_joints)
    else:
        raise ValueError(f"to_mjcf needs a prbcas PRBModel or a registered model type "
                         f"({', '.join(t.__name__ for t in OTHER_WRITERS) or 'none'}), got {type(model).__name__}")
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
