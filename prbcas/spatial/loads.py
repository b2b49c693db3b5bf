"""Sets of spatial tip wrenches w = [fx, fy, fz, mx, my, mz] (N, N·mm), dead loads in the base frame.

A separate type from the planar :class:`prbcas.LoadSet`, whose rows are [fx, fy, m] by contract:
mixing the two would silently reinterpret columns. :meth:`SpatialLoadSet.from_planar` embeds a
planar set (fz = mx = my = 0, mz = m).
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from ..core.along_member import AlongMember, CarriesLoadsAlong
from ..core.checks import check_load_count, value_range, wrench_rows
from ..core.limits import MAX_LOADS
from ..core.member_loads import SPATIAL
from ..planar.loads import LoadSet

COLUMNS = ("fx", "fy", "fz", "mx", "my", "mz")


def _embed(W: np.ndarray) -> np.ndarray:
    """Planar wrenches (N, 3) [fx, fy, m] as spatial ones (N, 6) [fx, fy, 0, 0, 0, m]."""
    out = np.zeros((W.shape[0], 6))
    out[:, 0], out[:, 1], out[:, 5] = W[:, 0], W[:, 1], W[:, 2]
    return out


def sphere_directions(count: int) -> np.ndarray:
    """``count`` unit vectors spread evenly over the sphere (Fibonacci lattice), deterministic."""
    if isinstance(count, bool) or not isinstance(count, numbers.Integral) or count < 1:
        raise ValueError(f"directions must be an integer >= 1, got {count!r}")
    i = np.arange(count) + 0.5
    z = 1.0 - 2.0 * i / count
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


class SpatialLoadSet(CarriesLoadsAlong):
    """N spatial loads: tip wrenches, one per row [fx, fy, fz, mx, my, mz] (N, N·mm), and loads along the rod.

    Parameters
    ----------
    wrenches : array_like (N, 6) or (6,)
    point_loads : mapping, optional
        Arc position s in (0, S] (mm) → (N, 6) array of point wrenches at s (base frame, dead loads), or
        one (6,) wrench for all loads.
    distributed : array_like, optional
        The distributed force (qx, qy, qz) in N/mm: an (N, 3) array or one triple for all loads (numbers
        or profiles of s).

    Attributes
    ----------
    wrenches : numpy.ndarray
        The tip wrenches (N, 6).
    along : prbcas.core.member_loads.AlongMember
        The loads along the rod (``along.is_empty`` for tip loads only).

    Raises
    ------
    ValueError
        If the array is not N×6 with N >= 1 or holds non-finite values.
    """

    def __init__(self, wrenches, *, point_loads=None, distributed=None):
        if isinstance(wrenches, SpatialLoadSet):
            if point_loads is None and distributed is None:
                point_loads, distributed = wrenches.along.subset(slice(None))
            wrenches = wrenches.wrenches
        if isinstance(wrenches, (str, bytes)) or isinstance(wrenches, LoadSet):
            raise ValueError("wrenches must be an N×6 array [fx, fy, fz, mx, my, mz]; convert a planar "
                             "LoadSet with SpatialLoadSet.from_planar")
        self._w = wrench_rows(wrenches, COLUMNS, "(N, N·mm)")
        self.along = AlongMember(SPATIAL, self._w.shape[0], point_loads, distributed)

    @property
    def wrenches(self) -> np.ndarray:
        """The N×6 array (read-only)."""
        return self._w

    def __len__(self) -> int:
        return self._w.shape[0]

    def __getitem__(self, index):
        return self._w[index]

    def __array__(self, dtype=None, copy=None):
        return self._w if dtype is None else self._w.astype(dtype)

    @property
    def max_abs(self) -> np.ndarray:
        """max_q |w| per column (the normalisers of the wrench errors)."""
        return np.abs(self._w).max(axis=0)

    def subset(self, index) -> SpatialLoadSet:
        """The loads selected by a boolean mask or an index array."""
        points, dist = self.along.subset(index)
        return SpatialLoadSet(self._w[index], point_loads=points, distributed=dist)

    def __repr__(self) -> str:
        return f"SpatialLoadSet(N={len(self)}, max |F| = {np.linalg.norm(self._w[:, :3], axis=1).max():g} N, " \
               f"max |M| = {np.linalg.norm(self._w[:, 3:], axis=1).max():g} N·mm)"

    @classmethod
    def from_planar(cls, loads) -> SpatialLoadSet:
        """Embed planar loads: wrenches [fx, fy, m] as [fx, fy, 0, 0, 0, m], point loads likewise, (qx, qy) as
        (qx, qy, 0)."""
        loads = loads if isinstance(loads, LoadSet) else LoadSet(loads)
        out = _embed(np.asarray(loads.wrenches))
        points = {s: _embed(v) for s, v in loads.point_loads.items()} or None
        dist = None
        along = loads.along
        if along.shapes is not None:
            dist = (np.hstack([along.coefficients, np.zeros((len(loads), 1))])
                    if all(isinstance(v, float) and v == 1.0 for v in along.shapes)
                    else (*along.subset(slice(None))[1], 0.0))
        return cls(out, point_loads=points, distributed=dist)

    @classmethod
    def grid(cls, fx=0.0, fy=0.0, fz=0.0, mx=0.0, my=0.0, mz=0.0) -> SpatialLoadSet:
        """Cartesian grid; each component a number or an inclusive (start, stop, count) triple."""
        axes = [value_range(v, k) for k, v in zip(COLUMNS, (fx, fy, fz, mx, my, mz))]
        check_load_count("SpatialLoadSet.grid", *axes)
        mesh = np.meshgrid(*axes, indexing="ij")
        return cls(np.column_stack([m.ravel() for m in mesh]))

    @classmethod
    def spherical(cls, f, directions: int, m=0.0, moment_axes: bool = True) -> SpatialLoadSet:
        """Forces of every direction combined with moments about each axis.

        The force set is every magnitude of ``f`` along each of ``directions`` unit vectors spread
        evenly over the sphere (:func:`sphere_directions`); a zero magnitude is kept once. The moment
        set is every magnitude of ``m`` about +x, −x, +y, −y, +z, −z (``moment_axes``; a zero kept
        once), or, with ``moment_axes=False``, about the same sphere directions as the force. Every
        force is combined with every moment.

        Parameters
        ----------
        f : float or (start, stop, count)
            Force magnitudes (N), >= 0.
        directions : int
            Number of force directions.
        m : float or (start, stop, count)
            Moment magnitudes (N·mm), >= 0.
        moment_axes : bool
            Moments about the coordinate axes (default) or about the force directions' lattice.
        """
        fm, mm = value_range(f, "f"), value_range(m, "m")
        if (fm < 0).any() or (mm < 0).any():
            raise ValueError("force and moment magnitudes must be >= 0 (directions give the sign)")
        dirs = sphere_directions(directions)
        mdirs = np.vstack([np.eye(3), -np.eye(3)])[[0, 3, 1, 4, 2, 5]] if moment_axes else dirs

        def combine(mags, units):
            rows = [np.zeros(3)] if (mags == 0).any() else []
            rows += [a * u for a in mags[mags > 0] for u in units]
            return np.array(rows)

        F, M = combine(fm, dirs), combine(mm, mdirs)
        total = len(F) * len(M)
        if total > MAX_LOADS:
            raise ValueError(f"SpatialLoadSet.spherical would make {total} loads; at most {MAX_LOADS} allowed")
        return cls(np.hstack([np.repeat(F, len(M), axis=0), np.tile(M, (len(F), 1))]))
