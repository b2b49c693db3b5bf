"""The spatial rod against rigid obstacles: contact arcs and forces found with the shape.

A frictionless unilateral contact at arc s_c is a dead point force f = λ n̂ (λ ≥ 0, n̂ the obstacle's
outward normal ∇g at the contact point) on the rod, a point load of
:mod:`prbcas.spatial.collocation_loads` with a mesh knot at s_c; its conditions (r(s_c) on the obstacle, f
along its normal, and in the span the tangency t(s_c)·n̂ = 0, at the tip s_c = S) are solved exactly by
:mod:`prbcas.spatial.contact_refine` around the rod's own loaded solve.

:func:`solve_rod_contact` finds which contacts are active by an active-set iteration on the rod's own
solves: it solves without the obstacles; each run of sampled arcs where the rod penetrates an obstacle
(g < −tol on a sampling of 20 arcs per collocation node) not yet held by a contact of that obstacle
(one within the run or two samples of it) becomes a contact at the run's deepest arc (at the tip if
that is the last sample), its force starting at zero along the normal there; all the contacts are then
refined together. A contact that pulls (λ < 0) is
released and the rest refined again; a penetration that remains adds a contact. A successful previous
solution (``guess``) gives the first active set. Complementarity is checked at the end: every λ ≥ 0 and no
penetration beyond ``tol`` (1e-9 mm) on the sampling. A failure is reported with its status and a message.

Limits: a zero-radius :class:`~prbcas.obstacles.Point` is refused (a space curve passes a point in space
generically, so it cannot hold the rod); line contact (the rod lying along an obstacle) is not refined: the
active-set iteration then adds contacts up to its limit and reports the failure.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from ..core.contact_batch import ObstacleContact, complementarity_verdict
from ..core.status import Status
from ..obstacles import Cylinder, Point, check_obstacles
from .collocation import discretise_rod
from .contact_refine import ContactProblem, plan_for
from .solution import RodSolution
from .solvers import solvers_for, unloaded_outcome

__all__ = ["RodContact", "RodContactSolution", "solve_rod_contact", "check_clear", "penetration"]

#: Penetration allowed by the complementarity check (mm).
PENETRATION_TOL = 1e-9
#: A free solve that penetrates deeper than this (times S) is not the start: the load is applied in steps.
DEEP = 0.02
#: Rounds of the active-set iteration (each refines all its contacts).
MAX_ROUNDS = 6


@dataclass
class RodContact(ObstacleContact):
    """One contact: the obstacle (index and object), arc ``s`` (mm), ``force`` on the rod (N, base frame),
    ``point`` on the centreline (mm); ``kind`` "point" or "tip"."""


@dataclass
class RodContactSolution(RodSolution):
    """A :class:`RodSolution` against obstacles: ``contacts`` (:class:`RodContact`), ``obstacles``,
    ``penetration`` (the largest on the sampling, mm). Its ``point_loads`` include the contact forces (the
    solve behind it); ``applied_point_loads`` are the user's. ``stable`` is None: the constrained
    equilibrium's stability is not tested for the rod (docs/contact.md, Spatial rod), so ``success`` says
    that the equilibrium and complementarity hold, not that the rod is stable (the planar
    :class:`prbcas.planar.contact.ContactSolution` carries the test's verdict)."""

    contacts: list = field(default_factory=list)
    obstacles: list = field(default_factory=list, repr=False)
    penetration: float = 0.0
    applied_point_loads: list = field(default_factory=list, repr=False)
    stable: bool | None = None


def _samples(sol, n: int | None = None) -> np.ndarray:
    col = sol.collocation
    n = n or 20 * (col.node_arclengths().size)
    extra = [c.s for c in getattr(sol, "contacts", [])]
    return np.unique(np.concatenate([np.linspace(0.0, sol.rod.length, n), extra]))


def penetration(sol, obstacles) -> float:
    """The largest penetration max(0, −g) (mm) of the centreline on the sampling of the module notes."""
    pts = sol.shape(_samples(sol))
    return max([0.0] + [float(np.max(-o.gaps(pts))) for o in obstacles])


def check_clear(rod, obstacles, mesh=None, options=None) -> None:
    """Refuse a zero-radius Point, and obstacles that the unloaded rod already penetrates (one line each)."""
    for i, o in enumerate(obstacles):
        if isinstance(o, Point) and o.radius == 0.0:
            raise ValueError(f"obstacles: obstacle {i} ({o!r}) is a point in space, which a rod passes by (a space "
                             "curve meets a point only by accident): give the Point a radius (a sphere)")
    col = discretise_rod(rod, mesh)
    z = unloaded_outcome(solvers_for(col, options)).z
    s = np.linspace(0.0, rod.length, 20 * col.node_arclengths().size)
    pts = col.evaluate(z, s)[0, :, 4:7]
    for i, o in enumerate(obstacles):
        g = o.gaps(pts)
        if g.min() < -PENETRATION_TOL:
            k = int(np.argmin(g))
            raise ValueError(f"obstacle {i} ({o!r}) is penetrated by the unloaded rod (gap {g[k]:.3g} mm at "
                             f"s = {s[k]:.4g} mm): place it outside the unloaded shape")


def _runs(sol, obstacles, tol):
    """[(obstacle, arc of the deepest sample, tip?, first arc, last arc)] of the runs of penetrating samples."""
    s = _samples(sol)
    pts = sol.shape(s)
    out = []
    for o, ob in enumerate(obstacles):
        bad = np.flatnonzero(ob.gaps(pts) < -tol)
        if bad.size == 0:
            continue
        g = ob.gaps(pts)
        for run in np.split(bad, np.flatnonzero(np.diff(bad) > 1) + 1):
            k = run[np.argmin(g[run])]
            out.append((o, float(s[k]), bool(k == s.size - 1), float(s[run[0]]), float(s[run[-1]])))
    return out


def _force_scale(rod, wrench, point_loads, distributed) -> float:
    """A force scale (N) of the load: |F| + Σ|f_j| + |M|/S, or EI/S² for a load without force."""
    S = rod.length
    f = np.linalg.norm(wrench[:3]) + np.linalg.norm(wrench[3:]) / S
    f += sum(np.linalg.norm(np.asarray(row[1:4], float)) for row in (point_loads or []))
    if distributed is not None and all(isinstance(q, (int, float)) for q in distributed):
        f += np.linalg.norm(np.asarray(distributed, float)) * S
    return float(f) if f > 0 else float(rod.stiffness([0.0])[0].min()) / S ** 2


def solve_rod_contact(rod, wrench, obstacles, mesh=None, options=None, point_loads=None, distributed=None,
                      tol: float = PENETRATION_TOL, guess=None, base: RodSolution | None = None):
    """Solve the rod under ``wrench`` (and loads along it) against ``obstacles``: see the module notes.

    ``base`` is the rod's solve without the obstacles (:func:`prbcas.spatial.solve.solve_rod`);
    ``guess`` a previous :class:`RodContactSolution` of the same rod (its contacts are the first active set).
    Without a guess, if the free solve penetrates deeper than :data:`DEEP`·S or the active-set iteration from
    it fails (a deep penetration can lead it to another equilibrium or none), the load is applied in steps
    (:func:`_continued`), each from the last.

    Returns
    -------
    RodContactSolution
        ``success`` False (with the status and a message) when the contact conditions are not met, a
        contact pulls or the rod penetrates an obstacle by more than ``tol`` mm.
    """
    obstacles = check_obstacles(obstacles, dim=3)
    check_clear(rod, obstacles, mesh, options)
    deep = base.success and guess is None and penetration(base, obstacles) > DEEP * rod.length
    out = None if deep else _active_set(rod, wrench, obstacles, mesh, options, point_loads, distributed, tol, guess,
                                        base)
    if out is not None and (guess is not None or not base.success):
        return out
    if out is not None and out.success and not _crossed(_unloaded_points(rod, mesh, options), out, obstacles):
        return out
    return _continued(rod, wrench, obstacles, mesh, options, point_loads, distributed, tol, base, out)


def _unloaded_points(rod, mesh, options) -> np.ndarray:
    col = discretise_rod(rod, mesh)
    return col.evaluate(unloaded_outcome(solvers_for(col, options)).z, np.linspace(0.0, rod.length, 201))[0, :, 4:7]


def _crossed(before, after, obstacles) -> bool:
    """Whether the rod went through a sphere or a bar between the sampled points ``before`` and the solution
    ``after``: a point moving straight between them passes within half the radius of its centre or axis (a
    contact solve may land on the far side of a round obstacle, an equilibrium no load path reaches)."""
    pts = after.shape(np.linspace(0.0, after.rod.length, 201))
    for o in obstacles:
        if not (isinstance(o, Point) or (isinstance(o, Cylinder) and not o.inside)):
            continue
        for t in np.linspace(0.0, 1.0, 21)[1:-1]:
            if o.gaps((1.0 - t) * before + t * pts).min() < -0.5 * o.radius:
                return True
    return False


def _scaled(t, wrench, point_loads, distributed):
    """The load times t: the wrench, the point loads' wrenches and the distributed force's numbers and callables
    (a profile given as an expression string is kept whole)."""
    pl = None if point_loads is None else [(row[0], *(t * np.asarray(row[1:], float))) for row in point_loads]
    if distributed is None:
        return t * np.asarray(wrench, float), pl, None
    dist = tuple(q if isinstance(q, (str, bytes)) else ((lambda s, f=q: t * np.asarray(f(s), float))
                                                         if callable(q) else t * float(q)) for q in distributed)
    return t * np.asarray(wrench, float), pl, dist


def _continued(rod, wrench, obstacles, mesh, options, point_loads, distributed, tol, base, failed):
    """Load continuation t = 1/4, 1/2, … 1 (a failed step halved, down to 1/64), each step's contact solve
    from the previous step's solution; the last step is the load itself (``base`` its free solve)."""
    from .solve import solve_rod

    t, dt, prev = 0.0, 0.25, None
    while t < 1.0 and dt >= 1.0 / 64:
        t1 = min(1.0, t + dt)
        w1, pl1, d1 = _scaled(t1, wrench, point_loads, distributed)
        b1 = base if t1 == 1.0 else solve_rod(rod, w1, mesh, "newton", None, options, point_loads=pl1,
                                              distributed=d1)
        out = _active_set(rod, w1, obstacles, mesh, options, pl1, d1, tol, prev, b1) if b1.success else b1
        before = _unloaded_points(rod, mesh, options) if prev is None else prev.shape(np.linspace(0.0, rod.length, 201))
        if out.success and not _crossed(before, out, obstacles):
            t, prev, dt = t1, out, min(2.0 * dt, 0.5)
        else:
            dt *= 0.5
    if t == 1.0:
        return prev
    if failed is None:
        failed = _finish(base, [], obstacles, point_loads, False, Status.INFEASIBLE, "no contact solution found", tol)
    failed.message = f"{failed.message}; load continuation stalled at {t:.3g} of the load"
    return failed


def _active_set(rod, wrench, obstacles, mesh, options, point_loads, distributed, tol, guess, base):
    """The active-set iteration of the module notes from ``guess`` (a contact solution) or the free solve ``base``.

    Returns a :class:`RodContactSolution`.
    """
    w = np.asarray(wrench, dtype=float)
    if not base.success:
        return _finish(base, [], obstacles, point_loads, False, base.status,
                       f"the rod's solve without the obstacles failed ({base.message})", tol)
    f_ref = _force_scale(rod, w, point_loads, distributed)
    warm = isinstance(guess, RodContactSolution) and guess.success and guess.contacts
    start = guess if warm else base
    active = [(c.obstacle, c.s, c.kind == "tip", c.magnitude, c.force / max(c.magnitude, 1e-300))
              for c in getattr(start, "contacts", [])]
    prob = ContactProblem(rod, w, obstacles, mesh, options, point_loads, distributed, start)
    sol, ok, why, released = start, True, "", False
    for _ in range(MAX_ROUNDS):
        held = [(o, s) for o, s, *_ in active]
        margin = 2.0 * rod.length / _samples(sol).size  # two sample spacings
        for o, s_k, tip, a, b in [] if released else _runs(sol, obstacles, tol):
            if not any(oo == o and a - margin <= s <= b + margin for oo, s in held):
                n0 = obstacles[o].normal(sol.shape([s_k]))[0]
                active.append((o, rod.length if tip else s_k, tip, 0.0, n0))
        if not active:
            break
        plans = [plan_for(o, tip, n0, max(lam, f_ref)) for o, _s, tip, lam, n0 in active]
        u0 = np.concatenate([[lam / pl.f_ref, 0.0, 0.0] if tip else [s / rod.length, lam / pl.f_ref, 0.0, 0.0]
                             for (o, s, tip, lam, _n), pl in zip(active, plans)])
        prob.near = sol
        u, new, ok = prob.newton(u0, plans)
        active = [(o, s, pl.tip, lam, n) for (o, s, lam, n), pl in zip(prob.unpack(u, plans), plans)]
        if not ok:
            sol, why = new, f"the contact conditions were not met by Newton's method ({new.message})"
            break
        sol = new
        released = any(c[3] < 0.0 for c in active)
        if released:  # a contact that pulls is released, the rest refined before looking for new ones
            active = [c for c in active if c[3] >= 0.0]
            sol, released = (sol, True) if active else (base, False)
            continue
        if penetration(sol, obstacles) <= tol:
            break
    if not active:
        return _finish(base, [], obstacles, point_loads, True, base.status, base.message, tol)
    contacts = [RodContact(o, float(s), lam * n, sol.shape([s])[0], "tip" if s >= rod.length else "point",
                           obstacles[o]) for o, s, _tip, lam, n in active]
    if not ok:
        return _finish(sol, contacts, obstacles, point_loads, False, Status.RESIDUAL_TOO_LARGE, why, tol)
    return _finish(sol, contacts, obstacles, point_loads, True, sol.status, sol.message, tol)


def _finish(sol, contacts, obstacles, point_loads, ok, status, message, tol) -> RodContactSolution:
    kw = {f.name: getattr(sol, f.name) for f in fields(RodSolution) if f.init}
    out = RodContactSolution(**kw, contacts=sorted(contacts, key=lambda c: c.s), obstacles=list(obstacles),
                             applied_point_loads=list(point_loads or []))
    out.penetration = penetration(out, obstacles)
    pulls = [c for c in contacts if np.dot(c.force, c.body.normal([c.point])[0]) < -1e-12 * max(c.magnitude, 1.0)]
    return complementarity_verdict(out, sol, ok, status, message, tol, pulls, "the rod")
