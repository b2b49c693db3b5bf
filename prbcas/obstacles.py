"""Rigid obstacles a member may touch: frictionless, unilateral, in the base frame (mm); planar or spatial.

Each obstacle has a signed gap g(r) of a point r of the member's centreline (mm): g > 0 where the
member may be, g = 0 on the obstacle's surface, g < 0 inside the obstacle; and the outward normal
∇g(r) (a unit vector): the direction of the contact force the obstacle exerts on the member,
f = λ ∇g with λ ≥ 0 (N). The kinds:

* :class:`Point` ``(center, radius=0.0)``: a pin or a round post, g = |r − c| − R; with a 3-vector
  centre a sphere (or, radius 0, a point in space);
* :class:`Wall` ``(point, normal)``: the half-plane the member keeps to the normal's side of,
  g = n̂·(r − p); with 3-vectors a half-space;
* :class:`Circle` ``(center, radius, inside=True)``: a lumen the member keeps inside, g = R − |r − c|
  (or, with ``inside=False``, a round obstacle kept outside, as :class:`Point`); planar only;
* :class:`Cylinder` ``(point, axis, radius, inside=True)``: spatial only, a straight tube the member keeps
  inside, g = R − |P(r − p)| with P the projection across the axis (or a round bar kept outside).

An obstacle's :attr:`Obstacle.dim` (2 or 3) is that of its vectors: a planar member takes planar
obstacles, the spatial rod spatial ones (:func:`check_obstacles`).

The gaps are written with operations that NumPy arrays and CasADi symbols share, so one
definition serves the checks (NumPy) and the constrained energy minimisation (CasADi) of
:mod:`prbcas.planar.contact_detect`. The contact conditions are those of the centreline (the
member's thickness is not modelled: give the obstacle the member's radius added).
"""

from __future__ import annotations

import numpy as np

from .core.checks import real_array

__all__ = ["Obstacle", "Point", "Wall", "Circle", "Cylinder", "check_obstacles"]


_COUNT = {2: "two", 3: "three"}


def _vector(value, what: str, dims=(2, 3)) -> np.ndarray:
    """Two (planar) or three (spatial) finite numbers, of a length in ``dims``; else one ValueError line."""
    try:
        size = 0 if isinstance(value, (str, bytes)) else int(np.size(value))
    except (TypeError, ValueError):  # a ragged sequence
        size = 0
    if size in dims or len(dims) == 1:
        need = _COUNT[size if size in dims else dims[0]]
    else:
        need = " or ".join(f"{_COUNT[d]} ({'planar' if d == 2 else 'spatial'})" for d in dims)
    v = real_array(value, f"{what} must be {need} finite numbers (mm)")
    if v.ndim != 1 or v.size not in dims or not np.isfinite(v).all():
        raise ValueError(f"{what} must be {need} finite numbers (mm), got {value!r}")
    return v


def _same_dim(what: str, *vectors) -> None:
    if len({v.size for v in vectors}) > 1:
        raise ValueError(f"{what} must all be planar (2) or all spatial (3), got sizes {[v.size for v in vectors]}")


def _norm(*components):
    """The Euclidean norm of components that are arrays or CasADi expressions."""
    return sum(c ** 2 for c in components) ** 0.5


def _radius(value, what: str, positive: bool) -> float:
    r = real_array(value, f"{what} must be a finite number (mm)")
    if r.ndim or not np.isfinite(r) or r < 0 or (positive and r == 0):
        need = "positive" if positive else "non-negative"
        raise ValueError(f"{what} must be a {need} finite number (mm), got {value!r}")
    return float(r)


class Obstacle:
    """A rigid, frictionless, unilateral obstacle: :meth:`gap` and :meth:`normal` of points."""

    #: Whether the surface is smooth enough for a contact in the member's span to be a point of
    #: tangency (False for a zero-radius pin, where the member's own normal carries the force).
    smooth = True
    #: 2 for a planar obstacle, 3 for a spatial one.
    dim = 2

    def gap(self, x, y, z=None):
        """The signed gap g (mm) of the points (x, y) (planar) or (x, y, z) (spatial): arrays or CasADi
        expressions."""
        raise NotImplementedError

    def normal(self, points) -> np.ndarray:
        """The unit outward normals ∇g at ``points`` (P×dim, mm; extra columns ignored): P×dim."""
        raise NotImplementedError

    def gaps(self, points) -> np.ndarray:
        """g at the rows of ``points`` (P×2 or P×3 for a planar obstacle, whose third column (θ) is ignored;
        P×3 for a spatial one), mm: (P,)."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        return np.asarray(self.gap(*(p[:, i] for i in range(self.dim))), dtype=float)

    def _rows(self, points) -> np.ndarray:
        return np.atleast_2d(np.asarray(points, dtype=float))[:, :self.dim]


class Point(Obstacle):
    """A pin (``radius`` 0) or a round post of ``radius`` R at ``center`` (mm): g = |r − c| − R; with a
    3-vector ``center`` a sphere (radius 0: a point in space)."""

    def __init__(self, center, radius: float = 0.0):
        self.center = _vector(center, "Point center")
        self.dim = self.center.size
        self.radius = _radius(radius, "Point radius", positive=False)
        self.smooth = self.radius > 0

    def gap(self, x, y, z=None):
        c = self.center
        d = (x - c[0], y - c[1]) if self.dim == 2 else (x - c[0], y - c[1], z - c[2])
        return _norm(*d) - self.radius

    def normal(self, points) -> np.ndarray:
        d = self._rows(points) - self.center
        return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)

    def __repr__(self) -> str:
        return f"Point(center={self.center.tolist()}, radius={self.radius:g})"


class Wall(Obstacle):
    """The boundary through ``point`` (mm) of the half-plane (2-vectors) or half-space (3-vectors) the
    member keeps to ``normal``'s side of: g = n̂·(r − p)."""

    def __init__(self, point, normal):
        self.point = _vector(point, "Wall point")
        n = _vector(normal, "Wall normal")
        _same_dim("Wall point and normal", self.point, n)
        self.dim = n.size
        size = float(np.linalg.norm(n))
        if not size > 1e-12:
            raise ValueError(f"Wall normal must be a nonzero direction, got {normal!r}")
        self.unit_normal = n / size

    def gap(self, x, y, z=None):
        n, p = self.unit_normal, self.point
        out = n[0] * (x - p[0]) + n[1] * (y - p[1])
        return out if self.dim == 2 else out + n[2] * (z - p[2])

    def normal(self, points) -> np.ndarray:
        return np.tile(self.unit_normal, (np.atleast_2d(points).shape[0], 1))

    def __repr__(self) -> str:
        return f"Wall(point={self.point.tolist()}, normal={self.unit_normal.tolist()})"


