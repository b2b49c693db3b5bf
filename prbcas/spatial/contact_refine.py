"""Exact point contacts of the spatial rod: Newton on the contact conditions around the rod's loaded solve.

A frictionless unilateral contact at arc s_c is a dead point force f = λ n̂ on the rod (N, base frame), a
point load of :mod:`prbcas.spatial.collocation_loads` (a mesh knot at s_c). The direction n̂ is written
n̂ = (n0 + a e1 + b e2)/|·| about the start normal n0 (e1, e2 an orthonormal basis across it), so the
unknowns of a contact in the span are u = (s_c/S, λ/f_ref, a, b) and of a contact at the tip (s_c = S)
u = (λ/f_ref, a, b). Its conditions, with r(s), t(s) = d3(s) the rod's centreline and tangent and g, ∇g
the obstacle's gap and outward normal (:mod:`prbcas.obstacles`):

* g(r(s_c))/S = 0 (on the surface), e_i·(∇g(r(s_c)) − n̂) = 0, i = 1, 2 (the force along the normal),
* in the span the tangency t(s_c)·n̂ = 0 (at the tip there is none: s_c = S is fixed).

They hold for any smooth obstacle (a sphere, a wall, a tube) without a formula per kind. Each evaluation
solves the rod's collocation under the user's loads and the contact forces by its Newton method
(:meth:`prbcas.spatial.solvers.RodSolvers.run_newton`) from the previous shape, without the stability
test (a rod pressed on an obstacle is often unstable under the same force taken as a dead load: the
obstacle holds it), with the mesh-resolution check. The contact unknowns are found by Newton's method
with a forward-difference Jacobian: the columns of λ, a, b on the same collocation; the column of s_c by
the equivalent load on the same mesh (f moved from s_c to s_c + δ is, to first order, f at s_c and the
point moment δ t(s_c) × f), the conditions then evaluated at s_c + δ. So a new collocation (a knot at the
new s_c) is built once per Newton step, not once per difference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.member_loads import SPATIAL, one_load
from ..core.status import Status
from .collocation_loads import discretise_loaded_rod
from .solution import RodSolution
from .solvers import solvers_for

__all__ = ["Plan", "plan_for", "ContactProblem", "transfer", "ROOT_TOL"]

#: The contact conditions' tolerance (gaps relative to S, normal components, cosines).
ROOT_TOL = 1e-11


@dataclass
class Plan:
    """One point contact to refine: its obstacle, whether at the tip, the start normal n0, the basis across
    it (2×3) and the force scale (N)."""

    obstacle: int
    tip: bool
    n0: np.ndarray
    basis: np.ndarray
    f_ref: float

    @property
    def size(self) -> int:
        return 3 if self.tip else 4


def plan_for(obstacle: int, tip: bool, n0, f_ref: float) -> Plan:
    """A :class:`Plan` with an orthonormal basis across the unit normal ``n0``."""
    n0 = np.asarray(n0, dtype=float) / np.linalg.norm(n0)
    helper = np.eye(3)[int(np.argmin(np.abs(n0)))]
    e1 = np.cross(n0, helper)
    e1 /= np.linalg.norm(e1)
    return Plan(obstacle, tip, n0, np.vstack([e1, np.cross(n0, e1)]), float(f_ref))


def transfer(near: RodSolution, col) -> np.ndarray:
    """The unknowns of the loaded collocation ``col`` from the solution ``near``: its states (q, p, m) at the
    new nodes (the collocation polynomials of ``near``), then m(0)."""
    s = col.node_arclengths()
    if near.collocation is col:
        return np.array(near.z, dtype=float)
    qp = near.collocation.evaluate(near.z, s[1:])[0, :, :7]
    m = near.moment(s)
    return np.concatenate([np.hstack([qp, m[1:]]).ravel(), m[0]])


class ContactProblem:
    """The rod, its loads and the solve behind one evaluation of the contact conditions (module notes)."""

    def __init__(self, rod, wrench, obstacles, mesh, options, point_loads, distributed, near: RodSolution):
        self.rod, self.w, self.obst, self.mesh, self.options = rod, np.asarray(wrench, float), obstacles, mesh, options
        self.user = [tuple(float(v) for v in row) for row in (point_loads or [])]
        self.distributed, self.near, self.S = distributed, near, rod.length

    # -- the unknowns ------------------------------------------------------------------------------
    def unpack(self, u, plans) -> list:
        """[(obstacle, s_c, λ, n̂)] of the unknowns ``u``."""
        out, i = [], 0
        for pl in plans:
            if pl.tip:
                s, (lam, a, b) = self.S, u[i:i + 3]
            else:
                s = float(np.clip(u[i], 1e-6, 1.0)) * self.S
                lam, a, b = u[i + 1:i + 4]
            n = pl.n0 + a * pl.basis[0] + b * pl.basis[1]
            out.append((pl.obstacle, s, float(lam) * pl.f_ref, n / np.linalg.norm(n)))
            i += pl.size
        return out

    def loads(self, contacts, moved: int | None = None, delta: float = 0.0, tangent=None) -> list:
        """The user's point loads and the contact forces; contact ``moved`` with the point moment δ t × f."""
        out = list(self.user)
        for j, (_, s, lam, n) in enumerate(contacts):
            m = delta * np.cross(tangent, lam * n) if j == moved else np.zeros(3)
            out.append((s, *(lam * n), *m))
        return out

    # -- the solve ---------------------------------------------------------------------------------
    def solve(self, loads, start: RodSolution) -> RodSolution:
        """The rod's equilibrium under the tip wrench, ``loads`` and the distributed force, by Newton from
        ``start`` (no stability test), with the mesh-resolution check."""
        layout, p = one_load(self.S, SPATIAL, self.w, loads, self.distributed)
        col = discretise_loaded_rod(self.rod, self.mesh, layout)
        sv = solvers_for(col, self.options)
        a = sv.run_newton(transfer(start, col), p)
        ok, status, message = a.ok, a.status, a.message
        if ok:
            resolved, why = sv.resolution(a.z, p)
            if not resolved:
                ok, status, message = False, Status.MESH_TOO_COARSE, why
        return RodSolution(col, self.w, a.z, ok, status, a.iterations, "newton", message, p)

    def conditions(self, sol, contacts, plans, moved: int | None = None, delta: float = 0.0) -> np.ndarray:
        """The contact conditions (module notes) on ``sol``; contact ``moved`` evaluated at s_c + δ."""
        out = []
        for j, ((o, s, _lam, n), pl) in enumerate(zip(contacts, plans)):
            at = s + delta if j == moved else s
            r, t = sol.shape([at])[0], sol.frames([at])[0][:, 2]
            ob = self.obst[o]
            out += [float(ob.gaps(r[None])[0]) / self.S, *(pl.basis @ (ob.normal(r[None])[0] - n))]
            if not pl.tip:
                out.append(float(t @ n))
        return np.array(out)

    def evaluate(self, u, plans):
        """(conditions, solution) at ``u``; conditions of 1e3 where the rod's solve fails."""
        contacts = self.unpack(u, plans)
        sol = self.solve(self.loads(contacts), self.near)
        if not sol.success:
            return np.full(u.size, 1e3), sol
        return self.conditions(sol, contacts, plans), sol

    def jacobian(self, u, plans, sol, res) -> np.ndarray:
        """Forward differences of the conditions (module notes: s_c by the equivalent point moment)."""
        J = np.empty((res.size, u.size))
        contacts = self.unpack(u, plans)
        i = 0
        for j, pl in enumerate(plans):
            cols = range(i, i + pl.size)
            for c in cols:
                if not pl.tip and c == i:  # s_c
                    s = contacts[j][1]
                    delta = 1e-6 * self.S * (1.0 if s + 1e-6 * self.S <= self.S else -1.0)
                    t = sol.frames([s])[0][:, 2]
                    other = self.solve(self.loads(contacts, j, delta, t), sol)
                    J[:, c] = (self.conditions(other, contacts, plans, j, delta) - res) / (delta / self.S)
                    continue
                step = 1e-6 * max(1.0, abs(u[c]))
                v = u.copy()
                v[c] += step
                other = self.solve(self.loads(self.unpack(v, plans)), sol)
                J[:, c] = (self.conditions(other, self.unpack(v, plans), plans) - res) / step
            i += pl.size
        return J

    def newton(self, u0, plans, max_iter: int = 15):
        """Newton's method with a backtracking line search on ‖conditions‖: (u, solution, converged)."""
        u = np.array(u0, dtype=float)
        res, sol = self.evaluate(u, plans)
        for _ in range(max_iter):
            if not sol.success:
                return u, sol, False
            self.near = sol
            if np.max(np.abs(res)) <= ROOT_TOL:
                return u, sol, True
            try:
                du = -np.linalg.solve(self.jacobian(u, plans, sol, res), res)
            except np.linalg.LinAlgError:
                return u, sol, False
            t, norm0 = 1.0, np.linalg.norm(res)
            while True:
                res_t, sol_t = self.evaluate(u + t * du, plans)
                if sol_t.success and np.linalg.norm(res_t) < (1.0 - 1e-4 * t) * norm0 or t < 0.05:
                    break
                t *= 0.5
            u, res, sol = u + t * du, res_t, sol_t
        return u, sol, bool(sol.success and np.max(np.abs(res)) <= ROOT_TOL)
