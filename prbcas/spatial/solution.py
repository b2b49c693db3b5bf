"""Results of the spatial rod solves: one wrench (:class:`RodSolution`) or a load set (:class:`RodBatchSolution`).

Both read positions and frames at any arc length from the collocation polynomials of
:mod:`prbcas.spatial.collocation` (mesh nodes carry the order-2d accuracy, points between them
order d + 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.status import Status
from .collocation import RodCollocation
from .loads import SpatialLoadSet
from .member import Rod
from .rotations import quat_to_matrix


class _Kinematics:
    """Shape and frame access shared by the single and the batch solution (rows of Z)."""

    collocation: RodCollocation

    def _shape(self, Z, s):
        return self.collocation.evaluate(Z, s)[..., 4:7]

    def _frames(self, Z, s):
        return quat_to_matrix(self.collocation.evaluate(Z, s)[..., 0:4])


@dataclass
class RodSolution(_Kinematics):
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
    status : Status
        The outcome (:class:`prbcas.core.status.Status`; its value is what JSON shows).
    iterations : int
        Newton or IPOPT iterations spent, fallbacks and continuation steps included.
    solver : str
        ``"ipopt"``, ``"newton"`` or ``"continuation"``.
    message : str
        Human-readable detail: the solver's own word (IPOPT's return status), the residual, or why
        it failed.
    """

    collocation: RodCollocation = field(repr=False)
    wrench: np.ndarray
    z: np.ndarray = field(repr=False)
    success: bool
    status: Status
    iterations: int
    solver: str
    message: str = ""

    @property
    def rod(self) -> Rod:
        """The member that was solved."""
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
        return self._shape(self.z, s)[0]

    def frames(self, s) -> np.ndarray:
        """Material frames R(s) (columns d1 d2 d3) at arc lengths ``s``: (len(s), 3, 3)."""
        return self._frames(self.z, s)[0]

    def moment(self, s) -> np.ndarray:
        """Internal moment m(s) = M + (p(S) − p(s)) × F (N·mm), base frame: (len(s), 3)."""
        F, M = self.wrench[:3], self.wrench[3:]
        return M + np.cross(self.tip_position - self.shape(s), F)


@dataclass
class RodBatchSolution(_Kinematics):
    """The spatial rod under every wrench of a :class:`SpatialLoadSet`.

    Attributes
    ----------
    loads : SpatialLoadSet
    Z : ndarray (N, n_unknowns)
        NaN rows where ``success`` is False.
    success : ndarray of bool (N,)
    status : list of Status (N,)
    iterations : ndarray of int (N,)
    solver : list of str (N,)
    unloaded : RodSolution
    wall_time : float
        Seconds spent solving (the unloaded solve excluded when it was cached).
    messages : list of str (N,)
        Per-load detail (as :attr:`RodSolution.message`).
    """

    collocation: RodCollocation = field(repr=False)
    loads: SpatialLoadSet
    Z: np.ndarray = field(repr=False)
    success: np.ndarray
    status: list
    iterations: np.ndarray
    solver: list
    unloaded: RodSolution = field(repr=False)
    wall_time: float = 0.0
    messages: list = field(default_factory=list, repr=False)

    def __post_init__(self):
        if not self.messages:
            self.messages = [""] * len(self.status)

    @property
    def rod(self) -> Rod:
        """The member that was solved."""
        return self.collocation.rod

    def __len__(self) -> int:
        return len(self.loads)

    def __getitem__(self, q: int) -> RodSolution:
        return RodSolution(self.collocation, self.loads[q].copy(), self.Z[q].copy(), bool(self.success[q]),
                           self.status[q], int(self.iterations[q]), self.solver[q], self.messages[q])

    @property
    def n_failed(self) -> int:
        """Loads that did not converge."""
        return int((~self.success).sum())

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
        return self._shape(self.Z, s)

    def frames(self, s) -> np.ndarray:
        """(N, len(s), 3, 3) material frames."""
        return self._frames(self.Z, s)

    def converged(self) -> RodBatchSolution:
        """The converged loads only."""
        idx = np.flatnonzero(self.success)
        return RodBatchSolution(self.collocation, self.loads.subset(idx), self.Z[idx], self.success[idx],
                                [self.status[i] for i in idx], self.iterations[idx],
                                [self.solver[i] for i in idx], self.unloaded, self.wall_time,
                                [self.messages[i] for i in idx])
