"""Planar continuum solutions: one load (:class:`BeamSolution`) and a load set (:class:`BatchSolution`).

A solution keeps the nodal θ values of the collocation polynomial, so the shape [x, y, θ] at any arc
length and the internal moment m(s) of Eq. (1) follow without re-solving: one solve per load
serves every PRB DoF (Algorithm 2, step 6). The attributes shared with the spatial kind are those of
:class:`prbcas.core.solution.SolutionBase` and :class:`prbcas.core.solution.BatchSolutionBase`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.solution import BatchSolutionBase, SolutionBase, ipopt_return_status
from .collocation import Collocation
from .member import Beam

__all__ = ["BeamSolution", "BatchSolution", "internal_moment", "ipopt_return_status"]


@dataclass
class BeamSolution(SolutionBase):
    """The planar continuum solution for one tip wrench.

    Attributes
    ----------
    wrench : ndarray (3,)
        [fx, fy, m] (N, N, N·mm).
    z : ndarray (K·d,)
        Nodal θ values of the collocation polynomial.
    success, status, iterations, solver, message, solver_status, member, mesh
        As in :class:`prbcas.core.solution.SolutionBase`.
    tip : ndarray (3,)
        Tip pose [x(S), y(S), θ(S)] (mm, mm, rad); ``tip_position`` is its [x, y].
    """

    #: The load's parameter vector p (:mod:`prbcas.core.member_loads`) with loads along the member, else None.
    parameters: np.ndarray | None = field(default=None, repr=False)

    member_attribute = "beam"

    @property
    def point_loads(self) -> list:
        """The point loads along the member [(s, fx, fy, m)] (empty for tip loads only)."""
        lay = self.collocation.layout
        if lay is None:
            return []
        _, points, _ = lay.unpack(self.parameters)
        return [(float(a), *map(float, v)) for a, v in zip(lay.arcs, points)]

    @property
    def distributed(self):
        """The distributed force (qx, qy): numbers (N/mm) or the profiles scaled by their coefficients; None."""
        lay = self.collocation.layout
        if lay is None or lay.shapes is None:
            return None
        _, _, coeffs = lay.unpack(self.parameters)
        return tuple(float(k) * sh if isinstance(sh, float) else sh for sh, k in zip(lay.shapes, coeffs))

    def internal_force(self, s) -> np.ndarray:
        """The internal force n(s) = F + Σ_{s_j > s} f_j + ∫_s^S q (N): len(s)×2."""
        return _internal_force(self.collocation, self._rows(), s)[0]

    def _rows(self) -> np.ndarray:
        return (self.wrench if self.parameters is None else self.parameters)[None, :]

    @property
    def beam(self) -> Beam:
        """The member that was solved (:attr:`member`)."""
        return self.collocation.beam

    @property
    def tip(self) -> np.ndarray:
        """Tip pose [x(S), y(S), θ(S)] (mm, mm, rad)."""
        return self.collocation.tips(self.z)[0]

    @property
    def tip_position(self) -> np.ndarray:
        """Tip position [x(S), y(S)] (mm)."""
        return self.tip[:2]

    def shape(self, s) -> np.ndarray:
        """Rows [x, y, θ] at arc lengths ``s`` (mm), from the collocation polynomials: len(s)×3."""
        return self.collocation.shape(self.z, s)[0]

    def moment(self, s) -> np.ndarray:
        """Internal bending moment m(s) (N·mm) by the static equilibrium of Eq. (1)."""
        return internal_moment(self.collocation, self.z[None, :], self._rows(), s)[0]


def _internal_force(col: Collocation, W, s) -> np.ndarray:
    """n(s) for parameter rows W (the tip force where there are no loads along the member): N×len(s)×2."""
    if col.layout is not None:
        return col.internal_force(W, s)
    s = np.atleast_1d(np.asarray(s, dtype=float))
    return np.repeat(np.asarray(W, dtype=float)[:, None, :2], s.size, axis=1)


def internal_moment(col: Collocation, Z, W, s) -> np.ndarray:
    """m(s) = m_t + fy·(x_t − x) − fx·(y_t − y) (Eq. 1) for solutions Z (N×Kd) under W (N×3): N×len(s);
    with loads along the member (W their parameter rows), the statics of
    :meth:`prbcas.planar.collocation_loads.LoadedCollocation.internal_moment`."""
    if col.layout is not None:
        return col.internal_moment(Z, W, s)
    s = np.atleast_1d(np.asarray(s, dtype=float))
    shape = col.shape(Z, s)
    tip = col.tips(Z)
    dx = tip[:, None, 0] - shape[:, :, 0]
    dy = tip[:, None, 1] - shape[:, :, 1]
    return W[:, None, 2] + W[:, None, 1] * dx - W[:, None, 0] * dy


@dataclass
class BatchSolution(BatchSolutionBase):
    """Planar continuum solutions for every load of a :class:`prbcas.LoadSet` (one solve per load
    serves every PRB DoF).

    Attributes
    ----------
    loads : LoadSet
    Z : ndarray (N, K·d)
        Nodal θ values per load (NaN rows where ``success`` is False).
    success, status, iterations, solver, messages, unloaded, wall_time, solver_status, member, mesh
        As in :class:`prbcas.core.solution.BatchSolutionBase`.
    tips : ndarray (N, 3)
        Tip poses [x, y, θ]; ``tip_positions`` are their [x, y].
    """

    single = BeamSolution

    @property
    def beam(self) -> Beam:
        """The member that was solved (:attr:`member`)."""
        return self.collocation.beam

    @property
    def tips(self) -> np.ndarray:
        """N×3 tip poses [x, y, θ] (NaN rows for failed loads)."""
        return self.collocation.tips(self.Z)

    @property
    def tip_positions(self) -> np.ndarray:
        """N×2 tip positions [x, y] (mm)."""
        return self.tips[:, :2]

    def shape(self, s) -> np.ndarray:
        """[x, y, θ] of every load at arc lengths ``s``: N×len(s)×3."""
        return self.collocation.shape(self.Z, s)

    def moment(self, s) -> np.ndarray:
        """Internal moment m(s) of every load (N·mm): N×len(s)."""
        return internal_moment(self.collocation, self.Z, self.parameters, s)

    @property
    def parameters(self) -> np.ndarray:
        """Each load's parameter vector (N, n_params): the tip wrenches where there are no loads along the member."""
        if self.collocation.layout is None:
            return self.loads.wrenches
        return self.loads.along.parameters(self.loads.wrenches)

    @property
    def point_loads(self) -> dict:
        """{arc s (mm): (N, 3) point wrenches} of the load set (empty for tip loads only)."""
        return self.loads.point_loads

    @property
    def distributed(self):
        """The load set's distributed coefficients (N, 2), or None (:attr:`prbcas.LoadSet.distributed`)."""
        return self.loads.distributed

    def internal_force(self, s) -> np.ndarray:
        """n(s) of every load (N): N×len(s)×2."""
        return _internal_force(self.collocation, self.parameters, s)

    def __getitem__(self, q: int):
        one = super().__getitem__(q)
        if self.collocation.layout is not None:
            one.parameters = self.parameters[q].copy()
        return one
