"""The loads along the member that a load set carries, per load: :class:`AlongMember`, and the load sets'
views of them (:class:`CarriesLoadsAlong`).

A load set (:class:`prbcas.LoadSet`, :class:`prbcas.spatial.SpatialLoadSet`) holds its tip wrenches as
rows and its loads along the member as one :class:`AlongMember`: point-wrench arcs and values and the
distributed force, parsed and checked by :mod:`prbcas.core.member_loads`, which also turns them into
the :class:`~prbcas.core.member_loads.LoadLayout` a solve uses.
"""

from __future__ import annotations

import numpy as np

from .member_loads import SPATIAL, LoadKind, LoadLayout, parse_distributed, parse_point_loads

__all__ = ["AlongMember", "CarriesLoadsAlong"]


class AlongMember:
    """The loads along the member of a load set: point-wrench arcs and values, distributed force, per load.

    Held by :class:`prbcas.LoadSet` and the spatial load set (whose rows are the tip wrenches). The arcs
    are checked against the member's length when a solve builds the :class:`LoadLayout`
    (:meth:`layout`).

    Attributes
    ----------
    arcs : numpy.ndarray
        Sorted distinct point-load arcs (P,), mm.
    values : numpy.ndarray
        Point wrenches (N, P, c), one row per load.
    shapes : tuple or None
        Shapes of the distributed force (numbers or profiles), None without one.
    coefficients : numpy.ndarray or None
        Distributed coefficients (N, nf): the uniform force per load, or 1 for a profile component.
    """

    def __init__(self, kind: LoadKind, count: int, point_loads=None, distributed=None):
        self.kind, self.count = kind, count
        self.arcs, self.values = parse_point_loads(point_loads, kind, np.inf, count=count)
        self.shapes, self.coefficients = parse_distributed(distributed, kind, count)
        for arr in (self.values, self.coefficients):
            if arr is not None:
                arr.setflags(write=False)

    @classmethod
    def of_call(cls, kind: LoadKind, carried, count: int, single: bool, point_loads, distributed,
                noun: str) -> AlongMember | None:
        """The loads along the member of one call: those a load set carries (``carried``, its ``along``, or
        None when the call gave bare wrenches) or the ``point_loads``/``distributed`` keywords; None if
        there are none. One wrench (``single``): ``point_loads`` a sequence of (s, *wrench) tuples; several:
        the load set's mapping form. ``noun`` names the load set in the message refusing both forms."""
        given = point_loads is not None or distributed is not None
        if carried is not None:
            if given:
                raise ValueError(f"give the loads along the {'rod' if kind is SPATIAL else 'member'} in the {noun} "
                                 "or as point_loads/distributed, not both")
            along = carried
        elif not given:
            return None
        elif single:
            arcs, values = parse_point_loads(point_loads, kind, np.inf)
            along = cls(kind, 1, {float(s): v for s, v in zip(arcs, values)} or None, distributed)
        else:
            along = cls(kind, count, point_loads, distributed)
        return None if along.is_empty else along

    @property
    def is_empty(self) -> bool:
        """No point load and no distributed force."""
        return self.arcs.size == 0 and self.shapes is None

    def layout(self, length: float) -> LoadLayout:
        """The :class:`LoadLayout` on a member of ``length`` (ValueError if an arc lies beyond it)."""
        return LoadLayout(length, self.kind, self.arcs, self.shapes)

    def parameters(self, tips: np.ndarray) -> np.ndarray:
        """(N, n_params): each load's parameter vector [tip, point wrenches, coefficients]."""
        parts = [np.asarray(tips, float), self.values.reshape(self.count, -1)]
        if self.shapes is not None:
            parts.append(self.coefficients)
        return np.hstack(parts)

    def subset(self, index) -> tuple:
        """(point_loads mapping, distributed) of the selected loads, to build the subset's load set."""
        points = {float(s): self.values[index, j] for j, s in enumerate(self.arcs)}
        dist = None
        if self.shapes is not None:
            coeffs = self.coefficients[index]
            dist = coeffs if all(isinstance(s, float) and s == 1.0 for s in self.shapes) else self._profiles(coeffs)
        return (points or None), dist

    def _profiles(self, coeffs):
        if not np.all(coeffs == coeffs[:1]):  # pragma: no cover - profiles carry coefficient 1 for all loads
            raise ValueError("a distributed profile with per-load coefficients cannot be subset")
        return tuple(s if not isinstance(s, float) else s * c for s, c in zip(self.shapes, coeffs[0]))

    def point_loads(self) -> dict:
        """{arc: (N, c) read-only wrenches}."""
        return {float(s): self.values[:, j] for j, s in enumerate(self.arcs)}


class CarriesLoadsAlong:
    """The loads-along-the-member views of a load set that holds an :class:`AlongMember` as ``along``
    (:class:`prbcas.LoadSet`, :class:`prbcas.spatial.SpatialLoadSet`)."""

    along: AlongMember

    @property
    def point_loads(self) -> dict:
        """{arc s (mm): (N, c) point wrenches, one row per load}; empty for tip loads only."""
        return self.along.point_loads()

    @property
    def distributed(self):
        """The distributed force's coefficients (N, nf) (N/mm, or 1 for a profile component), or None."""
        return self.along.coefficients
