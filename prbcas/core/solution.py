"""The one vocabulary of continuum results: a base for one load and a base for a load set.

Both member kinds derive their results from these (planar :class:`prbcas.BeamSolution` and
:class:`prbcas.BatchSolution`, spatial :class:`prbcas.spatial.RodSolution` and
:class:`prbcas.spatial.RodBatchSolution`), so the same attribute means the same thing in both:
``success``, ``status``, ``message``/``messages``, ``iterations``, ``solver``, ``solver_status``,
``member``, ``mesh``, ``tip_position``/``tip_positions`` and ``shape(s)``. A kind adds only what
differs (the planar tip pose ``tip`` with its angle; the spatial tip frame ``tip_rotation``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from .status import Status


def ipopt_return_status(solver: str, message: str) -> str | None:
    """IPOPT's return status as quoted in a solve's message ("ipopt: <status>"), when ``solver`` is
    IPOPT; else None."""
    if solver != "ipopt":
        return None
    found = re.findall(r"ipopt: ([A-Za-z_]+)", message)
    return found[-1] if found else None


@dataclass
class SolutionBase:
    """The continuum solution for one tip wrench (the shared part; see the kinds' subclasses).

    Attributes
    ----------
    collocation
        The discretised member the solution lives on.
    wrench : ndarray
        The tip wrench (planar [fx, fy, m]; spatial [fx, fy, fz, mx, my, mz]; N and N·mm).
    z : ndarray
        The collocation unknowns.
    success : bool
        Whether the equations were solved (residual checked independently of the solver's word) and
        the kind's post-checks passed.
    status : Status
        The outcome (:class:`prbcas.Status`; its value is what JSON shows).
    iterations : int
        Newton or IPOPT iterations spent, fallbacks and continuation steps included.
    solver : str
        ``"newton"``, ``"ipopt"`` or ``"continuation"``.
    message : str
        Human-readable detail: the solver's own word (IPOPT's return status), the residual, or why
        it failed.
    """

    collocation: object = field(repr=False)
    wrench: np.ndarray
    z: np.ndarray = field(repr=False)
    success: bool
    status: Status
    iterations: int
    solver: str
    message: str = ""

    #: The collocation's attribute holding the member (``"beam"``, ``"rod"``; set by each kind).
    member_attribute = "member"

    @property
    def member(self):
        """The member that was solved (a :class:`prbcas.Beam` or a :class:`prbcas.spatial.Rod`)."""
        return getattr(self.collocation, self.member_attribute)

    @property
    def mesh(self):
        """The collocation mesh of the solution."""
        return self.collocation.mesh

    @property
    def solver_status(self) -> str | None:
        """IPOPT's own return status (e.g. ``"Search_Direction_Becomes_Too_Small"``) when IPOPT gave
        this result, else None. Its word on its own stopping test, not the outcome: that is
        :attr:`status` (the residual and the post-checks are made independently of it)."""
        return ipopt_return_status(self.solver, self.message)

    @property
    def tip_position(self) -> np.ndarray:
        """Tip position (mm): planar (2,) [x, y], spatial (3,)."""
        raise NotImplementedError


@dataclass
class BatchSolutionBase:
    """Continuum solutions for every load of a load set (the shared part).

    Attributes
    ----------
    collocation
    loads
        The load set (planar :class:`prbcas.LoadSet`, spatial :class:`prbcas.spatial.SpatialLoadSet`).
    Z : ndarray (N, n_unknowns)
        Collocation unknowns per load (NaN rows where ``success`` is False).
    success : ndarray of bool (N,)
    status : list of Status (N,)
    iterations : ndarray of int (N,)
    solver : list of str (N,)
        Per load, the solver that succeeded (or ``"continuation"``).
    unloaded : SolutionBase
        The solution for w = 0 (the no-load shape of Algorithm 2, step 3).
    wall_time : float
        Seconds spent solving.
    messages : list of str (N,)
        Per-load detail (as :attr:`SolutionBase.message`).
    """

    collocation: object = field(repr=False)
    loads: object
    Z: np.ndarray = field(repr=False)
    success: np.ndarray
    status: list
    iterations: np.ndarray
    solver: list
    unloaded: SolutionBase = field(repr=False)
    wall_time: float = 0.0
    messages: list = field(default=None, repr=False)

    #: The one-load result type of the kind (set by each subclass).
    single = SolutionBase

    def __post_init__(self):
        if not self.messages:
            self.messages = [""] * len(self.status)

    @property
    def member(self):
        """The member that was solved."""
        return getattr(self.collocation, self.single.member_attribute)

    @property
    def mesh(self):
        """The collocation mesh of the solutions."""
        return self.collocation.mesh

    @property
    def solver_status(self) -> list:
        """Per load, IPOPT's own return status where IPOPT gave the result, else None
        (:attr:`SolutionBase.solver_status`)."""
        return [ipopt_return_status(s, m) for s, m in zip(self.solver, self.messages)]

    @property
    def n_failed(self) -> int:
        """Number of loads that did not converge (or failed a post-check)."""
        return int((~self.success).sum())

    def __len__(self) -> int:
        return len(self.loads)

    def __getitem__(self, q: int):
        return self.single(self.collocation, self.loads[q].copy(), self.Z[q].copy(), bool(self.success[q]),
                           self.status[q], int(self.iterations[q]), self.solver[q], self.messages[q])

    @property
    def tip_positions(self) -> np.ndarray:
        """Tip positions (mm) per load: planar (N, 2), spatial (N, 3); NaN rows for failed loads."""
        raise NotImplementedError

    def converged(self):
        """The solutions of the converged loads only."""
        idx = np.flatnonzero(self.success)
        return type(self)(self.collocation, self.loads.subset(idx), self.Z[idx], self.success[idx],
                          [self.status[i] for i in idx], self.iterations[idx], [self.solver[i] for i in idx],
                          self.unloaded, self.wall_time, [self.messages[i] for i in idx])
