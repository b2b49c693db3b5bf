"""Loads along a member besides the tip wrench: point wrenches at arc positions and a distributed force.

Shared by both member kinds. All loads are dead loads in the global (base) frame:

* planar: a point wrench is (fx, fy, m) (N, N, N·mm) at arc s, the distributed force (qx, qy) in N/mm;
* spatial: (fx, fy, fz, mx, my, mz) and (qx, qy, qz).

Statics (Eq. 1-3 with the loads along the member): the internal force is

    n(s) = F + Σ_{s_j > s} f_j + ∫_s^S q(σ) dσ,

with F the tip force, and a point moment m_j makes the internal moment jump by m_j at s_j. In the energy of
:mod:`prbcas.planar.collocation` the work of the forces is ∫₀^S n_ext(σ)·t(σ) dσ (t the tangent, n_ext the
part of n(σ) above), and that of the moments Σ m_j θ(s_j): both are linear in the load values.

A :class:`LoadLayout` is where the loads act (the point arcs and the shapes of the distributed force) and is
shared by all loads of a set; the values of one load are a parameter vector ``p`` = [tip wrench, the point
wrenches in arc order, the distributed coefficients], and ``n(s) = A(s) p`` (:meth:`LoadLayout.force_operator`).
A distributed component given as a number q has shape 1 and coefficient q; one given as a profile of s
(number, callable or expression, as EI and κ0) has that shape and coefficient 1.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import legendre as npleg

from .checks import real_array
from .profiles.profile import as_profile, check_profile, evaluate_profile

__all__ = ["fitted_scale", "LoadKind", "PLANAR", "SPATIAL", "LoadLayout", "STANDARD_GRAVITY",
           "one_load", "parse_distributed", "parse_point_loads", "weight_per_length"]

#: Standard gravity (m/s²).
STANDARD_GRAVITY = 9.80665


@dataclass(frozen=True)
class LoadKind:
    """The component names of a member kind's point wrench and distributed force, with their units."""

    wrench: tuple
    distributed: tuple
    units: str

    @property
    def size(self) -> int:
        """Components of a point wrench."""
        return len(self.wrench)

    @property
    def forces(self) -> int:
        """Force components of a point wrench (and components of the distributed force)."""
        return len(self.distributed)


PLANAR = LoadKind(("fx", "fy", "m"), ("qx", "qy"), "(N, N, N·mm)")
SPATIAL = LoadKind(("fx", "fy", "fz", "mx", "my", "mz"), ("qx", "qy", "qz"), "(N, N, N, N·mm, N·mm, N·mm)")


def weight_per_length(linear_density: float, direction, g: float = STANDARD_GRAVITY) -> np.ndarray:
    """The distributed force of the member's own weight (N/mm), from its mass per length (kg/m).

    ``direction`` is the direction of gravity in the base frame (2 or 3 components, normalised here);
    q = ρA·g·d̂ / 1000 (kg/m · m/s² = N/m = 1e-3 N/mm).
    """
    rho_a = real_array(linear_density, "linear density must be a positive number (kg/m)")
    if rho_a.ndim or not np.isfinite(rho_a) or rho_a <= 0:
        raise ValueError(f"linear density must be a positive finite number (kg/m), got {linear_density!r}")
    d = real_array(direction, "gravity direction must be 2 or 3 numbers")
    if d.ndim != 1 or d.size not in (2, 3) or not np.isfinite(d).all() or not np.linalg.norm(d) > 0:
        raise ValueError(f"gravity direction must be 2 or 3 finite numbers, not all zero, got {direction!r}")
    gv = real_array(g, "g must be a positive number (m/s²)")
    if gv.ndim or not np.isfinite(gv) or gv <= 0:
        raise ValueError(f"g must be a positive finite number (m/s²), got {g!r}")
    return float(rho_a) * float(gv) * 1e-3 * d / np.linalg.norm(d)