class Circle(Obstacle):
    """A circle of ``radius`` R at ``center`` (mm): a lumen kept inside (g = R − |r − c|) or, with
    ``inside=False``, a disc kept outside (g = |r − c| − R). Planar only (in space: :class:`Cylinder`)."""

    def __init__(self, center, radius: float, inside: bool = True):
        self.center = _vector(center, "Circle center", dims=(2,))
        self.radius = _radius(radius, "Circle radius", positive=True)
        self.inside = _inside(inside, "Circle")

    def gap(self, x, y, z=None):
        d = _norm(x - self.center[0], y - self.center[1])
        return self.radius - d if self.inside else d - self.radius

    def normal(self, points) -> np.ndarray:
        d = self._rows(points) - self.center
        u = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
        return -u if self.inside else u

    def __repr__(self) -> str:
        return f"Circle(center={self.center.tolist()}, radius={self.radius:g}, inside={self.inside})"


def _inside(value, what: str) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{what} inside must be True or False, got {value!r}")
    return bool(value)


class Cylinder(Obstacle):
    """A straight circular tube of ``radius`` R about the line through ``point`` along ``axis`` (3-vectors,
    mm): a lumen kept inside (g = R − |P(r − p)|, P = I − ââᵀ) or, ``inside=False``, a bar kept outside
    (g = |P(r − p)| − R). Spatial only."""

    dim = 3

    def __init__(self, point, axis, radius: float, inside: bool = True):
        self.point = _vector(point, "Cylinder point", dims=(3,))
        a = _vector(axis, "Cylinder axis", dims=(3,))
        size = float(np.linalg.norm(a))
        if not size > 1e-12:
            raise ValueError(f"Cylinder axis must be a nonzero direction, got {axis!r}")
        self.axis = a / size
        self.radius = _radius(radius, "Cylinder radius", positive=True)
        self.inside = _inside(inside, "Cylinder")

    def gap(self, x, y, z=None):
        d = (x - self.point[0], y - self.point[1], z - self.point[2])
        along = sum(a * c for a, c in zip(self.axis, d))
        dist = _norm(*(c - along * a for a, c in zip(self.axis, d)))
        return self.radius - dist if self.inside else dist - self.radius

    def normal(self, points) -> np.ndarray:
        d = self._rows(points) - self.point
        across = d - np.outer(d @ self.axis, self.axis)
        u = across / np.maximum(np.linalg.norm(across, axis=1, keepdims=True), 1e-300)
        return -u if self.inside else u

    def __repr__(self) -> str:
        return (f"Cylinder(point={self.point.tolist()}, axis={self.axis.tolist()}, radius={self.radius:g}, "
                f"inside={self.inside})")


_KINDS = {2: "prbcas.obstacles Point/Wall/Circle", 3: "prbcas.obstacles Point/Wall/Cylinder"}


def check_obstacles(obstacles, dim: int = 2) -> list:
    """``obstacles`` as a list of :class:`Obstacle` (one, or a sequence of them) of dimension ``dim`` (2 for a
    planar member, 3 for the spatial rod), else one clear ValueError."""
    if isinstance(obstacles, Obstacle):
        obstacles = [obstacles]
    if obstacles is None or isinstance(obstacles, (str, bytes)):
        raise ValueError(f"obstacles must be a sequence of {_KINDS[dim]}, got {obstacles!r}")
    try:
        items = list(obstacles)
    except TypeError:
        raise ValueError(f"obstacles must be a sequence of {_KINDS[dim]}, got {type(obstacles).__name__}") from None
    for i, o in enumerate(items):
        if not isinstance(o, Obstacle):
            raise ValueError(f"obstacles must be {_KINDS[dim]}, got {type(o).__name__} {o!r}")
        if o.dim != dim:
            raise ValueError(_dim_message(i, o, dim))
    return items


def _dim_message(i: int, o, dim: int) -> str:
    if dim == 3:
        return (f"obstacles: obstacle {i} ({o!r}) is two-dimensional (planar only): the spatial rod takes spatial "
                "obstacles (Point/Wall with 3-vectors, Cylinder)")
    return (f"obstacles: obstacle {i} ({o!r}) is three-dimensional: a planar member takes planar obstacles "
            "(Point/Wall/Circle with 2-vectors; the spatial rod takes spatial ones)")
