"""Continuum solutions: one load (:class:`BeamSolution`) and a load set (:class:`BatchSolution`).

A solution keeps the nodal θ values of the collocation polynomial, so the shape [x, y, θ] at any arc
length and the internal moment m(s) of Eq. (1) follow without re-solving: one solve per load
serves every PRB DoF (Algorithm 2, step 6).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from ..core.status import Status
from .collocation import Collocation, Mesh
from .loads import LoadSet
from .member import Beam


@dataclass
class BeamSolution:
    """The continuum solution for one tip wrench.

    Attributes
    ----------
    wrench : ndarray (3,)
        [fx, fy, m] (N, N, N·mm).
    z : ndarray (K·d,)
        Nodal θ values of the collocation polynomial.
    success : bool
        Whether the equations were solved (residual checked independently of the solver's word).
    status : Status
        The outcome (:class:`prbcas.core.status.Status`; its value is what JSON shows).
    iterations : int
        Newton or IPOPT iterations spent, continuation steps included.
    solver : str
        ``"newton"``, ``"ipopt"`` or ``"continuation"``.
    message : str
        Human-readable detail: the solver's own word (IPOPT's return status), the residual, or why
        it failed.
    """

    collocation: Collocation = field(repr=False)
    wrench: np.ndarray
    z: np.ndarray = field(repr=False)
    success: bool
    status: Status
    iterations: int
    solver: str
    message: str = ""

    @property
    def beam(self) -> Beam:
        """The member that was solved."""
        return self.collocation.beam

    @property
    def solver_status(self) -> str | None:
        """IPOPT's own return status (e.g. ``"Search_Direction_Becomes_Too_Small"``) when IPOPT gave
        this result, else None. Its word on its own stopping test, not the outcome: that is
        :attr:`status` (the residual and stability are checked independently of it)."""
        return ipopt_return_status(self.solver, self.message)

    @property
    def tip(self) -> np.ndarray:
        """Tip pose [x(S), y(S), θ(S)] (mm, mm, rad)."""
        return self.collocation.tips(self.z)[0]

    def shape(self, s) -> np.ndarray:
        """Rows [x, y, θ] at arc lengths ``s`` (mm), from the collocation polynomials: len(s)×3."""
        return self.collocation.shape(self.z, s)[0]

    def moment(self, s) -> np.ndarray:
        """Internal bending moment m(s) (N·mm) by the static equilibrium of Eq. (1)."""
        return internal_moment(self.collocation, self.z[None, :], self.wrench[None, :], s)[0]


def ipopt_return_status(solver: str, message: str) -> str | None:
    """IPOPT's return status as quoted in a solve's message ("ipopt: <status>"), when ``solver`` is
    IPOPT; else None."""
    if solver != "ipopt":
        return None
    found = re.findall(r"ipopt: ([A-Za-z_]+)", message)
    return found[-1] if found else None


def internal_moment(col: Collocation, Z, W, s) -> np.ndarray:
    """m(s) = m_t + fy·(x_t − x) − fx·(y_t − y) (Eq. 1) for solutions Z (N×Kd) under W (N×3): N×len(s)."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    shape = col.shape(Z, s)
    tip = col.tips(Z)
    dx = tip[:, None, 0] - shape[:, :, 0]
    dy = tip[:, None, 1] - shape[:, :, 1]
    return W[:, None, 2] + W[:, None, 1] * dx - W[:, None, 0] * dy


@dataclass
class BatchSolution:
    """Continuum solutions for every load of a LoadSet (one solve per load serves every PRB DoF).

    Attributes
    ----------
    loads : LoadSet
    Z : ndarray (N, K·d)
        Nodal θ values per load (NaN rows where ``success`` is False).
    success : ndarray of bool (N,)
    status : list of Status
        Per-load outcome (:class:`prbcas.core.status.Status`).
    iterations : ndarray of int (N,)
    solver : list of str
        Per-load solver that succeeded (or ``"continuation"``).
    unloaded : BeamSolution
        The solution for w = 0 (the no-load shape of Algorithm 2, step 3).
    wall_time : float
        Seconds spent solving.
    messages : list of str
        Per-load detail (see :attr:`BeamSolution.message`).
    """

    collocation: Collocation = field(repr=False)
    loads: LoadSet
    Z: np.ndarray = field(repr=False)
    success: np.ndarray
    status: list
    iterations: np.ndarray
    solver: list
    unloaded: BeamSolution = field(repr=False)
    wall_time: float = 0.0
    messages: list = field(default=None, repr=False)

    def __post_init__(self):
        if self.messages is None:
            self.messages = [""] * len(self.status)

    @property
    def beam(self) -> Beam:
        """The member that was solved."""
        return self.collocation.beam

    @property
    def solver_status(self) -> list:
        """Per load, IPOPT's own return status where IPOPT gave the result, else None
        (:attr:`BeamSolution.solver_status`)."""
        return [ipopt_return_status(s, m) for s, m in zip(self.solver, self.messages)]

    @property
    def mesh(self) -> Mesh:
        """The collocation mesh of the solutions."""
        return self.collocation.mesh

    def __len__(self) -> int:
        return len(self.loads)

    def __getitem__(self, q: int) -> BeamSolution:
        return BeamSolution(self.collocation, self.loads[q].copy(), self.Z[q].copy(), bool(self.success[q]),
                            self.status[q], int(self.iterations[q]), self.solver[q], self.messages[q])

    @property
    def n_failed(self) -> int:
        """Number of loads that did not converge, continuation included."""
        return int((~self.success).sum())

    @property
    def tips(self) -> np.ndarray:
        """N×3 tip poses [x, y, θ] (NaN rows for failed loads)."""
        return self.collocation.tips(self.Z)

    def shape(self, s) -> np.ndarray:
        """[x, y, θ] of every load at arc lengths ``s``: N×len(s)×3."""
        return self.collocation.shape(self.Z, s)

    def moment(self, s) -> np.ndarray:
        """Internal moment m(s) of every load (N·mm): N×len(s)."""
        return internal_moment(self.collocation, self.Z, self.loads.wrenches, s)

    def converged(self) -> BatchSolution:
        """The solutions of the converged loads only."""
        idx = np.flatnonzero(self.success)
        return BatchSolution(self.collocation, self.loads.subset(idx), self.Z[idx], self.success[idx],
                             [self.status[i] for i in idx], self.iterations[idx],
                             [self.solver[i] for i in idx], self.unloaded, self.wall_time,
                             [self.messages[i] for i in idx])