class LoadLayout:
    """Where the loads along a member act: the point-load arcs and the distributed force's shapes.

    Parameters
    ----------
    length : float
        Arc length S of the member (mm).
    kind : LoadKind
        :data:`PLANAR` or :data:`SPATIAL`.
    arcs : sequence of float
        Arc positions of the point wrenches, in (0, S] (mm); sorted and de-duplicated here.
    distributed : sequence or None
        One shape per force component (a number, a callable of s or an expression in s), or None for
        no distributed force. Shapes are checked finite on [0, S].

    Attributes
    ----------
    arcs : numpy.ndarray
        The sorted distinct point-load arcs (P,).
    n_params : int
        Length of a load's parameter vector: ``kind.size·(1 + P)`` (+ ``kind.forces`` with a distributed force).
    """

    def __init__(self, length: float, kind: LoadKind, arcs=(), distributed=None):
        self.length, self.kind = float(length), kind
        arcs = real_array(list(arcs), "point-load arcs must be numbers (mm)").ravel()
        bad = ~np.isfinite(arcs) | (arcs <= 0.0) | (arcs > self.length)
        if bad.any():
            where = f"(0, S] = (0, {self.length:g}] mm" if np.isfinite(self.length) else "(0, S] (mm)"
            raise ValueError(f"a point load's arc position must be in {where}, got {float(arcs[bad][0])!r}")
        self.arcs = np.unique(arcs)
        self.shapes = None
        if distributed is not None:
            if len(distributed) != kind.forces:
                raise ValueError(f"distributed must be {kind.forces} components {kind.distributed} (N/mm), "
                                 f"got {len(distributed)}")
            shapes = []
            for name, value in zip(kind.distributed, distributed):
                fn, _ = as_profile(value, name)
                check_profile(fn, name, self.length, positive=False)
                shapes.append(fn)
            self.shapes = tuple(shapes)
        c = kind.size
        self.n_params = c * (1 + self.arcs.size) + (kind.forces if self.shapes else 0)

    # -- structure ----------------------------------------------------------------------------------
    @property
    def is_tip_only(self) -> bool:
        """No load along the member: the parameter vector is the tip wrench alone."""
        return self.arcs.size == 0 and self.shapes is None

    @property
    def breakpoints(self) -> np.ndarray:
        """Arcs strictly inside (0, S) where the internal force or moment jumps: mesh knots belong here."""
        return self.arcs[self.arcs < self.length]

    def key(self) -> tuple:
        """A hashable identity of the layout (for caches of engines built per layout)."""
        shapes = None if self.shapes is None else tuple(s if isinstance(s, float) else id(s) for s in self.shapes)
        return (self.length, self.kind.wrench, tuple(self.arcs.tolist()), shapes)

    # -- parameter vectors --------------------------------------------------------------------------
    def pack(self, tip, points=None, coefficients=None) -> np.ndarray:
        """The parameter vector of one load: tip wrench (c,), point wrenches (P, c), distributed coefficients."""
        c, P, nf = self.kind.size, self.arcs.size, self.kind.forces
        parts = [np.asarray(tip, float).reshape(c)]
        parts.append(np.zeros((P, c)).ravel() if points is None else np.asarray(points, float).reshape(P * c))
        if self.shapes is not None:
            parts.append(np.ones(nf) if coefficients is None else np.asarray(coefficients, float).reshape(nf))
        return np.concatenate(parts)

    def unpack(self, p) -> tuple:
        """(tip (c,), points (P, c), coefficients (nf,) or None) of a parameter vector."""
        p = np.asarray(p, float)
        c, P = self.kind.size, self.arcs.size
        tip, points = p[:c], p[c:c * (1 + P)].reshape(P, c)
        return tip, points, (p[c * (1 + P):] if self.shapes is not None else None)

    # -- operators ----------------------------------------------------------------------------------
    def distributed_at(self, s) -> np.ndarray:
        """Shapes of the distributed force at arcs ``s``: (len(s), nf) (zeros without one)."""
        s = np.atleast_1d(np.asarray(s, float))
        if self.shapes is None:
            return np.zeros((s.size, self.kind.forces))
        return np.column_stack([evaluate_profile(fn, s) for fn in self.shapes])

    def shape_integral(self, s, nodes: int = 12) -> np.ndarray:
        """∫_s^S of each distributed shape, (len(s), nf): exact for constants, Gauss-Legendre otherwise."""
        s = np.atleast_1d(np.asarray(s, float))
        nf = self.kind.forces
        if self.shapes is None:
            return np.zeros((s.size, nf))
        out = np.empty((s.size, nf))
        gx, gw = npleg.leggauss(nodes)
        for k, fn in enumerate(self.shapes):
            if isinstance(fn, float):
                out[:, k] = fn * (self.length - s)
                continue
            # composite rule on 64 equal panels of [s, S] for each s: smooth profiles to ~1e-15
            panels = 64
            a = s[:, None] + (self.length - s)[:, None] * np.arange(panels)[None, :] / panels
            h = (self.length - s) / panels
            pts = a[:, :, None] + h[:, None, None] * (gx + 1.0)[None, None, :] / 2.0
            vals = evaluate_profile(fn, pts.ravel()).reshape(pts.shape)
            out[:, k] = (vals * gw[None, None, :]).sum(axis=(1, 2)) * h / 2.0
        return out

    def select(self, P, tip: bool = True, points: bool = True, distributed: bool = True) -> np.ndarray:
        """A copy of the parameter rows P (N, n_params) with the parts not selected (the tip wrench, the point
        wrenches, the distributed coefficients) set to zero."""
        c, n_pts = self.kind.size, self.arcs.size
        P = np.array(P, dtype=float)
        P[:, :c] *= tip
        P[:, c:c * (1 + n_pts)] *= points
        P[:, c * (1 + n_pts):] *= distributed
        return P

    def distributed_total(self, P) -> np.ndarray:
        """‖∫₀^S q ds‖ (N) of each parameter row of P: the resultant of the distributed force alone."""
        return np.linalg.norm(self.select(P, False, False, True) @ self.force_operator([0.0])[0].T, axis=1)

    def force_operator(self, s) -> np.ndarray:
        """A (len(s), nf, n_params) with the load part of the internal force n(s) = A(s) p.

        n(s) = F + Σ_{s_j > s} f_j + Σ_k p_k ∫_s^S shape_k: at a point load's own arc, the load is not
        included (it acts at the end of the segment before it).
        """
        s = np.atleast_1d(np.asarray(s, float))
        c, nf, P = self.kind.size, self.kind.forces, self.arcs.size
        A = np.zeros((s.size, nf, self.n_params))
        eye = np.eye(nf)
        A[:, :, :nf] = eye
        for j, sj in enumerate(self.arcs):
            beyond = (sj > s)[:, None, None]
            A[:, :, c * (1 + j):c * (1 + j) + nf] = beyond * eye
        if self.shapes is not None:
            integ = self.shape_integral(s)
            for k in range(nf):
                A[:, k, c * (1 + P) + k] = integ[:, k]
        return A

    def moment_parameters(self) -> list:
        """[(arc, slice of p holding that point's moment components)], the tip (arc S) first."""
        c, nf = self.kind.size, self.kind.forces
        out = [(self.length, slice(nf, c))]
        out += [(float(sj), slice(c * (1 + j) + nf, c * (2 + j))) for j, sj in enumerate(self.arcs)]
        return out

    def total_force(self, p) -> np.ndarray:
        """n(0): the base reaction force of load ``p`` (nf,)."""
        return self.force_operator([0.0])[0] @ np.asarray(p, float)


