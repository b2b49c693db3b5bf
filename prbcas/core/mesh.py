"""The collocation mesh of the continuum solve and its limits (degree, memory, resolvable rotation).

A :class:`Mesh` is K equal intervals of [0, S] carrying polynomials of degree d
(:mod:`prbcas.planar.collocation`). Its limits are checked before anything is allocated: the
degree is bounded by CasADi's Legendre collocation points, the size by a measured memory model
(:meth:`Mesh.memory_estimate`), and for a given member the unloaded rotation within one interval by
what the mesh can resolve (:meth:`Mesh.check_member`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.polynomial import legendre as npleg

from .profiles.profile import check_at_points


@dataclass(frozen=True)
class Mesh:
    """Collocation mesh: ``intervals`` equal intervals with polynomials of ``degree``.

    The defaults give a tip pose accurate to better than 1e-8·S on the paper's members over their
    load ranges (``tests/planar/test_continuum.py`` checks it against closed-form solutions).

    Limits, checked before anything is allocated:

    * ``degree`` <= :attr:`MAX_DEGREE` = 9, the highest order of CasADi's Legendre collocation points;
    * ``intervals`` <= :attr:`MAX_INTERVALS`;
    * :meth:`memory_estimate` <= :attr:`MEMORY_BUDGET`, see there;
    * for a given member, the unloaded rotation within one interval at most
      :attr:`MAX_TURN_PER_DEGREE`·degree (:meth:`check_member`).
    """

    intervals: int = 16
    degree: int = 5

    #: Highest degree: ``casadi.collocation_points(d, "legendre")`` supports d <= 9.
    MAX_DEGREE: ClassVar[int] = 9
    #: Most intervals (a typo guard; the memory bound is usually the tighter one).
    MAX_INTERVALS: ClassVar[int] = 100_000
    #: Memory a mesh may need for its collocation and solves (bytes).
    MEMORY_BUDGET: ClassVar[int] = 2 * 2**30
    #: Cost model of :meth:`memory_estimate` in bytes: a·n² + b·n for n = intervals·degree unknowns.
    #: Measured (peak resident memory of one ``solve_beam`` of the CTR tube above the imported
    #: package, d = 5) with the sparse O(K) operators: n = 1000: 19 MiB, 5000: 65 MiB, 15 000:
    #: 163 MiB, 30 000: 314 MiB, i.e. 10.5-13 kB per unknown and no quadratic term; b = 16 kB leaves
    #: a margin. (With the earlier dense operators it was 620 bytes per n²: re-measure after changes.)
    BYTES_PER_UNKNOWN_SQUARED: ClassVar[float] = 0.0
    BYTES_PER_UNKNOWN: ClassVar[float] = 16_000.0
    #: Largest unloaded rotation θ0 (rad) within one interval, per degree: measured, the default
    #: resolution tolerance accepts at most 1.75 d rad (d = 2) to 2.7 d rad (d = 9) per interval;
    #: 4 d leaves a margin, so the a-priori refusal never rejects a resolvable member.
    MAX_TURN_PER_DEGREE: ClassVar[float] = 4.0
    #: Unloaded rotation per interval, per degree, that the suggested mesh of a refusal aims at
    #: (inside the measured resolvable range, so the suggestion solves).
    SUGGESTED_TURN_PER_DEGREE: ClassVar[float] = 1.5

    def __post_init__(self):
        for name, low, high in (("intervals", 1, self.MAX_INTERVALS), ("degree", 1, self.MAX_DEGREE)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not low <= v <= high:
                why = " (CasADi's Legendre collocation supports degree <= 9)" if name == "degree" else ""
                raise ValueError(f"mesh {name} must be an integer in [{low}, {high}]{why}, got {v!r}")
        need = self.memory_estimate()
        if need > self.MEMORY_BUDGET:
            n_max = self.max_unknowns()
            raise ValueError(
                f"a mesh of {self.intervals} intervals of degree {self.degree} ({self.intervals * self.degree} "
                f"unknowns) needs about {need / 2**30:.3g} GiB; at most {self.MEMORY_BUDGET / 2**30:g} GiB "
                f"(Mesh.MEMORY_BUDGET): use intervals*degree <= {n_max}")

    @classmethod
    def max_unknowns(cls) -> int:
        """The largest intervals·degree whose :meth:`memory_estimate` fits :attr:`MEMORY_BUDGET`."""
        a, b, budget = cls.BYTES_PER_UNKNOWN_SQUARED, cls.BYTES_PER_UNKNOWN, cls.MEMORY_BUDGET
        if a == 0:
            return int(budget // b)
        return int((-b + (b * b + 4.0 * a * budget) ** 0.5) / (2.0 * a))

    def memory_estimate(self) -> float:
        """Estimated peak memory (bytes) of one collocation and its solves:
        :attr:`BYTES_PER_UNKNOWN_SQUARED`·n² + :attr:`BYTES_PER_UNKNOWN`·n, n = intervals·degree."""
        n = float(self.intervals) * float(self.degree)
        return self.BYTES_PER_UNKNOWN_SQUARED * n * n + self.BYTES_PER_UNKNOWN * n

    def check_member(self, beam) -> None:
        """Refuse a member whose unloaded shape turns too much within one interval to be resolved.

        ``beam`` is any member with a ``length`` (mm) and a ``curvature(s)`` (1/mm).

        The rotation within interval k is ∫|κ0| ds over it (2d + 2-point Gauss rule); above
        :attr:`MAX_TURN_PER_DEGREE`·degree rad no solve can pass the resolution check. The message
        says how many intervals would be needed, or that no mesh within the limits suffices.
        """
        K, d, S = self.intervals, self.degree, beam.length
        gx, gw = npleg.leggauss(2 * d + 2)
        h = S / K
        pts = (np.arange(K)[:, None] + (gx[None, :] + 1.0) / 2.0) * h
        with np.errstate(all="ignore"):
            kappa = beam.curvature(pts)
            turn = np.abs(kappa) @ (gw * h / 2.0)
        check_at_points(kappa.ravel(), pts.ravel(), "curvature", positive=False)
        limit = self.MAX_TURN_PER_DEGREE * d
        worst = float(np.max(turn)) if np.all(np.isfinite(turn)) else np.inf
        if worst <= limit:
            return
        total = float(np.sum(turn))
        need = int(np.ceil(total / (self.SUGGESTED_TURN_PER_DEGREE * d))) if np.isfinite(total) else None
        fits = need is not None and need <= self.MAX_INTERVALS and Mesh._fits(need, d)
        advice = (f"use at least {need} intervals ([mesh] intervals / Mesh(intervals={need}, degree={d}))"
                  if fits else "no mesh within the limits resolves this member (reduce the curvature)")
        raise ValueError(
            f"curvature: the unloaded member turns by {worst:.3g} rad within one mesh interval "
            f"({K} intervals of {h:.3g} mm) and {total:.3g} rad in all; a mesh of degree {d} resolves at most "
            f"{limit:g} rad per interval: {advice}")

    def knots(self, length: float, breakpoints=()) -> np.ndarray:
        """The interval ends on [0, S]: :attr:`intervals` equal intervals with a knot at every breakpoint.

        A load along the member makes the curvature (point force) or the rotation's derivative (point
        moment) jump at its arc, which no polynomial within one interval represents: the knots go there,
        so the accuracy of the uniform mesh is kept (``prbcas.core.member_loads``). A breakpoint within
        :attr:`MOVE_FRACTION` of an interval of an interior knot that no other breakpoint took moves that
        knot; otherwise it splits its interval. With no breakpoints this is ``linspace(0, S, K + 1)``.
        """
        K, S = self.intervals, float(length)
        knots = np.linspace(0.0, S, K + 1)
        h = S / K
        fixed = {0, K}
        extra = []
        for b in sorted(float(x) for x in breakpoints):
            if not 0.0 < b < S:
                raise ValueError(f"a mesh breakpoint must lie inside (0, {S:g}) mm, got {b!r}")
            k = int(round(b / h))
            if np.isclose(b, knots[k], rtol=0.0, atol=1e-12 * S) and k in fixed:
                continue  # already a knot (a repeated breakpoint)
            if k not in fixed and abs(b - knots[k]) <= self.MOVE_FRACTION * h:
                knots[k] = b
                fixed.add(k)
            elif not np.isclose(b, knots, rtol=0.0, atol=1e-12 * S).any() and b not in extra:
                extra.append(b)
        return np.union1d(knots, extra) if extra else knots

    #: A breakpoint this close to an interior knot (fraction of an interval) moves it (see :meth:`knots`).
    MOVE_FRACTION: ClassVar[float] = 0.3

    @classmethod
    def _fits(cls, intervals: int, degree: int) -> bool:
        n = float(intervals) * degree
        return cls.BYTES_PER_UNKNOWN_SQUARED * n * n + cls.BYTES_PER_UNKNOWN * n <= cls.MEMORY_BUDGET
