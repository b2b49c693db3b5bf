"""The contact solutions of a load path, one per load: the batch both member kinds return.

``prbcas.solve_beams(..., obstacles=)`` and ``prbcas.spatial.solve_rods(..., obstacles=)`` solve the loads
in the order given, each from the previous solution, and return one of these (the planar
:class:`prbcas.planar.contact_solve.ContactBatch`, the spatial
:class:`prbcas.spatial.contact_batch.RodContactBatch`), which add their tips. Also here: the verdict of
complementarity that both kinds' contact solutions end with (:func:`complementarity_verdict`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .status import Status

__all__ = ["ContactSolutions", "ObstacleContact", "complementarity_verdict"]


@dataclass
class ObstacleContact:
    """One contact of a member with an obstacle, both kinds: the obstacle (index ``obstacle`` and object
    ``body``), arc ``s`` (mm), ``force`` on the member (N, base frame; 2 or 3 components), ``point`` on the
    centreline (mm) and ``kind`` ("point", "tip", or "line" for the planar member)."""

    obstacle: int
    s: float
    force: np.ndarray
    point: np.ndarray
    kind: str
    body: object = field(default=None, repr=False)

    @property
    def magnitude(self) -> float:
        """|force| = λ (N)."""
        return float(np.linalg.norm(self.force))


@dataclass
class ContactSolutions:
    """The contact solutions of a load set, one per load (``solutions``), and the sweep's wall time (s)."""

    solutions: list
    wall_time: float

    def __len__(self) -> int:
        return len(self.solutions)

    def __getitem__(self, q: int):
        return self.solutions[q]

    @property
    def success(self) -> np.ndarray:
        return np.array([s.success for s in self.solutions])

    @property
    def status(self) -> list:
        return [s.status for s in self.solutions]

    @property
    def stable(self) -> list:
        """Per load, the constrained stability verdict: True, False, or None (a failed solve, or not tested)."""
        return [getattr(s, "stable", None) for s in self.solutions]

    @property
    def contacts(self) -> list:
        """Per load, its list of contacts."""
        return [s.contacts for s in self.solutions]


def complementarity_verdict(out, sol, ok: bool, status, message: str, tol: float, pulls: list, member: str):
    """Set ``out.success``, ``status`` and ``message`` from the solve ``sol`` behind it and complementarity: no
    penetration beyond ``tol`` (mm; ``out.penetration``), no pulling contact (``pulls``). ``member`` names it
    in the message ("the member", "the rod"). Returns ``out``."""
    if ok and sol.success and out.penetration > tol:
        ok, status = False, Status.INFEASIBLE
        message = f"{member} penetrates an obstacle by {out.penetration:.3g} mm (> {tol:g} mm); {message}"
    if ok and pulls:
        ok, status, message = False, Status.INFEASIBLE, f"a contact pulls (at s = {pulls[0].s:.6g} mm); {message}"
    out.success, out.status, out.message = bool(ok and sol.success), status if sol.success else sol.status, message
    return out
