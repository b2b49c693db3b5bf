"""Spatial rod solutions: one wrench (:class:`RodSolution`) or a load set (:class:`RodBatchSolution`).

Both read positions and frames at any arc length from the collocation polynomials of
:mod:`prbcas.spatial.collocation` (mesh nodes carry the order-2d accuracy, points between them
order d + 1). The attributes shared with the planar kind are those of
:class:`prbcas.core.solution.SolutionBase` and :class:`prbcas.core.solution.BatchSolutionBase`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.solution import BatchSolutionBase, SolutionBase
from .member import Rod
from .rotations import quat_to_matrix


@dataclass
class RodSolution(SolutionBase):
    """The spatial rod under one tip wrench.

    Attributes
    ----------
    wrench : ndarray (6,)
        [fx, fy, fz, mx, my, mz] (N, N·mm), base frame.
    z : ndarray
        The collocation unknowns (quaternions and positions).
    success : bool
        Whether G(z; w) = 0 was solved to ``RodOptions.residual_tol`` (checked independently of the
        solver) on a mesh that resolves the solution.
    status, iterations, solver, message, solver_status, member, mesh
        As in :class:`prbcas.core.solution.SolutionBase`.
    tip_position : ndarray (3,)
    tip_rotation : ndarray (3, 3)
    parameters : ndarray or None
        With loads along the rod, the load's parameter vector [tip wrench, point wrenches in arc order,
        distributed coefficients] (:class:`prbcas.core.member_loads.LoadLayout`); None for a tip wrench only.
    point_loads : list of (s, ndarray (6,))
        The point wrenches along the rod that were applied (empty for a tip wrench only).
    distributed : tuple or None
        The distributed force's components (qx, qy, qz) that were applied: numbers (N/mm) or profiles.
    """

    parameters: np.ndarray | None = field(default=None, repr=False)

    member_attribute = "rod"

    @property
    def point_loads(self) -> list:
        """[(s, [fx, fy, fz, mx, my, mz])] of the point wrenches along the rod (mm; N, N·mm)."""
        if self.parameters is None:
            return []
        layout = self.collocation.layout
        _, points, _ = layout.unpack(self.parameters)
        return [(float(sj), points[j].copy()) for j, sj in enumerate(layout.arcs)]

    @property
    def distributed(self):
        """The distributed force (qx, qy, qz): numbers (N/mm), or a profile scaled by its coefficient; None."""
        if self.parameters is None or self.collocation.layout.shapes is None:
            return None
        layout = self.collocation.layout
        coeffs = layout.unpack(self.parameters)[2]
        return tuple(float(c) * shape if isinstance(shape, float) else (shape if c == 1.0 else (shape, float(c)))
                     for shape, c in zip(layout.shapes, coeffs))

    @property
    def rod(self) -> Rod:
        """The member that was solved (:attr:`member`)."""
        return self.collocation.rod

    @property
    def tip_position(self) -> np.ndarray:
        """p(S) (mm), shape (3,)."""
        return self.collocation.tip_states(self.z)[0, 4:7]

    @property
    def tip_rotation(self) -> np.ndarray:
        """R(S), columns d1 d2 d3 in the base frame, shape (3, 3)."""
        return quat_to_matrix(self.collocation.tip_states(self.z)[0, 0:4])

    def shape(self, s) -> np.ndarray:
        """Centreline positions p(s) (mm) at arc lengths ``s``: (len(s), 3)."""
        return self.collocation.evaluate(self.z, s)[0, :, 4:7]

    def frames(self, s) -> np.ndarray:
        """Material frames R(s) (columns d1 d2 d3) at arc lengths ``s``: (len(s), 3, 3)."""
        return quat_to_matrix(self.collocation.evaluate(self.z, s)[0, :, 0:4])

    def moment(self, s) -> np.ndarray:
        """Internal moment m(s) = M + (p(S) − p(s)) × F (N·mm), base frame: (len(s), 3); with loads along
        the rod the collocation's moment state (at a point load's arc s_j < S without its moment: m(s_j⁺))."""
        if self.parameters is not None:
            return self.collocation.evaluate(self.z, s, self.parameters[None])[0, :, 7:10]
        F, M = self.wrench[:3], self.wrench[3:]
        return M + np.cross(self.tip_position - self.shape(s), F)


@dataclass
class RodBatchSolution(BatchSolutionBase):
    """The spatial rod under every wrench of a :class:`SpatialLoadSet`.

    Attributes
    ----------
    loads : SpatialLoadSet
    Z : ndarray (N, n_unknowns)
        NaN rows where ``success`` is False.
    success, status, iterations, solver, messages, unloaded, wall_time, solver_status, member, mesh
        As in :class:`prbcas.core.solution.BatchSolutionBase`.
    tip_positions : ndarray (N, 3)
    tip_rotations : ndarray (N, 3, 3)
    """

    single = RodSolution

    def __getitem__(self, q: int) -> RodSolution:
        out = super().__getitem__(q)
        along = getattr(self.loads, "along", None)
        if along is not None and not along.is_empty and hasattr(self.collocation, "layout"):
            out.parameters = along.parameters(self.loads.wrenches)[q]
        return out

    @property
    def rod(self) -> Rod:
        """The member that was solved (:attr:`member`)."""
        return self.collocation.rod

    @property
    def tip_positions(self) -> np.ndarray:
        """(N, 3) tip positions (NaN rows for failed loads)."""
        return self.collocation.tip_states(self.Z)[:, 4:7]

    @property
    def tip_rotations(self) -> np.ndarray:
        """(N, 3, 3) tip frames."""
        return quat_to_matrix(self.collocation.tip_states(self.Z)[:, 0:4])

    def shape(self, s) -> np.ndarray:
        """(N, len(s), 3) centreline positions."""
        return self.collocation.evaluate(self.Z, s)[..., 4:7]

    def frames(self, s) -> np.ndarray:
        """(N, len(s), 3, 3) material frames."""
        return quat_to_matrix(self.collocation.evaluate(self.Z, s)[..., 0:4])