def parse_point_loads(point_loads, kind: LoadKind, length: float, count: int | None = None):
    """(arcs (P,), values) from the user's forms; ``values`` (P, c) for one load, (N, P, c) for a set.

    One load (``count`` None): a sequence of ``(s, *wrench)`` tuples. A set of ``count`` loads: a mapping
    arc → (N, c) array (or a (c,) wrench for all loads). Repeated arcs are summed. ValueError on anything
    else, naming what is allowed.
    """
    c, names = kind.size, ", ".join(kind.wrench)
    if point_loads is None:
        return np.zeros(0), (np.zeros((0, c)) if count is None else np.zeros((count, 0, c)))
    if count is None:
        if isinstance(point_loads, Mapping):
            items = [(s, *np.ravel(real_array(v, f"point load at s = {s!r} must be {c} numbers ({names})")))
                     for s, v in point_loads.items()]
        else:
            items = list(point_loads)
        rows = [real_array(r, f"a point load must be (s, {names}): {c + 1} numbers, s in mm, wrench {kind.units}")
                for r in items]
        if any(r.shape != (c + 1,) for r in rows):
            raise ValueError(f"a point load must be (s, {names}): {c + 1} numbers, got {items!r}")
        table = np.array(rows).reshape(-1, c + 1)
        if not np.isfinite(table).all():
            raise ValueError(f"point loads must be finite, got {items!r}")
        arcs = LoadLayout(length, kind, table[:, 0]).arcs
        values = np.zeros((arcs.size, c))
        np.add.at(values, np.searchsorted(arcs, table[:, 0]), table[:, 1:])
        return arcs, values
    if not isinstance(point_loads, Mapping):
        raise ValueError(f"point_loads of a load set must be a mapping from arc position (mm) to an (N, {c}) "
                         f"array of wrenches ({names}), got {type(point_loads).__name__}")
    given = [(real_array(s, "a point load's arc position must be a number (mm)"), v) for s, v in point_loads.items()]
    arcs = LoadLayout(length, kind, [float(s) for s, _ in given]).arcs
    values = np.zeros((count, arcs.size, c))
    for s, v in given:
        arr = real_array(v, f"point loads at s = {float(s):g} mm must be numbers ({names})")
        if arr.shape == (c,):
            arr = np.broadcast_to(arr, (count, c))
        if arr.shape != (count, c):
            raise ValueError(f"point loads at s = {float(s):g} mm must be an ({count}, {c}) array (one wrench "
                             f"{names} per load) or one ({c},) wrench for all, got shape {arr.shape}")
        if not np.isfinite(arr).all():
            raise ValueError(f"point loads at s = {float(s):g} mm must be finite")
        values[:, int(np.searchsorted(arcs, float(s))), :] += arr
    return arcs, values


