"""Rigid planar obstacles a member may touch: frictionless, unilateral, in the base frame (mm).

Each obstacle has a signed gap g(r) of a point r of the member's centreline (mm): g > 0 where the
member may be, g = 0 on the obstacle's surface, g < 0 inside the obstacle; and the outward normal
∇g(r) (a unit vector): the direction of the contact force the obstacle exerts on the member,
f = λ ∇g with λ ≥ 0 (N). The three kinds:

* :class:`Point` ``(center, radius=0.0)``: a pin or a round post, g = |r − c| − R;
* :class:`Wall` ``(point, normal)``: the half-plane the member keeps to the normal's side of,
  g = n̂·(r − p);
* :class:`Circle` ``(center, radius, inside=True)``: a lumen the member keeps inside, g = R − |r − c|
  (or, with ``inside=False``, a round obstacle kept outside, as :class:`Point`).

The gaps are written with operations that NumPy arrays and CasADi symbols share, so one
definition serves the checks (NumPy) and the constrained energy minimisation (CasADi) of
:mod:`prbcas.planar.contact_detect`. The contact conditions are those of the centreline (the
member's thickness is not modelled: give the obstacle the member's radius added).
"""

from __future__ import annotations

import numpy as np

from .core.checks import real_array

__all__ = ["Obstacle", "Point", "Wall", "Circle", "check_obstacles"]


def _vector(value, what: str) -> np.ndarray:
    v = real_array(value, f"{what} must be two finite numbers (mm)")
    if v.shape != (2,) or not np.isfinite(v).all():
        raise ValueError(f"{what} must be two finite numbers (mm), got {value!r}")
    return v


def _radius(value, what: str, positive: bool) -> float:
    r = real_array(value, f"{what} must be a finite number (mm)")
    if r.ndim or not np.isfinite(r) or r < 0 or (positive and r == 0):
        need = "positive" if positive else "non-negative"
        raise ValueError(f"{what} must be a {need} finite number (mm), got {value!r}")
    return float(r)


class Obstacle:
    """A rigid, frictionless, unilateral planar obstacle: :meth:`gap` and :meth:`normal` of points."""

    #: Whether the surface is smooth enough for a contact in the member's span to be a point of
    #: tangency (False for a zero-radius pin, where the member's own normal carries the force).
    smooth = True

    def gap(self, x, y):
        """The signed gap g (mm) of the points (x, y) (arrays or CasADi expressions)."""
        raise NotImplementedError

    def normal(self, points) -> np.ndarray:
        """The unit outward normals ∇g at ``points`` (P×2, mm): P×2."""
        raise NotImplementedError

    def gaps(self, points) -> np.ndarray:
        """g at the rows of ``points`` (P×2 or P×3, mm): (P,)."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        return np.asarray(self.gap(p[:, 0], p[:, 1]), dtype=float)


class Point(Obstacle):
    """A pin (``radius`` 0) or a round post of ``radius`` R at ``center`` (mm): g = |r − c| − R."""

    def __init__(self, center, radius: float = 0.0):
        self.center = _vector(center, "Point center")
        self.radius = _radius(radius, "Point radius", positive=False)
        self.smooth = self.radius > 0

    def gap(self, x, y):
        return ((x - self.center[0]) ** 2 + (y - self.center[1]) ** 2) ** 0.5 - self.radius

    def normal(self, points) -> np.ndarray:
        d = np.atleast_2d(np.asarray(points, dtype=float))[:, :2] - self.center
        return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)

    def __repr__(self) -> str:
        return f"Point(center={self.center.tolist()}, radius={self.radius:g})"


class Wall(Obstacle):
    """The half-plane boundary through ``point`` (mm); the member keeps to ``normal``'s side: g = n̂·(r − p)."""

    def __init__(self, point, normal):
        self.point = _vector(point, "Wall point")
        n = _vector(normal, "Wall normal")
        size = float(np.linalg.norm(n))
        if not size > 1e-12:
            raise ValueError(f"Wall normal must be a nonzero direction, got {normal!r}")
        self.unit_normal = n / size

    def gap(self, x, y):
        n, p = self.unit_normal, self.point
        return n[0] * (x - p[0]) + n[1] * (y - p[1])

    def normal(self, points) -> np.ndarray:
        return np.tile(self.unit_normal, (np.atleast_2d(points).shape[0], 1))

    def __repr__(self) -> str:
        return f"Wall(point={self.point.tolist()}, normal={self.unit_normal.tolist()})"


class Circle(Obstacle):
    """A circle of ``radius`` R at ``center`` (mm): a lumen kept inside (g = R − |r − c|) or, with
    ``inside=False``, a disc kept outside (g = |r − c| − R)."""

    def __init__(self, center, radius: float, inside: bool = True):
        self.center = _vector(center, "Circle center")
        self.radius = _radius(radius, "Circle radius", positive=True)
        if not isinstance(inside, (bool, np.bool_)):
            raise ValueError(f"Circle inside must be True or False, got {inside!r}")
        self.inside = bool(inside)

    def gap(self, x, y):
        d = ((x - self.center[0]) ** 2 + (y - self.center[1]) ** 2) ** 0.5
        return self.radius - d if self.inside else d - self.radius

    def normal(self, points) -> np.ndarray:
        d = np.atleast_2d(np.asarray(points, dtype=float))[:, :2] - self.center
        u = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
        return -u if self.inside else u

    def __repr__(self) -> str:
        return f"Circle(center={self.center.tolist()}, radius={self.radius:g}, inside={self.inside})"


def check_obstacles(obstacles) -> list:
    """``obstacles`` as a list of :class:`Obstacle` (one, or a sequence of them), else one clear ValueError."""
    if isinstance(obstacles, Obstacle):
        return [obstacles]
    if obstacles is None or isinstance(obstacles, (str, bytes)):
        raise ValueError(f"obstacles must be a sequence of prbcas.obstacles Point/Wall/Circle, got {obstacles!r}")
    try:
        items = list(obstacles)
    except TypeError:
        raise ValueError(f"obstacles must be a sequence of prbcas.obstacles Point/Wall/Circle, "
                         f"got {type(obstacles).__name__}") from None
    for o in items:
        if not isinstance(o, Obstacle):
            raise ValueError(f"obstacles must be prbcas.obstacles Point/Wall/Circle, got {type(o).__name__} {o!r}")
    return items
