"""``prbcas.spatial.solve_rods(rod, loads, obstacles=...)``: the contact solve of a load path, load by load.

Each tip wrench is solved by :func:`prbcas.spatial.solve.solve_rod` with the obstacles
(:mod:`prbcas.spatial.contact`), in the order given, each from the previous successful solution (its
contacts the first active set), so that an ordered load path stays on one branch.
"""

from __future__ import annotations

import time

import numpy as np

from ..core.contact_batch import ContactSolutions
from .loads import SpatialLoadSet

__all__ = ["RodContactBatch", "solve_rods_contact"]


class RodContactBatch(ContactSolutions):
    """The contact solutions of a load set, one :class:`RodContactSolution` per load (``solutions``)."""

    @property
    def tip_positions(self) -> np.ndarray:
        """N×3 tip positions (mm; NaN rows for failed loads)."""
        return np.array([s.tip_position if s.success else np.full(3, np.nan) for s in self.solutions])


def solve_rods_contact(rod, loads, mesh, solver, options, obstacles) -> RodContactBatch:
    """The loads (tip wrenches, N×6, or a :class:`SpatialLoadSet` without loads along the rod) against
    ``obstacles``, in the order given (module notes)."""
    from .solve import solve_rod

    loads = loads if isinstance(loads, SpatialLoadSet) else SpatialLoadSet(loads)
    if not loads.along.is_empty:
        raise ValueError("obstacles: a load set with loads along the rod is not solved against obstacles; solve "
                         "each load by prbcas.spatial.solve_rod(rod, w, obstacles=..., point_loads=..., distributed=)")
    t0 = time.perf_counter()
    out, prev = [], None
    for w in loads.wrenches:
        out.append(solve_rod(rod, w, mesh, solver, prev, options, obstacles=obstacles))
        prev = out[-1] if out[-1].success else prev
    return RodContactBatch(out, time.perf_counter() - t0)
