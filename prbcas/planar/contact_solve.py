"""``prbcas.solve_beam`` and ``prbcas.solve_beams`` with an ``obstacles=`` keyword.

Without obstacles they are :func:`prbcas.planar.solve.solve_beam` and
:func:`prbcas.planar.solve.solve_beams` themselves (the same call, bit for bit); with obstacles the
contact solve of :mod:`prbcas.planar.contact`, load by load.
"""

from __future__ import annotations

import time

import numpy as np

from ..core.contact_batch import ContactSolutions
from . import solve as _solve
from .contact import solve_contact
from .loads import LoadSet
from .solution import BeamSolution

__all__ = ["solve_beam", "solve_beams", "ContactBatch"]


def _refuse_spatial(member) -> None:
    from .member import Beam

    if not isinstance(member, Beam):
        raise ValueError(f"obstacles: prbcas.solve_beam solves a planar prbcas.Beam, got {type(member).__name__} "
                         "(a spatial rod's contact: prbcas.spatial.solve_rod(rod, wrench, obstacles=[...]))")


def solve_beam(beam, wrench, mesh=None, solver: str = "newton", guess=None, options=None, *, obstacles=None,
               point_loads=None, distributed=None):
    """:func:`prbcas.planar.solve.solve_beam`, against ``obstacles`` if given (:mod:`prbcas.obstacles`).

    With obstacles the result is a :class:`prbcas.planar.contact.ContactSolution` whose ``contacts``
    hold each contact's arc ``s`` (mm), ``force`` on the member (N, base frame) and ``point`` (mm);
    ``guess`` is then a previous :class:`prbcas.BeamSolution` of the same member (the detection
    starts from its shape; default the unloaded shape) and ``solver`` is not used (the contact solve
    has its own: IPOPT, then Newton under the contact forces).
    """
    if obstacles is None:
        return _solve.solve_beam(beam, wrench, mesh, solver, guess, options, point_loads=point_loads,
                                 distributed=distributed)
    _refuse_spatial(beam)
    if guess is not None and not isinstance(guess, BeamSolution):
        raise ValueError("with obstacles, guess must be a prbcas.BeamSolution of the same member (a previous "
                         f"solution), got {type(guess).__name__}")
    return solve_contact(beam, wrench, obstacles, mesh, options, point_loads, distributed, guess=guess)


class ContactBatch(ContactSolutions):
    """The contact solutions of a load set, one :class:`ContactSolution` per load (``solutions``)."""

    @property
    def tips(self) -> np.ndarray:
        """N×3 tip poses (NaN rows for failed loads)."""
        return np.array([s.tip if s.success else np.full(3, np.nan) for s in self.solutions])


def solve_beams(beam, loads, mesh=None, solver: str = "newton", progress: bool = False, executor=None,
                chunk_size=None, compiled=None, options=None, *, obstacles=None, point_loads=None,
                distributed=None):
    """:func:`prbcas.planar.solve.solve_beams`, against ``obstacles`` if given: then a :class:`ContactBatch`,
    each load solved by :func:`solve_beam` in this process (``executor``, ``chunk_size`` and
    ``compiled`` are for the sweep without obstacles; tip wrenches only with obstacles, and the
    loads along the member by the keywords). The loads are solved in the order given, each from the
    previous converged solution, so that an ordered load path stays on one branch."""
    if obstacles is None:
        return _solve.solve_beams(beam, loads, mesh, solver, progress, executor, chunk_size, compiled, options,
                                  point_loads=point_loads, distributed=distributed)
    _refuse_spatial(beam)
    if isinstance(loads, LoadSet):
        if not loads.along.is_empty:
            raise ValueError("obstacles: give the loads along the member as point_loads=/distributed= keywords")
        W = loads.wrenches
    else:
        W = LoadSet(loads).wrenches
    t0 = time.perf_counter()
    out, prev = [], None
    for w in W:  # in the given order, each load starting from the previous solution (one branch)
        out.append(solve_contact(beam, w, obstacles, mesh, options, point_loads, distributed, guess=prev))
        prev = out[-1] if out[-1].success else prev
    return ContactBatch(out, time.perf_counter() - t0)
