"""Registers the spatial chain with the io dispatch: its MJCF and URDF writers, its export and model files.

Once registered (at import of :mod:`prbcas.spatial`, as ``import prbcas`` does),
``prbcas.to_mjcf`` / ``prbcas.to_urdf`` accept a :class:`~prbcas.spatial.SpatialPRBModel`
(:mod:`prbcas.spatial.mjcf`, :mod:`prbcas.spatial.urdf`), and ``prbcas.export_model``,
``prbcas.write_model`` and ``prbcas.read_model`` export, write and read one (:data:`prbcas.spatial.export.KIND`;
a model file with ``"kind": "spatial-prb"``), while the ``io`` modules import nothing of the spatial
package.
"""

from __future__ import annotations

from ..io import mjcf as io_mjcf
from ..io import urdf as io_urdf
from ..io.kinds import register_kind
from .chain import SpatialPRBModel
from .export import KIND
from .mjcf import spatial_mjcf_root
from .urdf import spatial_urdf_root


def register() -> None:
    """Register the writers and the model kind (idempotent)."""
    io_mjcf.register_writer(SpatialPRBModel, spatial_mjcf_root)
    io_urdf.register_writer(SpatialPRBModel, spatial_urdf_root)
    register_kind(KIND)