def parse_distributed(distributed, kind: LoadKind, count: int | None = None):
    """(shapes, coefficients) of the user's distributed force; (None, None) without one.

    One load: ``kind.forces`` components, each a number (N/mm) or a profile of s. A set of ``count`` loads:
    that, for all loads, or an (N, nf) array of numbers (a uniform force per load). A number q becomes
    shape 1 with coefficient q, a profile its own shape with coefficient 1.
    """
    nf, names = kind.forces, ", ".join(kind.distributed)
    if distributed is None:
        return None, None
    if isinstance(distributed, (str, bytes)) or not hasattr(distributed, "__len__"):
        raise ValueError(f"distributed must be {nf} components ({names}) in N/mm, numbers or profiles of s, "
                         f"got {distributed!r}")
    arr = np.asarray(distributed, dtype=object) if not isinstance(distributed, np.ndarray) else distributed
    if count is not None and arr.ndim == 2:
        values = real_array(distributed, f"distributed must be an ({count}, {nf}) array of numbers ({names}, N/mm)")
        if values.shape != (count, nf):
            raise ValueError(f"distributed must be an ({count}, {nf}) array ({names} per load, N/mm) or one "
                             f"{nf}-component force for all loads, got shape {values.shape}")
        if not np.isfinite(values).all():
            raise ValueError("distributed loads must be finite")
        return (1.0,) * nf, values
    if len(distributed) != nf:
        raise ValueError(f"distributed must be {nf} components ({names}) in N/mm, got {len(distributed)}")
    shapes, coeffs = [], []
    for name, value in zip(kind.distributed, distributed):
        if isinstance(value, (str, bytes)) or callable(value):
            shapes.append(value)
            coeffs.append(1.0)
            continue
        v = real_array(value, f"distributed {name} must be a number (N/mm) or a profile of s")
        if v.ndim or not np.isfinite(v):
            raise ValueError(f"distributed {name} must be a finite number (N/mm) or a profile of s, got {value!r}")
        shapes.append(1.0)
        coeffs.append(float(v))
    coeffs = np.array(coeffs)
    return tuple(shapes), (coeffs if count is None else np.broadcast_to(coeffs, (count, nf)).copy())


def fitted_scale(torques, rest) -> np.ndarray:
    """Per row, the scale λ minimising ‖λ·torques − rest‖ (1 where ``torques`` vanish): how strongly a known load
    pattern is read from joint torques, as the metrics' e_q reads the distributed force."""
    den = (torques * torques).sum(axis=1)
    return np.where(den > 0, (torques * rest).sum(axis=1) / np.where(den > 0, den, 1.0), 1.0)


def one_load(length: float, kind: LoadKind, tip, point_loads=None, distributed=None):
    """(layout, p) for one load: the tip wrench plus ``point_loads`` [(s, *wrench)] and ``distributed``."""
    arcs, values = parse_point_loads(point_loads, kind, length)
    shapes, coeffs = parse_distributed(distributed, kind)
    layout = LoadLayout(length, kind, arcs, shapes)
    return layout, layout.pack(tip, values, coeffs)
