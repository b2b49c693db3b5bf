"""The planar continuum model against rigid obstacles: contact arcs and forces found with the shape.

A frictionless unilateral contact at arc s_c is a dead point force f = λ n̂(φ), n̂ = (cos φ, sin φ),
λ ≥ 0, on the member (:mod:`prbcas.planar.collocation_loads`, a mesh knot at s_c). Its unknowns and
conditions, with r, θ the centreline and its angle (:mod:`prbcas.obstacles` for g):

* a contact in the span of a round obstacle (Point of radius R > 0, Circle): (s_c, λ, φ) with
  r(s_c) − c − ρ n̂(φ) = 0 (ρ = R outside, −R for a lumen) and the tangency cos(φ − θ(s_c)) = 0;
* in the span of a zero-radius pin: r(s_c) = c and the force normal to the tangent, cos(φ − θ(s_c)) = 0;
* against a Wall (p, n): n·(r(s_c) − p) = 0, φ the wall normal's angle and, in the span, n·t(s_c) = 0;
* at the tip (s_c = S): (λ, φ), the two geometric conditions only (the force along ∇g).

:func:`solve_contact` first finds which contacts are active by the constrained energy minimisation
of :mod:`prbcas.planar.contact_detect` (IPOPT), then solves these conditions for the unknowns of
every point contact by ``scipy.optimize.root`` around the continuum solve
(:func:`prbcas.planar.solve.solve_beam` with the contact forces as point loads); a line contact (a
long run of active check arcs) keeps the minimisation's discrete forces at its check arcs. It then
checks complementarity: every λ ≥ 0 and no penetration beyond ``tol`` (1e-9 mm) on a fine sampling;
a contact that pulls is dropped and the solve repeated. A failure is reported with its status.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np
from scipy.optimize import root

from ..core.contact_batch import ObstacleContact, complementarity_verdict
from ..core.status import Status
from ..obstacles import Point, Wall, check_obstacles
from .collocation import discretise
from .contact_detect import ContactGuess, detect
from .contact_line import line_plans, line_pulls, line_states, line_summary
from .contact_newton import equilibrium_near
from .solution import BeamSolution
from .solve import solve_beam as _solve_beam

__all__ = ["Contact", "ContactSolution", "solve_contact", "check_clear", "complementarity"]

#: Penetration allowed by the complementarity check (mm).
PENETRATION_TOL = 1e-9


@dataclass
class Contact(ObstacleContact):
    """One contact: the obstacle (index and object), arc ``s`` (mm), ``force`` on the member (N, base
    frame), ``point`` on the centreline (mm); ``kind`` "point", "tip" or "line". A line contact
    (:mod:`prbcas.planar.contact_line`) has ``s`` = s_a and ``point`` = r(s_a), ``force`` its resultant,
    ``interval`` (s_a, s_b), ``end_forces`` (the point forces at s_a and s_b, N) and ``distribution``
    (λ(s), N/mm, a function of arcs); a line contact left unrefined is one Contact per check arc, its
    discrete force, without these."""

    interval: tuple | None = None
    end_forces: tuple | None = field(default=None, repr=False)
    distribution: object = field(default=None, repr=False)

    @property
    def resultant(self) -> np.ndarray:
        """The contact's total force on the member (N): ``force``."""
        return self.force

    @property
    def magnitude(self) -> float:
        """|force| = λ (N), by ``hypot`` of the two components (the planar results as they were, to the bit)."""
        return float(np.hypot(*self.force))


@dataclass
class ContactSolution(BeamSolution):
    """A :class:`BeamSolution` against obstacles: ``contacts`` (:class:`Contact`), ``obstacles``,
    ``penetration`` (the largest found on the check sampling, mm). Its ``point_loads`` include the
    contact forces (the solve behind it); ``applied_point_loads`` are the user's."""

    contacts: list = field(default_factory=list)
    obstacles: list = field(default_factory=list, repr=False)
    penetration: float = 0.0
    applied_point_loads: list = field(default_factory=list, repr=False)


