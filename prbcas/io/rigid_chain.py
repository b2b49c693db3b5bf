"""A PRB model as a rigid multibody chain: the format-neutral layout that MJCF and URDF are written from.

Both :func:`prbcas.io.mjcf.to_mjcf` and :func:`prbcas.io.urdf.to_urdf` describe the same tree:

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

Units
-----
``units="mm"`` (default) keeps prbcas's consistent set: lengths mm, forces N, moments and stiffness
N·mm (k in N·mm/rad), time s; the consistent mass unit is then N·s²/mm = 1000 kg (the tonne) and
inertia t·mm². ``units="si"``: m, N, N·m/rad, kg, kg·m² (what ROS, REP 103, and Gazebo assume).
Angles are radians in both. Physical inputs that prbcas does not otherwise use are taken in SI
whatever the output units: ``linear_density`` in kg/m and ``gravity`` in m/s²; they are converted.

Mass
----
A PRB model is a static model: it has no mass. Rigid-body engines need positive mass and inertia on
every moving body, so by default each segment gets a *regularising* uniform-rod inertia whose moment
about its own joint is k_i·τ_r² (``regularising_time`` τ_r, default :data:`REGULARISING_TIME` = 0.1 ms:
a joint alone then has the natural period 2π·τ_r ≈ 0.6 ms). It does not disturb statics: at rest
(q̇ = 0) and without gravity the bias forces vanish and M(q)q̈ = τ_spring + Jᵀw, so the equilibria
(q̈ = 0) are exactly the PRB's whatever M. It cannot be made arbitrarily small for simulation: a spring
out of balance by Δφ accelerates its joint at about Δφ/τ_r², and MuJoCo declares a simulation
unstable (and resets it) once an acceleration exceeds 1e10 (mjMAXVAL); τ_r = 0.1 ms keeps that two
orders of magnitude away for Δφ up to 1 rad (1 µs fails on the first step). "Regularising" is
not "negligible against the real member": for the nitinol CTR tube of Section V-B (6.3e-4 kg/m) it
is 0.6-1.3 times the tube's own segment inertia at 3 DoF and 80-160 times at 10 DoF (the real
segments' time constants √(I/k) are 90-120 µs and 8-11 µs). So the default model is for statics and
for quasi-static damped simulation: with damping d_i >> k_i·τ_r the dynamics are overdamped and the
chain relaxes as the gradient flow d·q̇ = −∇V, independent of τ_r.

With ``linear_density`` ρ (kg/m) each segment is instead a uniform rod of mass ρ·l_i (lumped onto the
rigid segment: an approximation of the continuum's distributed mass), and ``gravity`` may be given.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from ..planar.chain import PRBModel

#: Default τ_r (s): the regularising inertia of a massless segment is k_i·τ_r² about its joint.
REGULARISING_TIME = 1e-4
#: Metres per model length unit, by ``units`` name.
METRES_PER_UNIT = {"mm": 1e-3, "si": 1.0}
#: Unit labels written into the files, by ``units`` name.
UNIT_LABELS = {
    "mm": {"length": "mm", "force": "N", "moment": "N*mm", "stiffness": "N*mm/rad", "damping": "N*mm*s/rad",
           "mass": "t (1000 kg, consistent with mm, N, s)", "inertia": "t*mm^2", "angle": "rad", "time": "s",
           "gravity": "mm/s^2"},
    "si": {"length": "m", "force": "N", "moment": "N*m", "stiffness": "N*m/rad", "damping": "N*m*s/rad",
           "mass": "kg", "inertia": "kg*m^2", "angle": "rad", "time": "s", "gravity": "m/s^2"},
}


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


@dataclass(frozen=True)
class BodySpec:
    """One rigid segment, in model units.

    Attributes
    ----------
    name : str
    offset : tuple of float
        Position of the body's frame (at its first joint) in its parent's frame.
    length : float
        Segment length along the body's +x axis.
    joints : tuple of JointSpec
        One joint about z (planar); spatial chains have their own layout,
        :mod:`prbcas.spatial.robot_layout`.
    mass : float
    com : tuple of float
        Centre of mass in the body frame.
    inertia : tuple of float
        Principal moments (about x, y, z) at the centre of mass; the body axes are principal axes.
    """

    name: str
    offset: tuple
    length: float
    joints: tuple
    mass: float
    com: tuple
    inertia: tuple


@dataclass(frozen=True)
class RigidChain:
    """A PRB model laid out as a serial rigid chain (see the module docstring).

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
    units : str
        ``"mm"`` or ``"si"``.
    gravity : tuple of float
        In model units (length/s²), base frame.
    radius : float
        Radius of the visual capsules/cylinders.
    massless : bool
        True when the masses are the regularising ones.
    regularising_time : float
        τ_r (s) of the regularising inertia (meaningful when ``massless``).
    """

    bodies: tuple
    base_length: float
    tip_position: tuple
    tip_angle: float
    units: str
    gravity: tuple
    radius: float
    massless: bool
    regularising_time: float

    @property
    def labels(self) -> dict:
        """Unit labels of this chain's numbers."""
        return UNIT_LABELS[self.units]


