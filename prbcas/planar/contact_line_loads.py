"""The loads of line contacts as a load layout: point forces at the interval ends, a distributed reaction on it.

A line contact on [s_a, s_b] (:mod:`prbcas.planar.contact_line`) acts on the member by the point forces
R_a ν(s_a), R_b ν(s_b) and the distributed reaction λ(s) ν(s) on [s_a, s_b] (N/mm), dead loads of the
loaded collocation (:mod:`prbcas.planar.collocation_loads`). The point forces are point loads (their
arcs are mesh knots, :meth:`prbcas.core.mesh.Mesh.knots`); the reaction is added to the user's
distributed force q as one profile per component, q(s) + Σ λ(s) ν(s) 1[s_a, s_b](s), which jumps at
every interval end. :class:`LineLayout` is the :class:`~prbcas.core.member_loads.LoadLayout` of such
loads: its ∫_s^S of the profile (the internal force n(s) of the collocation's work term) is summed
piece by piece between the jumps by a Gauss-Legendre rule, exact for the constant reaction of a
straight wall and about 1e-15 (relative) for the smooth one of a circle, where the plain layout's
composite rule over [s, S] would straddle the jump. Its :meth:`LineLayout.key` names the reaction by
value (the collocations are cached on the member by layout key).
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import legendre as npleg

from ..core.member_loads import PLANAR, LoadLayout, parse_distributed, parse_point_loads
from ..core.profiles.profile import as_profile, evaluate_profile

__all__ = ["Reaction", "LineLayout", "line_load", "gauss_integral"]

_GX, _GW = npleg.leggauss(24)


def gauss_integral(fn, a, b, panels: int = 4) -> np.ndarray:
    """∫_a^b fn (elementwise over the arrays a, b; fn maps arcs (M,) to (M, k)): (len(a), k), a Gauss-
    Legendre rule of 24 nodes on ``panels`` equal panels of each [a, b]."""
    a, b = np.atleast_1d(np.asarray(a, float)), np.atleast_1d(np.asarray(b, float))
    h = (b - a) / panels
    t = (np.arange(panels)[:, None] + (_GX[None, :] + 1.0) / 2.0).ravel()  # panel-local nodes in [0, panels]
    pts = a[:, None] + h[:, None] * t[None, :]
    vals = np.asarray(fn(pts.ravel()), float).reshape(a.size, t.size, -1)
    w = np.tile(_GW / 2.0, panels)
    return np.einsum("mtk,t->mk", vals, w) * h[:, None]


class Reaction:
    """The distributed reaction λ(s) ν(s) (N/mm) of one line contact on [``s_a``, ``s_b``].

    ``force(s)`` gives (len(s), 2), zero outside the interval; ``key`` (a tuple of numbers) names it by
    value.
    """

    def __init__(self, s_a: float, s_b: float, force, key: tuple):
        self.s_a, self.s_b, self._force, self.key = float(s_a), float(s_b), force, tuple(key)

    def force(self, s) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, float))
        out = np.zeros((s.size, 2))
        inside = (s >= self.s_a) & (s <= self.s_b)
        if inside.any():
            out[inside] = self._force(s[inside])
        return out

    def total(self) -> np.ndarray:
        """∫ λ ν over the interval (N)."""
        return gauss_integral(self._force, [self.s_a], [self.s_b], panels=8)[0]


class _Component:
    """One component of the combined profile q_k(s) + Σ reactions' k-th component."""

    def __init__(self, user, coeff, reactions, k):
        self.user = None if user is None else as_profile(user, PLANAR.distributed[k])[0]
        self.coeff, self.reactions, self.k = float(coeff), reactions, k

    def __call__(self, s):
        s = np.asarray(s, float)
        flat = s.ravel()
        out = self.coeff * evaluate_profile(self.user, flat) if self.user is not None else np.zeros(flat.size)
        for r in self.reactions:
            out = out + r.force(flat)[:, self.k]
        return out.reshape(s.shape)


class LineLayout(LoadLayout):
    """A planar :class:`LoadLayout` whose distributed profile jumps at the line contacts' interval ends
    (module notes): exact piecewise integrals, a key by value."""

    def __init__(self, length, arcs, user_shapes, user_coeffs, reactions, user_key):
        self.reactions = list(reactions)
        shapes = tuple(_Component(None if user_shapes is None else user_shapes[k],
                                  0.0 if user_coeffs is None else user_coeffs[k], self.reactions, k)
                       for k in range(2))
        super().__init__(length, PLANAR, arcs, shapes)
        self.breaks = np.unique([x for r in self.reactions for x in (r.s_a, r.s_b) if 0.0 < x < length])
        self._user_key, self._ends = user_key, None

    def key(self) -> tuple:
        return (self.length, "line-contact", tuple(self.arcs.tolist()), self._user_key,
                tuple(r.key for r in self.reactions))

    def _piece(self, a, b) -> np.ndarray:
        both = lambda x: np.column_stack([fn(x) for fn in self.shapes])  # noqa: E731
        return gauss_integral(both, a, b)

    def shape_integral(self, s, nodes: int = 12) -> np.ndarray:
        """∫_s^S of the two components, (len(s), 2), piece by piece between the jumps (module notes)."""
        s = np.atleast_1d(np.asarray(s, float))
        ends = np.concatenate([self.breaks, [self.length]])
        if self._ends is None:  # ∫ from each jump to S
            starts = ends[:-1]
            pieces = self._piece(starts, ends[1:]) if starts.size else np.zeros((0, 2))
            self._ends = np.vstack([np.cumsum(pieces[::-1], axis=0)[::-1], np.zeros((1, 2))])
        nxt = np.searchsorted(ends, s, side="right").clip(max=ends.size - 1)
        return self._piece(s, ends[nxt]) + self._ends[nxt]


def line_load(length: float, tip, point_loads, distributed, reactions):
    """(layout, p) of one load: the tip wrench, ``point_loads`` [(s, fx, fy, m)] (the user's and the
    contacts'), the user's ``distributed`` and the line contacts' :class:`Reaction` s."""
    arcs, values = parse_point_loads(point_loads, PLANAR, length)
    shapes, coeffs = parse_distributed(distributed, PLANAR)
    user_key = None if shapes is None else (tuple(s if isinstance(s, float) else id(s) for s in shapes),
                                            tuple(np.asarray(coeffs, float).tolist()))
    layout = LineLayout(length, arcs, shapes, coeffs, reactions, user_key)
    return layout, layout.pack(tip, values, np.ones(2))