def _signature(o):
    """(ρ, centre) of a round obstacle, or None for a Wall: r − c − ρ n̂ = 0 on its surface."""
    if isinstance(o, Wall):
        return None
    rho = o.radius if isinstance(o, Point) or not o.inside else -o.radius
    return rho, o.center


def _residual(o, r, phi):
    """The two geometric conditions of a contact on ``o`` at centreline point r with force angle φ."""
    sig = _signature(o)
    if sig is None:
        n = o.unit_normal
        return [float(n @ (r - o.point)), float(np.sin(phi - np.arctan2(n[1], n[0])))]
    rho, c = sig
    return list(r - c - rho * np.array([np.cos(phi), np.sin(phi)]))


class _Problem:
    """The unknowns u (scaled) of the point contacts and the solve behind a residual evaluation."""

    def __init__(self, beam, wrench, obstacles, fixed, mesh, options, point_loads, distributed, lines=()):
        self.beam, self.w, self.obst, self.mesh, self.options = beam, wrench, obstacles, mesh, options
        self.fixed, self.user, self.distributed = fixed, list(point_loads or []), distributed
        self.lines = list(lines)  # exact line contacts (LinePlan), their unknowns after the point contacts'
        self.S = beam.length
        self.last = self.near = None

    def loads(self, contacts):
        """The point loads of the user, the line contacts' discrete forces and the point contacts."""
        out = list(self.user)
        out += [(s, f[0], f[1], 0.0) for s, f in self.fixed]
        out += [(s, lam * np.cos(phi), lam * np.sin(phi), 0.0) for _, s, lam, phi in contacts]
        return out

    def solve(self, contacts, states=()):
        """The equilibrium under the loads of ``contacts`` (and line ``states``): the continuum's own solve
        without contact forces, else Newton from the last shape (:func:`.contact_newton.equilibrium_near`)."""
        loads = self.loads(contacts) + [p for st in states for p in st.point_loads]
        if len(loads) == len(self.user):
            sol = _solve_beam(self.beam, self.w, self.mesh, options=self.options, point_loads=loads or None,
                              distributed=self.distributed)
        else:
            sol = equilibrium_near(self.beam, self.w, self.mesh, loads, self.distributed, self.near, self.options,
                                   reactions=[st.reaction for st in states])
            if sol.success:
                self.near = sol
        self.last = sol
        return sol

    def unpack(self, u, plan):
        out, i = [], 0
        for o, tip, f_ref in plan:
            if tip:
                out.append((o, self.S, u[i] * f_ref, u[i + 1]))
                i += 2
            else:
                out.append((o, float(np.clip(u[i], 1e-6, 1.0)) * self.S, u[i + 1] * f_ref, u[i + 2]))
                i += 3
        return out

    def states(self, u, plan, contacts):
        """The line contacts' states at their part of u (after the point contacts' unknowns)."""
        n = sum(2 if tip else 3 for _, tip, _ in plan)
        return line_states(self.lines, u[n:], self.w, self.loads(contacts))

    def residual(self, u, plan):
        contacts = self.unpack(u, plan)
        states = self.states(u, plan, contacts)
        sol = self.solve(contacts, states)
        if not sol.success:
            return np.full(u.size, 1e3)
        res = [v for ln, st in zip(self.lines, states) for v in ln.residual(sol, st)]
        for (o, s, _lam, phi), (_, tip, _) in zip(contacts, plan):
            x, y, th = sol.shape([s])[0]
            res += [v / self.S if k < 2 else v for k, v in enumerate(_residual(self.obst[o], np.array([x, y]), phi))]
            if not tip:  # a span contact keeps its tangency even where its arc is clipped to S (a fixed size)
                res.append(float(np.cos(phi - th)))
        return np.array(res)


