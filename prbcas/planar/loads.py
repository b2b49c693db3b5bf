"""Sets of loads: tip wrenches w = [fx, fy, m] (N, N, N·mm), the loading conditions q = 1..N of Eq. (8),
with, optionally, point wrenches and a distributed force along the member (:mod:`prbcas.core.member_loads`)."""

from __future__ import annotations

import numbers

import numpy as np

from ..core.along_member import AlongMember, CarriesLoadsAlong
from ..core.checks import check_load_count, value_range, wrench_rows
from ..core.limits import MAX_LOADS
from ..core.member_loads import PLANAR, STANDARD_GRAVITY, weight_per_length

__all__ = ["LoadSet", "MAX_LOADS", "gravity_load", "value_range", "wrench_rows"]


def gravity_load(beam, direction=(0.0, -1.0), g: float = STANDARD_GRAVITY, linear_density=None) -> tuple:
    """The member's own weight as a distributed force (qx, qy) in N/mm, for ``distributed=``.

    Parameters
    ----------
    beam : Beam
        The member; its mass per length is ``beam.linear_density`` (kg/m, from
        ``Beam.tube(..., density=...)``) unless ``linear_density`` is given.
    direction : (2,) array_like
        The direction of gravity in the base frame (normalised here; default −y).
    g : float
        Gravitational acceleration (m/s², default standard gravity).
    linear_density : float, optional
        Mass per length (kg/m), overriding the beam's.

    Returns
    -------
    tuple of float
        (qx, qy) = ρA·g·d̂ (N/mm), :func:`prbcas.core.member_loads.weight_per_length`.
    """
    rho_a = getattr(beam, "linear_density", None) if linear_density is None else linear_density
    if rho_a is None:
        raise ValueError("the beam has no mass per length: build it with Beam.tube(..., density=kg/m³) or give "
                         "linear_density= (kg/m)")
    d = np.asarray(direction, dtype=float) if not isinstance(direction, str) else direction
    if not isinstance(d, np.ndarray) or d.shape != (2,):
        raise ValueError(f"gravity direction of a planar member must be 2 numbers (x, y), got {direction!r}")
    q = weight_per_length(rho_a, direction, g)
    return float(q[0]), float(q[1])


