"""A PRB model of either kind as MJCF, the model format of the MuJoCo physics engine.

:func:`to_mjcf` checks the options both kinds share and hands the model to its kind's writer:

* a :class:`~prbcas.PRBModel`: :mod:`prbcas.planar.mjcf`, a hinge chain about z whose ``qpos`` are the
  prbcas angles φ, with MuJoCo's native joint springs k_i, φ0_i (exact) and a ``tip`` site;
* a :class:`prbcas.spatial.SpatialPRBModel` (its writer registered by :mod:`prbcas.spatial.robots`):
  :mod:`prbcas.spatial.mjcf`, one ``ball`` joint per spherical joint (exact kinematics, qpos = the
  quaternion of exp(φ̂_i)), with the anisotropic springs exact through
  :class:`prbcas.spatial.mjcf.SpatialSprings` (MuJoCo's ball spring is one scalar), or Cardan hinge
  triplets.

Both are laid out as rigid chains (:mod:`prbcas.io.robot_layout`: units, the regularising inertia of
a massless model, which leaves the statics exact) and written with the shared XML parts of
:mod:`prbcas.io.robot_xml`. By default a massless model's joints get the damping d_i = k_i·τ_d,
τ_d = :data:`DEFAULT_RELAXATION_TIME` = 10 ms, and the time step is :data:`DEFAULT_TIMESTEP`: MuJoCo
then runs the quasi-static gradient flow of the PRB's potential (:mod:`prbcas.planar.mjcf`).
"""

from __future__ import annotations

import math

from ..planar.chain import PRBModel
from ..planar.mjcf import planar_mjcf_root
from .kinds import builder_for
from .robot_layout import REGULARISING_TIME
from .robot_xml import robot_document

#: Default time step (s) written into ``<option>``.
DEFAULT_TIMESTEP = 1e-4
#: τ_d (s): a massless model's default joint damping is d_i = k_i·τ_d (an overdamped relaxation).
DEFAULT_RELAXATION_TIME = 1e-2
#: ``<option integrator>`` choices.
INTEGRATORS = ("implicitfast", "implicit", "Euler", "RK4")

#: Root builders of other model types, ``type → build(model, units, **options)``, registered by the
#: package that defines the type (:mod:`prbcas.spatial.robots` registers the spatial chain), so that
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
        A planar PRB model (hinge chain, :mod:`prbcas.planar.mjcf`), or a spatial one (ball joints,
        :mod:`prbcas.spatial.mjcf`).
    units : {"mm", "si"}
        "mm": prbcas's mm, N, N·mm/rad (mass in t); "si": m, N, N·m/rad, kg.
    linear_density : float or array_like (n,), optional
        Segment mass per length (kg/m). Default: massless, with the regularising inertia of
        :mod:`prbcas.io.robot_layout`.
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
        τ_r (s): a massless model's segments get a regularising inertia of the order k_i·τ_r²
        (:mod:`prbcas.io.robot_layout`; no effect on statics).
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
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
    build = builder_for(model, PRBModel, planar_mjcf_root, OTHER_WRITERS, "to_mjcf")
    return robot_document(model, build, units, name, linear_density=linear_density, gravity=gravity,
                          damping=damping, radius=radius, timestep=timestep, integrator=integrator,
                          regularising_time=regularising_time, relaxation_time=DEFAULT_RELAXATION_TIME,
                          joints=spatial_joints)