def complementarity(sol, obstacles, n: int | None = None) -> float:
    """The largest penetration max(0, −g) (mm) of the centreline on a fine sampling (``n`` arcs,
    default 20 per collocation node, and the contact arcs); zero-radius pins are not sampled (a
    sampled gap cannot be negative there)."""
    col = sol.collocation
    n = n or 20 * (col.n_unknowns + 1)
    s = np.unique(np.concatenate([np.linspace(0.0, sol.beam.length, n), [c.s for c in getattr(sol, "contacts", [])]]))
    pts = sol.shape(s)
    worst = 0.0
    for o in obstacles:
        if isinstance(o, Point) and o.radius == 0.0:
            continue
        worst = max(worst, float(np.max(-o.gaps(pts))))
    return max(worst, 0.0)


def check_clear(beam, obstacles, mesh=None) -> None:
    """Refuse obstacles that the unloaded member already penetrates (or, for a pin, lies within 1e-6·S of)."""
    col = discretise(beam, mesh)
    s = np.linspace(0.0, beam.length, 20 * (col.n_unknowns + 1))
    pts = col.shape(col.z_unloaded, s)[0][:, :2]
    for i, o in enumerate(obstacles):
        g = _polyline_distance(pts, o.center) if _is_pin(o) else o.gaps(pts)
        if g.min() < (1e-6 * beam.length if _is_pin(o) else -PENETRATION_TOL):
            k = int(np.argmin(g))
            raise ValueError(f"obstacle {i} ({o!r}) is penetrated by the unloaded member (gap {g[k]:.3g} mm "
                             f"at s = {s[k]:.4g} mm): place it outside the unloaded shape")


def _polyline_distance(pts, c) -> np.ndarray:
    """The distance of point c to each segment of the polyline ``pts`` (and a last entry for the end)."""
    a, b = pts[:-1], pts[1:]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", c - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0.0, 1.0)
    d = np.linalg.norm(a + t[:, None] * ab - c, axis=1)
    return np.append(d, np.linalg.norm(pts[-1] - c))


def solve_contact(beam, wrench, obstacles, mesh=None, options=None, point_loads=None, distributed=None,
                  tol: float = PENETRATION_TOL, guess: BeamSolution | None = None) -> ContactSolution:
    """Solve the elastica under ``wrench`` (and loads along the member) against ``obstacles``: see the module notes.

    ``guess`` (a solution of the same member, e.g. the previous load of a sweep) is where the
    constrained minimisation starts (default: the unloaded shape), so a sweep follows one branch. A
    successful :class:`ContactSolution` with point contacts only is first tried as the active set
    itself (its contacts refined directly, without the minimisation); if that does not give a
    complementary solution, the minimisation runs.

    Returns
    -------
    ContactSolution
        ``success`` False (with the status and a message) when the contact conditions are not met, a
        contact pulls or the member penetrates an obstacle by more than ``tol`` mm; :attr:`Status.UNSTABLE`
        when it is not a stable constrained minimum (``stable``, ``min_eigenvalue``, ``stability``:
        :func:`prbcas.planar.contact_stability.judge`).
    """
    from .contact_stability import judge  # the second-order test of the constrained minimum

    obstacles = check_obstacles(obstacles)
    check_clear(beam, obstacles, mesh)
    base = _solve_beam(beam, wrench, mesh, options=options, point_loads=point_loads, distributed=distributed)
    col = base.collocation
    ctx = (beam, obstacles, base, mesh, options, point_loads, distributed, tol)
    z0 = col.z_unloaded if guess is None else guess.shape(col.node_s[1:])[:, 2]
    if (isinstance(guess, ContactSolution) and guess.success and guess.contacts
            and all(c.kind != "line" for c in guess.contacts)):
        warm = [ContactGuess(c.obstacle, np.array([c.s]), np.array([c.magnitude]), c.kind == "tip")
                for c in guess.contacts]
        out = judge(_refined(ctx, z0, warm, guess))
        if out.success:
            return out
    p = base.wrench if base.parameters is None else base.parameters
    z, guesses, ok, why = detect(col, p, obstacles, z0)
    if not ok:
        return judge(_finish(base, [], obstacles, point_loads, False, Status.INFEASIBLE,
                             f"the constrained energy minimisation failed ({why})", tol))
    if not guesses:  # untouched: the solve without obstacles itself
        return judge(_finish(base, [], obstacles, point_loads, True, base.status, base.message, tol))
    near = BeamSolution(col, base.wrench, z, True, Status.SUCCESS, 0, "ipopt", why, parameters=base.parameters)
    return judge(_refined(ctx, z, guesses, near))