class LoadSet(CarriesLoadsAlong):
    """N loads: tip wrenches, one per row [fx, fy, m] in N, N and N·mm, and loads along the member.

    Parameters
    ----------
    wrenches : array_like, shape (N, 3) or (3,)
        Finite tip wrenches; a single wrench is accepted as a 3-vector.
    point_loads : mapping, optional
        Arc position s in (0, S] (mm) → (N, 3) array of point wrenches [fx, fy, m] at s (global frame,
        dead loads), or one (3,) wrench for all loads.
    distributed : array_like, optional
        The distributed force (qx, qy) in N/mm: an (N, 2) array (uniform along the member, per load) or
        one pair for all loads, each a number or a profile of s (as EI and κ0).

    Attributes
    ----------
    wrenches : numpy.ndarray
        The tip wrenches (N, 3).
    along : prbcas.core.member_loads.AlongMember
        The loads along the member (``along.is_empty`` for tip loads only).

    Raises
    ------
    ValueError
        If the array is not N×3 with N >= 1, holds non-finite values, or the loads along the member are
        malformed (the message says which and what is allowed).
    """

    def __init__(self, wrenches, *, point_loads=None, distributed=None):
        if isinstance(wrenches, LoadSet) and point_loads is None and distributed is None:
            point_loads, distributed = wrenches.along.subset(slice(None))
        self._w = wrench_rows(wrenches.wrenches if isinstance(wrenches, LoadSet) else wrenches,
                              ("fx", "fy", "m"), "(N, N, N·mm)")
        self.along = AlongMember(PLANAR, self._w.shape[0], point_loads, distributed)

    @property
    def wrenches(self) -> np.ndarray:
        """The N×3 array [fx, fy, m] (read-only)."""
        return self._w

    def __len__(self) -> int:
        return self._w.shape[0]

    def __getitem__(self, index) -> np.ndarray:
        return self._w[index]

    def __array__(self, dtype=None, copy=None):
        return self._w if dtype is None else self._w.astype(dtype)

    def __repr__(self) -> str:
        lo, hi = self._w.min(axis=0), self._w.max(axis=0)
        extra = ""
        if self.along.arcs.size:
            extra += f", point loads at s = {', '.join(f'{a:g}' for a in self.along.arcs)} mm"
        if self.along.shapes is not None:
            extra += ", distributed force"
        return (
            f"LoadSet(N={len(self)}, fx=[{lo[0]:g}, {hi[0]:g}] N, fy=[{lo[1]:g}, {hi[1]:g}] N, "
            f"m=[{lo[2]:g}, {hi[2]:g}] N·mm{extra})"
        )

    @property
    def max_abs(self) -> np.ndarray:
        """max |fx|, max |fy|, max |m| over the set: the normalisers of Eq. (16)."""
        return np.abs(self._w).max(axis=0)

    def subset(self, mask_or_index) -> LoadSet:
        """The loads selected by a boolean mask or an index array (with their loads along the member)."""
        points, dist = self.along.subset(mask_or_index)
        return LoadSet(self._w[mask_or_index], point_loads=points, distributed=dist)

    @classmethod
    def grid(cls, fx=0.0, fy=0.0, m=0.0) -> LoadSet:
        """Cartesian grid of wrenches.

        Parameters
        ----------
        fx, fy, m : float or (start, stop, count)
            Each component as a single value or an inclusive linspace triple (N, N, N·mm).
        """
        a, b, c = value_range(fx, "fx"), value_range(fy, "fy"), value_range(m, "m")
        check_load_count("LoadSet.grid", a, b, c)
        FX, FY, M = np.meshgrid(a, b, c, indexing="ij")
        return cls(np.column_stack([FX.ravel(), FY.ravel(), M.ravel()]))

    def unique(self, rtol: float = 1e-9) -> LoadSet:
        """The distinct wrenches, in the order of their first occurrence.

        Two wrenches are the same when every component agrees to within ``rtol`` × the largest
        |value| of that component over the set (so f·sin 2π ≈ −2.4e-16·f matches f·sin 0 = 0).
        Components are compared on a grid of that spacing, so two values within round-off of a
        grid-cell boundary may stay apart (a chance of about 1e-16/``rtol`` per pair).

        Parameters
        ----------
        rtol : float
            Relative tolerance, in (0, 1e-3].
        """
        if isinstance(rtol, bool) or not isinstance(rtol, numbers.Real) or not 0 < rtol <= 1e-3:
            raise ValueError(f"rtol must be a number in (0, 1e-3], got {rtol!r}")
        rows = self.along.parameters(self._w)  # the tip wrench and every load along the member
        scale = np.abs(rows).max(axis=0)
        step = float(rtol) * np.where(scale > 0, scale, 1.0)
        cells = np.round(rows / step) + 0.0  # + 0.0 makes -0.0 equal to 0.0 byte for byte
        _, first = np.unique(cells, axis=0, return_index=True)
        return self.subset(np.sort(first))

    @classmethod
    def polar(cls, f=0.0, psi=0.0, m=0.0, endpoint: bool = True) -> LoadSet:
        """Polar grid: force magnitude f (N) at angle ψ (rad) from the x axis, and tip moment m (N·mm).

        fx = f·cos ψ and fy = f·sin ψ, as in Eq. (1). Every combination of the three ranges is kept.

        The paper's grids (V-B: f 11 × ψ 31 × m 20 = 6820 loads) are built this way, with ψ from 0
        to 2π inclusive: the f = 0 wrench repeats at every ψ and ψ = 2π repeats ψ = 0, so of V-B's
        6820 loads only 6020 are distinct (:meth:`unique`), and the repeats weigh more in the sums
        of Eq. (14) and the means of Eq. (16). The reproduction keeps the paper's grid, since it
        is what the stated counts mean; ``endpoint=False`` leaves ψ = stop out, and
        :meth:`unique` drops every repeat.

        Parameters
        ----------
        f, psi, m : float or (start, stop, count)
            Each as a single value or an inclusive linspace triple. ψ is in radians: a range may
            span at most 2π, a single angle lies in [−2π, 2π] (a larger value is refused as
            likely degrees).
        endpoint : bool
            Include ψ = stop (default, as ``numpy.linspace``); with False the count angles are
            start + i·(stop − start)/count, i = 0 … count − 1.
        """
        if not isinstance(endpoint, (bool, np.bool_)):
            raise ValueError(f"endpoint must be True or False, got {endpoint!r}")
        a, b, c = value_range(f, "f"), value_range(psi, "psi"), value_range(m, "m")
        span = float(b.max() - b.min()) if b.size > 1 else float(abs(b[0]))
        if span > 2 * np.pi * (1 + 1e-12):
            shown = f"[{psi[0]!r}, {psi[1]!r}]" if b.size > 1 else repr(psi)
            what = "range spans" if b.size > 1 else "angle is"
            raise ValueError(f"psi {shown}: the {what} {span:.6g} rad, more than 2π = 6.283 rad; psi is in radians "
                             "(give e.g. [0, \"2*pi\", 31], not degrees)")
        if not endpoint and b.size > 1:
            b = np.linspace(float(psi[0]), float(psi[1]), b.size, endpoint=False)
        check_load_count("LoadSet.polar", a, b, c)
        F, P, M = np.meshgrid(a, b, c, indexing="ij")
        F, P, M = F.ravel(), P.ravel(), M.ravel()
        return cls(np.column_stack([F * np.cos(P), F * np.sin(P), M]))
