"""A PRB model of either kind as URDF, for Pinocchio, ROS (RViz, MoveIt) and Gazebo.

:func:`to_urdf` checks the options both kinds share and hands the model to its kind's writer:

* a :class:`~prbcas.PRBModel`: :mod:`prbcas.planar.urdf`, revolute joints about z whose variables are
  the prbcas angles φ, a fixed ``tip``;
* a :class:`prbcas.spatial.SpatialPRBModel` (its writer registered by :mod:`prbcas.spatial.robots`):
  :mod:`prbcas.spatial.urdf`, each spherical joint as three revolute joints (Cardan x-y-z) joined by
  two massless links, with the exact map between the URDF variables and the rotation vectors φ.

URDF has no joint springs: both write the springs as ``<gazebo>`` ``springStiffness`` /
``springReference`` blocks and as custom elements in the namespace :data:`NAMESPACE` (which urdfdom,
Pinocchio and ROS ignore), with the shared XML parts of :mod:`prbcas.io.robot_xml`; units and mass
are those of :mod:`prbcas.io.robot_layout`.
"""

from __future__ import annotations

import math
import numbers

from ..planar.chain import PRBModel
from ..planar.urdf import planar_urdf_root
from .kinds import builder_for
from .robot_layout import REGULARISING_TIME
from .robot_xml import NAMESPACE, robot_document

__all__ = ["NAMESPACE", "DEFAULT_VELOCITY_LIMIT", "OTHER_WRITERS", "register_writer", "to_urdf"]

#: Placeholder joint velocity limit (rad/s): a static PRB model does not determine one.
DEFAULT_VELOCITY_LIMIT = 10.0

#: Root builders of other model types, ``type → build(model, units, **options)``, registered by the
#: package that defines the type (:mod:`prbcas.spatial.robots` registers the spatial chain), so that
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
        A planar PRB model (:mod:`prbcas.planar.urdf`), or a spatial one (revolute triplets,
        :mod:`prbcas.spatial.urdf`).
    units : {"mm", "si"}
        "mm": prbcas's mm, N, N·mm/rad (mass in t); "si": m, N, N·m/rad, kg (what ROS and Gazebo
        assume).
    joint_limits : (lower, upper), optional
        Joint limits (rad): numbers or n-vectors that contain φ0. Default φ0 ± π. Planar models only
        (a spatial model's Cardan angles get the limits of :mod:`prbcas.spatial.urdf`).
    velocity_limit : float
        ``<limit velocity>`` (rad/s), a placeholder (a static PRB model does not determine one).
    linear_density : float or array_like (n,), optional
        Segment mass per length (kg/m). Default: massless with the regularising inertia.
    damping : float or array_like (n,)
        ``<dynamics damping>`` (N·mm·s/rad, converted to ``units``). Default 0 (not written).
    radius : float, optional
        Visual cylinder radius (mm). Default 1% of the total length.
    regularising_time : float
        τ_r (s) of a massless model's regularising inertia (as in MJCF).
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
    build = builder_for(model, PRBModel, planar_urdf_root, OTHER_WRITERS, "to_urdf")
    return robot_document(model, build, units, name, joint_limits=joint_limits, linear_density=linear_density,
                          damping=damping, radius=radius, regularising_time=regularising_time,
                          velocity_limit=float(velocity_limit), namespace=NAMESPACE)