def _refined(ctx, z, guesses, near, exact: bool = True) -> ContactSolution:
    """The contacts of ``guesses`` solved exactly (point contacts, and line contacts where
    :mod:`prbcas.planar.contact_line` can: else, or if that fails, kept discrete), from the shape z on the
    base collocation and the solution ``near``; pulling point contacts released."""
    beam, obstacles, base, mesh, options, point_loads, distributed, tol = ctx
    col = base.collocation
    lines = [g for g in guesses if g.line]
    shape_at = lambda s: col.shape(z, [s])[0, 0]  # noqa: E731
    w = np.asarray(base.wrench, dtype=float)
    plans = line_plans(lines, obstacles, shape_at, beam, w, point_loads, distributed) if exact else None
    if lines and plans is None and exact:
        return _refined(ctx, z, guesses, near, exact=False)
    fixed = []
    for g in (lines if plans is None else []):  # a line contact left discrete: the forces at its check arcs
        pts = col.shape(z, g.arcs)[0]
        normals = obstacles[g.obstacle].normal(pts)
        fixed += [(float(s), lam * n) for s, lam, n in zip(g.arcs, g.forces, normals)]
    prob = _Problem(beam, w, obstacles, fixed, mesh, options, point_loads, distributed, plans or ())
    prob.near = near
    points = [g for g in guesses if not g.line]
    states = []
    for _round in range(4):
        plan, u0 = _start(points, obstacles, shape_at, beam.length)
        u0 = np.concatenate([u0] + [ln.u0 for ln in prob.lines])
        if u0.size:
            x = _root(prob, u0, plan)
            contacts = prob.unpack(x, plan)
            states = prob.states(x, plan, contacts)
            sol = prob.solve(contacts, states)
            converged = sol.success and float(np.max(np.abs(prob.residual(x, plan)))) <= ROOT_TOL
            contacts = [_oriented(c, obstacles, phi0) for c, phi0 in zip(contacts, u0_angles(plan, u0))]
        else:
            contacts, sol, converged = [], prob.solve([]), True
        pulling = [k for k, c in enumerate(contacts) if c[2] < 0.0]
        if not converged or not pulling:
            break
        points = [g for k, g in enumerate(points) if k not in pulling]  # a contact that pulls is released
    if prob.lines and not converged:
        return _refined(ctx, z, guesses, near, exact=False)
    found = _contacts(sol, contacts, fixed, lines if plans is None else [], obstacles)
    found = sorted(found + [Contact(ln.o, st.s_a, body=ln.ob, kind="line", point=sol.shape([st.s_a])[0, :2],
                                    **line_summary(ln, st)) for ln, st in zip(prob.lines, states)],
                   key=lambda c: c.s)
    if not converged:
        return _finish(sol, found, obstacles, point_loads, False, Status.RESIDUAL_TOO_LARGE,
                       "the contact conditions were not met (scipy.optimize.root did not converge)", tol)
    if lines and plans is None:
        msg = "line contact: discrete forces at the check arcs of the constrained minimisation"
        return _finish(sol, found, obstacles, point_loads, True, sol.status, msg, tol)
    for ln, st in zip(prob.lines, states):
        lam, ends = line_pulls(st)
        if lam < -1e-12 * ln.f_ref / beam.length or ends < -1e-12 * ln.f_ref:
            return _finish(sol, found, obstacles, point_loads, False, Status.INFEASIBLE,
                           f"a line contact pulls on [{st.s_a:.6g}, {st.s_b:.6g}] mm (min λ = {lam:.3g} N/mm, "
                           f"min(R_a, R_b) = {ends:.3g} N)", tol)
    return _finish(sol, found, obstacles, point_loads, True, sol.status, sol.message, tol)


