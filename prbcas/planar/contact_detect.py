"""Which contacts are active: the collocation energy minimised with the obstacles as inequality constraints.

For a collocation of :mod:`prbcas.planar.collocation` (or its loaded form) and a load p, IPOPT solves

    min_z Π_h(z; p)   subject to   g_o(r(s_i; z)) ≥ 0   for every obstacle o and check arc s_i,

r(s; z) the centreline of :meth:`~prbcas.planar.collocation_shape.ShapeEvaluation.shape` (the same
Gauss sums, written as CasADi expressions by :func:`position_operators`). Its multipliers λ_{o,i} ≥ 0
are discrete contact forces (N) along the outward normals ∇g_o: the constrained minimiser is the
equilibrium with frictionless unilateral contact at the check arcs (line contact included: a run
of adjacent active arcs). :func:`detect` groups the active arcs into runs; a short run is one point
contact (its force-weighted arc and total force are the guess that :mod:`prbcas.planar.contact`
refines exactly), a long run a line contact. A zero-radius pin is seen here as a disc of the check
spacing's radius (a point sampling cannot see a curve cross a point).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["ContactGuess", "position_operators", "detect", "check_arcs"]

#: A run of more active check arcs than this is a line contact.
LINE_RUN = 4


@dataclass
class ContactGuess:
    """One active run of the constrained minimisation: its obstacle, arcs (mm) and forces (N)."""

    obstacle: int
    arcs: np.ndarray
    forces: np.ndarray
    tip: bool

    @property
    def line(self) -> bool:
        """The run's core (its arcs with at least 1e-3 of its largest force) spans more than :data:`LINE_RUN`
        check arcs: the member lies along the obstacle (a point contact's multipliers spread over one
        or two arcs each side of the contact, with a tail of tiny ones)."""
        core = np.flatnonzero(self.forces >= 1e-3 * self.forces.max())
        return core[-1] - core[0] + 1 > LINE_RUN

    @property
    def s(self) -> float:
        """The force-weighted mean arc (mm)."""
        return float(np.average(self.arcs, weights=np.maximum(self.forces, 1e-300)))

    @property
    def force(self) -> float:
        """The run's total force (N)."""
        return float(self.forces.sum())


def check_arcs(col, per_node: int = 3) -> np.ndarray:
    """Check arcs in (0, S]: ``per_node`` per gap between the collocation's nodes (mm)."""
    nodes = np.asarray(col.node_s, dtype=float)
    t = np.arange(1, per_node + 1) / per_node
    return (nodes[:-1, None] + np.diff(nodes)[:, None] * t[None, :]).ravel()


def position_operators(col, s: np.ndarray):
    """Sparse maps (A, C, L, W) with θ_q = A θ, θ_p = L θ (θ = [0, z]) and x(s) = C cos θ_q + W cos θ_p,
    y(s) = C sin θ_q + W sin θ_p: the shape's Gauss sums of whole and partial intervals as matrices."""
    k, _, Lp, w_part = col._shape_operators(np.asarray(s, dtype=float))
    P, d = w_part.shape
    n_full = col.n_unknowns + 1
    L = np.zeros((P * d, n_full))
    nodes = col._node_index[k]  # P×(d+1)
    for j in range(d):
        rows = np.arange(P) * d + j
        for a in range(d + 1):
            L[rows, nodes[:, a]] = Lp[:, j, a]
    W = np.zeros((P, P * d))
    W[np.repeat(np.arange(P), d), np.arange(P * d)] = w_part.ravel()
    interval_of_q = np.repeat(np.arange(col.n_intervals), d)
    C = (interval_of_q[None, :] < k[:, None]) * np.asarray(col.quad_w)[None, :]
    return col.theta_operator, ca.sparsify(ca.DM(C)), ca.sparsify(ca.DM(L)), ca.sparsify(ca.DM(W))


def _centreline(col, s, z):
    A, C, L, W = position_operators(col, s)
    th = ca.vertcat(0, z)
    tq, tp = ca.mtimes(A, th), ca.mtimes(L, th)
    return ca.mtimes(C, ca.cos(tq)) + ca.mtimes(W, ca.cos(tp)), ca.mtimes(C, ca.sin(tq)) + ca.mtimes(W, ca.sin(tp))


def _detection_gap(o, spacing: float):
    """The gap IPOPT sees: a zero-radius pin as a disc of radius 2·spacing."""
    from ..obstacles import Point

    if isinstance(o, Point) and o.radius == 0.0:
        return lambda x, y: ((x - o.center[0]) ** 2 + (y - o.center[1]) ** 2) ** 0.5 - 2.0 * spacing
    return o.gap


def build_detector(col, obstacles, arcs):
    """The IPOPT solver of the module notes for ``col`` and ``obstacles`` at the check ``arcs`` (cached on the
    collocation per obstacle set)."""
    key = ("contact_detector", tuple(id(o) for o in obstacles), arcs.tobytes())
    cache = col.__dict__.setdefault("_contact_cache", {})
    if key in cache:
        return cache[key]
    z = ca.SX.sym("z", col.n_unknowns)
    p = ca.SX.sym("p", col.n_params)
    x, y = _centreline(col, arcs, z)
    spacing = float(np.max(np.diff(np.concatenate([[0.0], arcs]))))
    g = ca.vertcat(*[_detection_gap(o, spacing)(x, y) for o in obstacles])
    scale = float(col.EI_scale / col.beam.length)
    nlp = {"x": z, "p": p, "f": col.energy(z, p) / scale, "g": g}
    opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-12,
            "ipopt.max_iter": 1000, "ipopt.mu_strategy": "adaptive", "ipopt.bound_relax_factor": 0.0}
    solver = ca.nlpsol("contact_detect", "ipopt", nlp, opts)
    cache[key] = (solver, scale)
    return cache[key]


def detect(col, p, obstacles, z0, arcs=None):
    """Solve the constrained minimisation from ``z0``: (z, guesses, ok, message).

    ``guesses`` are the active runs (:class:`ContactGuess`), per obstacle in arc order; a force is
    active above 1e-9 of the largest one and of the load's residual scale / S (N).
    """
    arcs = check_arcs(col) if arcs is None else arcs
    solver, scale = build_detector(col, obstacles, arcs)
    P = arcs.size
    res = solver(x0=z0, p=p, lbg=0.0, ubg=np.inf)
    stats = solver.stats()
    ok = bool(stats["success"])
    lam = -np.asarray(res["lam_g"]).ravel() * scale  # N: CasADi's multipliers of g ≥ 0 are ≤ 0
    S = col.beam.length
    force_scale = col.parameter_scale(np.asarray(p, dtype=float)) / S
    tol = max(1e-9 * force_scale, 1e-9 * float(np.max(np.abs(lam), initial=0.0)))
    guesses = []
    for o in range(len(obstacles)):
        li = lam[o * P:(o + 1) * P]
        active = np.flatnonzero(li > tol)
        if active.size == 0:
            continue
        runs = np.split(active, np.flatnonzero(np.diff(active) > 2) + 1)  # a gap of one arc keeps the run
        for run in runs:
            idx = np.arange(run[0], run[-1] + 1)
            guesses.append(ContactGuess(o, arcs[idx], np.maximum(li[idx], 0.0), bool(idx[-1] == P - 1)))
    return np.asarray(res["x"]).ravel(), guesses, ok, str(stats["return_status"])