def check_units(units) -> str:
    """``units`` as a key of :data:`METRES_PER_UNIT`, or a ValueError saying what is allowed."""
    if not isinstance(units, str) or units.lower() not in METRES_PER_UNIT:
        raise ValueError(f"units must be one of {sorted(METRES_PER_UNIT)}, got {units!r}")
    return units.lower()


def per_joint(value, n: int, name: str, minimum: float = 0.0) -> np.ndarray:
    """A scalar or n values, finite and >= minimum."""
    if isinstance(value, (bool, str, bytes, dict)):
        raise ValueError(f"{name} must be a number or {n} numbers, got {value!r}")
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or {n} numbers, got {value!r}") from None
    if v.ndim == 0:
        v = np.full(n, float(v))
    if v.shape != (n,):
        raise ValueError(f"{name} must be a number or {n} numbers (one per joint), got shape {v.shape}")
    if not np.isfinite(v).all() or (v < minimum).any():
        raise ValueError(f"{name} must be finite and >= {minimum:g}, got {v.tolist()}")
    return v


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


def finite_vector3(value, name):
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be three numbers, got {value!r}") from None
    if v.shape != (3,) or not np.isfinite(v).all():
        raise ValueError(f"{name} must be three finite numbers, got {value!r}")
    return v


def rigid_chain(model, units: str = "mm", *, linear_density=None, gravity=None, damping=0.0,
                joint_limits=None, radius=None, regularising_time=REGULARISING_TIME) -> RigidChain:
    """Lay out a PRB model as a rigid chain in the requested units (see the module docstring).

    Parameters
    ----------
    model : PRBModel
        A planar PRB model (spatial models: :func:`prbcas.spatial.robot_layout.spatial_rigid_chain`).
    units : {"mm", "si"}
    linear_density : float or array_like (n,), optional
        Mass per length of each segment (kg/m). Default: massless (regularising inertia).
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
    units = check_units(units)
    n = model.dof
    scale = 1e-3 / METRES_PER_UNIT[units]  # model length units per mm
    mass_scale = METRES_PER_UNIT[units]  # model mass units per kg
    damping = per_joint(damping, n, "damping") * scale
    lower, upper = _limits(joint_limits, model)
    if gravity is not None and linear_density is None:
        raise ValueError("gravity needs linear_density (kg/m): a massless PRB model has no weight")
    g = np.zeros(3) if gravity is None else finite_vector3(gravity, "gravity") / METRES_PER_UNIT[units]
    if radius is None:
        radius = 0.01 * model.total_length
    if isinstance(radius, bool) or not isinstance(radius, numbers.Real) or not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"radius must be a positive number (mm), got {radius!r}")
    if isinstance(regularising_time, bool) or not isinstance(regularising_time, numbers.Real) or not (
            math.isfinite(regularising_time) and regularising_time > 0):
        raise ValueError(f"regularising_time must be a positive number of seconds, got {regularising_time!r}")
    lengths = model.lengths * scale
    k = model.stiffness * scale
    if linear_density is None:
        inertia_joint = k * float(regularising_time) ** 2  # about the joint
        mass = 3.0 * inertia_joint / lengths**2
    else:
        rho = per_joint(linear_density, n, "linear_density")
        if (rho <= 0).any():
            raise ValueError(f"linear_density must be positive (kg/m), got {rho.tolist()}")
        mass = rho * (model.lengths * 1e-3) * mass_scale
    r = radius * scale
    bodies = []
    offset = model.base_length * scale
    for i in range(n):
        transverse = mass[i] * lengths[i] ** 2 / 12.0
        axial = transverse if linear_density is None else 0.5 * mass[i] * r**2
        joint = JointSpec(f"joint_{i + 1}", (0.0, 0.0, 1.0), float(k[i]), float(model.phi0[i]),
                          float(damping[i]), float(lower[i]), float(upper[i]))
        bodies.append(BodySpec(f"link_{i + 1}", (float(offset), 0.0, 0.0), float(lengths[i]), (joint,),
                               float(mass[i]), (0.5 * float(lengths[i]), 0.0, 0.0),
                               (float(axial), float(transverse), float(transverse))))
        offset = lengths[i]
    return RigidChain(tuple(bodies), float(model.base_length * scale), (float(lengths[-1]), 0.0, 0.0),
                      float(model.tip_offset), units, tuple(float(v) for v in g), float(r),
                      linear_density is None, float(regularising_time))


def num(value) -> str:
    """A float as the shortest text that reads back to the same double (no rounding in the files)."""
    return repr(float(value))


def vec(values) -> str:
    """Space-separated :func:`num` of each value."""
    return " ".join(num(v) for v in values)