#: The contact conditions' tolerance (positions relative to S, angles' cosines): 1e-11·S mm on the obstacle.
ROOT_TOL = 1e-11


def _root(prob, u0, plan, restarts: int = 2):
    """scipy's hybrid Powell method on the contact conditions, restarted (a fresh Jacobian) while above ROOT_TOL/10."""
    x = u0
    for _ in range(1 + restarts):
        out = root(prob.residual, x, args=(plan,), method="hybr", options={"xtol": 1e-14})
        x = out.x
        if np.max(np.abs(out.fun)) <= 0.1 * ROOT_TOL:
            break
    return x


def u0_angles(plan, u0):
    """The force angles φ of the start u0 (the detection's normals), one per planned contact."""
    out, i = [], 0
    for _, tip, _ in plan:
        i += 2 if tip else 3
        out.append(float(u0[i - 1]))
    return out


def _oriented(contact, obstacles, phi0):
    """A pin's force with λ ≥ 0 when it pushes the way the detection found (a pin fixes φ up to π only)."""
    o, s, lam, phi = contact
    ob = obstacles[o]
    if isinstance(ob, Point) and ob.radius == 0.0:
        sign = 1.0 if np.cos(phi - phi0) >= 0 else -1.0
        return o, s, lam * sign, phi if sign > 0 else phi + np.pi
    return contact


def _is_pin(o) -> bool:
    return isinstance(o, Point) and o.radius == 0.0


def _start(points, obstacles, shape_at, S):
    plan, u0 = [], []
    for g in points:
        o = obstacles[g.obstacle]
        x, y, th = shape_at(S if g.tip else g.s)
        n = o.normal(np.array([[x, y]]))[0]
        phi = float(np.arctan2(n[1], n[0]))
        f_ref = max(g.force, 1e-12)
        plan.append((g.obstacle, g.tip, f_ref))
        u0 += [1.0, phi] if g.tip else [g.s / S, 1.0, phi]
    return plan, np.array(u0)


def _contacts(sol, contacts, fixed, lines, obstacles):
    out = []
    for o, s, lam, phi in contacts:
        f = lam * np.array([np.cos(phi), np.sin(phi)])
        kind = "tip" if s >= sol.beam.length else "point"
        out.append(Contact(o, float(s), f, sol.shape([s])[0, :2], kind, obstacles[o]))
    k = 0
    for g in lines:
        for s in g.arcs:
            out.append(Contact(g.obstacle, float(s), np.asarray(fixed[k][1]), sol.shape([s])[0, :2], "line",
                               obstacles[g.obstacle]))
            k += 1
    return sorted(out, key=lambda c: c.s)


def _finish(sol, contacts, obstacles, point_loads, ok, status, message, tol):
    kw = {f.name: getattr(sol, f.name) for f in fields(sol) if f.init}
    out = ContactSolution(**kw, contacts=contacts, obstacles=list(obstacles),
                          applied_point_loads=list(point_loads or []))
    out.penetration = complementarity(out, obstacles)
    pulls = [c for c in contacts if c.kind != "line" and not _is_pin(c.body)
             and np.dot(c.force, c.body.normal([c.point])[0]) < -1e-12 * max(c.magnitude, 1.0)]
    return complementarity_verdict(out, sol, ok, status, message, tol, pulls, "the member")
