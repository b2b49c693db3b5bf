"""A planar PRB model as a rigid multibody chain: the format-neutral layout MJCF and URDF are written from.

Both :func:`prbcas.planar.mjcf.planar_mjcf_root` and :func:`prbcas.planar.urdf.planar_urdf_root`
(through :func:`prbcas.to_mjcf` and :func:`prbcas.to_urdf`) describe the same tree:

* ``base``: the clamp at the origin (the world in MuJoCo, the root link in URDF). A rigid base segment
  of length l0 (``PRBModel.base_length``, the classic 3R models) is part of it.
* ``link_i`` (i = 1..n): the rigid segment i, of length l_i along its local +x axis. Its frame sits at
  joint i, at the start of the segment (paper Fig. 2: joint 1 at the base), l_{i-1} along the parent's
  x axis (l0 for link_1).
* ``joint_i``: a revolute joint about the local +z axis whose variable **is** the prbcas relative angle
  φ_i (rad), so the absolute angle of link_i is θ̂_i = φ_1 + … + φ_i as in Eq. (5); its torsional
  spring has stiffness k_i and reference angle φ0_i: τ_i = −k_i (φ_i − φ0_i).
* ``tip``: a frame l_n along link_n's x axis, turned about z by the tip offset φ_{n+1}, so that its pose
  is p̂ = [x̂_n, ŷ_n, θ̂_n + φ_{n+1}] of Eq. (6).

Units, mass and the options are those of :mod:`prbcas.io.robot_layout`. The regularising inertia of a
massless segment is that of a uniform rod whose moment about its own joint is k_i·τ_r² (a joint
alone then has the natural period 2π·τ_r).

A model with inertia (:meth:`PRBModel.with_inertia`) is laid out with its own link masses m_i, centres
(a_i, b_i) and moments I_i about z (converted from kg, mm, kg·mm² to the output units); the body's
principal moments are then (m_i r²/2, I_i, I_i), of which only the one about z acts in the plane.
``linear_density`` is refused for such a model (it has its inertia already).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..io.robot_layout import (  # noqa: F401  (the names of prbcas.io.rigid_chain, the old path of this module)
    METRES_PER_UNIT,
    REGULARISING_FLOOR,
    REGULARISING_TIME,
    UNIT_LABELS,
    ChainLayout,
    SegmentSpec,
    check_units,
    finite_vector3,
    per_joint,
    physical_options,
    rod_inertia,
    units_scale,
)
from ..io.robot_xml import num, vec  # noqa: F401  (prbcas.io.rigid_chain.num, .vec)
from .chain import PRBModel
from .chain.member_loads import chain_arcs


@dataclass(frozen=True)
class JointSpec:
    """One revolute joint with its torsional spring, in model units.

    Attributes
    ----------
    name : str
    axis : tuple of float
        Unit rotation axis in the child body's frame ((0, 0, 1) for a planar chain).
    stiffness : float
        k (force·length/rad).
    reference : float
        Spring reference angle φ0 (rad); also the joint's value in the unloaded configuration.
    damping : float
        Viscous damping (force·length·s/rad), 0 when not requested.
    lower, upper : float
        Joint limits (rad).
    """

    name: str
    axis: tuple
    stiffness: float
    reference: float
    damping: float
    lower: float
    upper: float


@dataclass(frozen=True, kw_only=True)
class BodySpec(SegmentSpec):
    """One rigid segment along its local +x (:class:`~prbcas.io.robot_layout.SegmentSpec`), with

    Attributes
    ----------
    joints : tuple of JointSpec
        One joint about z (spatial chains have their own layout, :mod:`prbcas.spatial.robot_layout`).
    """

    joints: tuple


@dataclass(frozen=True, kw_only=True)
class RigidChain(ChainLayout):
    """A planar PRB model laid out as a serial rigid chain (module notes; the common fields are
    :class:`~prbcas.io.robot_layout.ChainLayout`'s).

    Attributes
    ----------
    bodies : tuple of BodySpec
        link_1 … link_n, each the child of the previous one (link_1 of the base).
    base_length : float
        l0, the rigid base segment (part of the base).
    tip_position : tuple of float
        The tip frame's origin in link_n's frame.
    tip_angle : float
        φ_{n+1} (rad): the tip frame's rotation about link_n's z axis.
    """

    bodies: tuple
    base_length: float
    tip_position: tuple
    tip_angle: float


def _limits(joint_limits, model: PRBModel):
    """(lower, upper) in rad: given, or φ0 ± π (a half turn either way from the unloaded angle)."""
    n = model.dof
    if joint_limits is None:
        return model.phi0 - math.pi, model.phi0 + math.pi
    if isinstance(joint_limits, (str, bytes, dict)) or len(joint_limits) != 2:
        raise ValueError(f"joint_limits must be a pair (lower, upper) of numbers or {n}-vectors (rad), "
                         f"got {joint_limits!r}")
    lower = per_joint(joint_limits[0], n, "joint_limits lower", minimum=-np.inf)
    upper = per_joint(joint_limits[1], n, "joint_limits upper", minimum=-np.inf)
    bad = np.flatnonzero(~((lower <= model.phi0) & (model.phi0 <= upper)))
    if bad.size:
        raise ValueError(f"joint_limits must contain the no-load angles φ0; joints {(bad + 1).tolist()} do not")
    return lower, upper


def arc_linear_density(model: PRBModel, linear_density):
    """The per-link density ρ_i·(σ_i − σ_{i−1})/l_i whose uniform-rod mass ρ'_i·l_i is the member's mass on
    link i's arc (module notes); ``linear_density`` unchanged when there is none, when the model has its own
    inertia, or when the links are their arcs (to round-off)."""
    if linear_density is None or getattr(model, "inertia", None) is not None \
            or model.info.get("joint_arc_lengths") is None:
        return linear_density
    ratio = np.diff(chain_arcs(model)) / model.lengths
    if np.all(np.abs(ratio - 1.0) <= 1e-12):
        return linear_density
    return per_joint(linear_density, model.dof, "linear_density") * ratio


def rigid_chain(model, units: str = "mm", *, linear_density=None, gravity=None, damping=0.0,
                joint_limits=None, radius=None, regularising_time=REGULARISING_TIME) -> RigidChain:
    """Lay out a PRB model as a rigid chain in the requested units (see the module docstring).

    Parameters
    ----------
    model : PRBModel
        A planar PRB model (spatial models: :func:`prbcas.spatial.robot_layout.spatial_rigid_chain`).
    units : {"mm", "si"}
    linear_density : float or array_like (n,), optional
        Mass per length of each segment (kg/m). Default: the model's own inertia if it has one
        (:meth:`PRBModel.with_inertia`), else massless (regularising inertia).
    gravity : array_like (3,), optional
        Gravity in the base frame (m/s²); needs ``linear_density``. Default: none.
    damping : float or array_like (n,)
        Joint viscous damping in prbcas units (N·mm·s/rad), converted to ``units``. Default 0.
    joint_limits : (lower, upper), optional
        Joint limits (rad), numbers or n-vectors containing φ0. Default φ0 ± π.
    radius : float, optional
        Visual radius (mm). Default 1% of the total length.
    regularising_time : float
        τ_r (s) of the regularising inertia k_i·τ_r² of a massless model (see the module docstring).

    Returns
    -------
    RigidChain
    """
    if not isinstance(model, PRBModel):
        raise ValueError(f"model must be a prbcas PRBModel, got {type(model).__name__}")
    units, scale = units_scale(units)
    n = model.dof
    damping = per_joint(damping, n, "damping") * scale
    lower, upper = _limits(joint_limits, model)
    own = getattr(model, "inertia", None)
    if own is not None and linear_density is not None:
        raise ValueError("linear_density applies to a model without inertia; this model carries its own "
                         "(PRBModel.with_inertia): leave linear_density out")
    # a model with inertia has weight: gravity is checked as if a density were given, the masses are its own
    # the member's mass on each link's arc (the chain's load mapping), the same in MJCF and URDF
    linear_density = arc_linear_density(model, linear_density)
    opts = physical_options(units, scale, model.lengths, model.total_length,
                            linear_density=1.0 if own is not None else linear_density,
                            gravity=gravity, radius=radius, regularising_time=regularising_time)
    lengths = model.lengths * scale
    k = model.stiffness * scale
    massless = opts.masses is None
    mass = 3.0 * (k * float(regularising_time) ** 2) / lengths**2 if massless else opts.masses
    coms = np.column_stack([0.5 * lengths, np.zeros(n)])
    if own is not None:
        kg = METRES_PER_UNIT[units] / 1e-3 / 1000.0  # model mass units per kg: 1e-3 (t) or 1 (kg)
        mass, coms = own.masses * kg, own.centres * scale
    bodies = []
    offset = model.base_length * scale
    for i in range(n):
        transverse, axial = rod_inertia(mass[i], lengths[i], opts.radius)
        if massless:
            # raised to the floor MuJoCo can hold (REGULARISING_FLOOR), the statics unchanged
            raise_by = max(1.0, REGULARISING_FLOOR / mass[i], REGULARISING_FLOOR / transverse)
            mass[i], transverse = mass[i] * raise_by, transverse * raise_by
            axial = transverse
        elif own is not None:
            transverse = own.inertias[i] * kg * scale**2
        joint = JointSpec(f"joint_{i + 1}", (0.0, 0.0, 1.0), float(k[i]), float(model.phi0[i]),
                          float(damping[i]), float(lower[i]), float(upper[i]))
        bodies.append(BodySpec(name=f"link_{i + 1}", offset=(float(offset), 0.0, 0.0), length=float(lengths[i]),
                               joints=(joint,), mass=float(mass[i]), com=(float(coms[i, 0]), float(coms[i, 1]), 0.0),
                               inertia=(float(axial), float(transverse), float(transverse))))
        offset = lengths[i]
    return RigidChain(bodies=tuple(bodies), base_length=float(model.base_length * scale),
                      tip_position=(float(lengths[-1]), 0.0, 0.0), tip_angle=float(model.tip_offset), units=units,
                      gravity=opts.gravity, radius=float(opts.radius), massless=massless,
                      regularising_time=float(regularising_time))
