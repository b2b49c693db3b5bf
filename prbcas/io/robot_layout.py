"""What the rigid-chain layouts of both member kinds share: units, mass, option checks, the base records.

A PRB model is written for rigid-body tools (MJCF, URDF) from a format-neutral layout of its chain:
:func:`prbcas.planar.robot_layout.rigid_chain` (hinges about z, segments along local x) and
:func:`prbcas.spatial.robot_layout.spatial_rigid_chain` (spherical joints, segments along local z).
Both lay out their chain with the units, mass and options described here.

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
every moving body, so by default each segment gets a *regularising* inertia of the order k·τ_r²
(``regularising_time`` τ_r, default :data:`REGULARISING_TIME` = 0.1 ms: a joint alone then has a
natural period of about 2π·τ_r ≈ 0.6 ms; each layout says which moment). It does not disturb statics:
at rest (q̇ = 0) and without gravity the bias forces vanish and M(q)q̈ = τ_spring + Jᵀw, so the
equilibria (q̈ = 0) are exactly the PRB's whatever M. It cannot be made arbitrarily small for
simulation: a spring out of balance by Δφ accelerates its joint at about Δφ/τ_r², and MuJoCo declares
a simulation unstable (and resets it) once an acceleration exceeds 1e10 (mjMAXVAL); τ_r = 0.1 ms keeps
that two orders of magnitude away for Δφ up to 1 rad (1 µs fails on the first step). "Regularising" is
not "negligible against the real member": for the nitinol CTR tube of Section V-B (6.3e-4 kg/m) it
is 0.6-1.3 times the tube's own segment inertia at 3 DoF and 80-160 times at 10 DoF (the real
segments' time constants √(I/k) are 90-120 µs and 8-11 µs). So the default model is for statics and
for quasi-static damped simulation: with damping d_i >> k_i·τ_r the dynamics are overdamped and the
chain relaxes as the gradient flow d·q̇ = −∇V, independent of τ_r.

With ``linear_density`` ρ (kg/m) each segment is instead a uniform rod of mass ρ·l_i (lumped onto the
rigid segment: an approximation of the continuum's distributed mass), and ``gravity`` may be given. The
planar MJCF writer gives a link the member's mass on the arc it stands for instead (ρ·(σ_i − σ_{i−1}),
the same for arc links, more for chord links: :mod:`prbcas.planar.mjcf`), so that its gravity is the
chain's distributed weight.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

#: Default τ_r (s): the regularising inertia of a massless segment is of the order k_i·τ_r².
REGULARISING_TIME = 1e-4
#: Smallest regularising mass and moment of inertia written for a massless segment, in the file's
#: units: 1000 × MuJoCo's mjMINVAL (1e-15), below which MuJoCo refuses a moving body. A tiny member
#: (a 0.1 mm flexure of EI 1e-9 N·mm²) would get k·τ_r² below it; its segments' regularising inertia is
#: raised to this floor, which leaves the statics exact and lengthens that joint's τ_r by √(floor/k·τ_r²).
REGULARISING_FLOOR = 1e-12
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


@dataclass(frozen=True, kw_only=True)
class SegmentSpec:
    """One rigid segment, in model units (the joint or joints at its origin are the layout's own).

    Attributes
    ----------
    name : str
    offset : tuple of float
        Position of the body's frame (at its first joint) in its parent's frame.
    length : float
        Segment length along the body's segment axis (+x planar, +z spatial).
    mass : float
    com : tuple of float
        Centre of mass in the body frame.
    inertia : tuple of float
        Principal moments (about x, y, z) at the centre of mass; the body axes are principal axes.
    """

    name: str
    offset: tuple
    length: float
    mass: float
    com: tuple
    inertia: tuple


@dataclass(frozen=True, kw_only=True)
class ChainLayout:
    """What every rigid-chain layout holds besides its bodies and tip.

    Attributes
    ----------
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

    units: str
    gravity: tuple
    radius: float
    massless: bool
    regularising_time: float

    @property
    def labels(self) -> dict:
        """Unit labels of this chain's numbers."""
        return UNIT_LABELS[self.units]


@dataclass(frozen=True)
class PhysicalOptions:
    """The checked physical options of a layout, in model units (:func:`physical_options`).

    Attributes
    ----------
    gravity : tuple of float
    radius : float
    regularising_time : float
        As given (checked positive).
    masses : ndarray (n,) or None
        Segment masses from ``linear_density``; None for a massless (regularised) model.
    """

    gravity: tuple
    radius: float
    regularising_time: float
    masses: np.ndarray | None


def check_units(units) -> str:
    """``units`` as a key of :data:`METRES_PER_UNIT`, or a ValueError saying what is allowed."""
    if not isinstance(units, str) or units.lower() not in METRES_PER_UNIT:
        raise ValueError(f"units must be one of {sorted(METRES_PER_UNIT)}, got {units!r}")
    return units.lower()


def units_scale(units) -> tuple[str, float]:
    """The checked ``units`` and the model length units per mm."""
    units = check_units(units)
    return units, 1e-3 / METRES_PER_UNIT[units]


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


def finite_vector3(value, name):
    """Three finite numbers as an array, or a ValueError naming ``name``."""
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be three numbers, got {value!r}") from None
    if v.shape != (3,) or not np.isfinite(v).all():
        raise ValueError(f"{name} must be three finite numbers, got {value!r}")
    return v


def _positive(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, numbers.Real) and math.isfinite(value) and value > 0


def physical_options(units: str, scale: float, lengths_mm, total_length: float, *, linear_density, gravity,
                     radius, regularising_time) -> PhysicalOptions:
    """Check gravity, radius, τ_r and linear density, and convert them to model units.

    Parameters
    ----------
    units : str
        Checked units (:func:`units_scale`), with ``scale`` their length units per mm.
    lengths_mm : ndarray (n,)
        Segment lengths (mm), for the masses ρ·l_i.
    total_length : float
        The chain's length (mm); the default radius is 1% of it.
    linear_density, gravity, radius, regularising_time
        As the layouts take them (kg/m, m/s², mm, s).
    """
    if gravity is not None and linear_density is None:
        raise ValueError("gravity needs linear_density (kg/m): a massless PRB model has no weight")
    g = np.zeros(3) if gravity is None else finite_vector3(gravity, "gravity") / METRES_PER_UNIT[units]
    if radius is None:
        radius = 0.01 * total_length
    if not _positive(radius):
        raise ValueError(f"radius must be a positive number (mm), got {radius!r}")
    if not _positive(regularising_time):
        raise ValueError(f"regularising_time must be a positive number of seconds, got {regularising_time!r}")
    masses = None
    if linear_density is not None:
        rho = per_joint(linear_density, len(lengths_mm), "linear_density")
        if (rho <= 0).any():
            raise ValueError(f"linear_density must be positive (kg/m), got {rho.tolist()}")
        masses = rho * (lengths_mm * 1e-3) * METRES_PER_UNIT[units]
    return PhysicalOptions(tuple(float(v) for v in g), radius * scale, regularising_time, masses)


def rod_inertia(mass: float, length: float, radius: float) -> tuple[float, float]:
    """(transverse, axial) principal moments of a uniform rod at its centre: m·l²/12 and m·r²/2."""
    return mass * length**2 / 12.0, 0.5 * mass * radius**2
