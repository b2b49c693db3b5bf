"""The equilibrium near a given shape under given point loads: Newton on the collocation, no stability test.

A contact replaced by its force is a dead load, and a member pressed against an obstacle is often
unstable under that dead load (a compressed tip held by a wall buckles away when the wall is taken
away): the obstacle is what makes it stable. The continuum's own ladder
(:func:`prbcas.planar.solve.solve_beam`) rightly refuses or leaves such equilibria, so the contact
solve of :mod:`prbcas.planar.contact` finds the equilibrium with the contact forces by Newton's
method on ∇Π_h = 0 of the loaded collocation (:mod:`prbcas.planar.collocation_loads`), started from
the previous shape (its θ at the new nodes), with a backtracking line search on ‖∇Π_h‖, and accepts
it on the residual ‖∇Π_h‖∞ ≤ tol·(residual scale) and the mesh-resolution check; a start already
within tolerance still gets one Newton step (kept if it lowers the residual).
"""

from __future__ import annotations

import numpy as np

from ..core.member_loads import PLANAR, one_load
from ..core.options import ContinuumOptions
from ..core.status import Status
from .collocation import discretise
from .collocation_loads import discretise_loaded
from .contact_line_loads import line_load
from .solution import BeamSolution
from .solvers import check_accepted, solvers_for

__all__ = ["equilibrium_near"]


def _collocation(beam, mesh, w, point_loads, distributed, reactions=None):
    if reactions:  # line contacts: their reactions with the user's distributed force (exact piecewise integrals)
        layout, p = line_load(beam.length, w, point_loads or None, distributed, reactions)
        return discretise_loaded(beam, mesh, layout), p
    if not point_loads and distributed is None:
        return discretise(beam, mesh), np.asarray(w, dtype=float)
    layout, p = one_load(beam.length, PLANAR, w, point_loads or None, distributed)
    col = discretise_loaded(beam, mesh, layout)
    return col, (np.asarray(w, dtype=float) if col.layout is None else p)


def _polish(col, z, g, p):
    """One full Newton step from a start already within tolerance, kept if it lowers ‖∇Π_h‖∞: the start
    (the previous residual evaluation's shape) would otherwise be returned as it is, which leaves the
    contact conditions a noise of the tolerance's size (about 1e-10·S) that depends on the history."""
    try:
        dz = -np.linalg.solve(np.asarray(col.hessian(z, p).full()), g)
    except np.linalg.LinAlgError:
        return z, g
    g_new = np.asarray(col.gradient(z + dz, p)).ravel()
    return (z + dz, g_new) if np.max(np.abs(g_new)) < np.max(np.abs(g)) else (z, g)


def equilibrium_near(beam, w, mesh, point_loads, distributed, near: BeamSolution, options=None,
                     tol: float = 1e-13, max_iter: int = 60, reactions=None) -> BeamSolution:
    """The equilibrium under tip ``w`` and ``point_loads``/``distributed`` nearest ``near``'s shape (module notes).

    ``reactions`` (:class:`prbcas.planar.contact_line_loads.Reaction`, line contacts) are added to the
    distributed force.

    Returns a :class:`BeamSolution` (``success`` False with :attr:`Status.MAX_ITERATIONS` if Newton stalls).
    """
    col, p = _collocation(beam, mesh, w, point_loads, distributed, reactions)
    z = near.shape(col.node_s[1:])[:, 2].copy()
    scale = float(col.parameter_scale(p))
    g = np.asarray(col.gradient(z, p)).ravel()
    it, ok = 0, False
    while it < max_iter:
        if np.max(np.abs(g)) <= tol * scale:
            ok = True
            break
        it += 1
        H = np.asarray(col.hessian(z, p).full())
        try:
            dz = -np.linalg.solve(H, g)
        except np.linalg.LinAlgError:
            break
        norm0, t = np.linalg.norm(g), 1.0
        while t > 1e-6:
            g_new = np.asarray(col.gradient(z + t * dz, p)).ravel()
            if np.linalg.norm(g_new) < (1.0 - 1e-4 * t) * norm0 or np.max(np.abs(g_new)) <= tol * scale:
                break
            t *= 0.5
        z, g = z + t * dz, g_new
    if ok and it == 0:
        z, g = _polish(col, z, g, p)
    status = Status.SUCCESS if ok else Status.MAX_ITERATIONS
    msg = f"Newton near the previous shape: |grad| = {np.max(np.abs(g)):.3g} N·mm after {it} iterations"
    Z, okv, st, used, messages = z[None, :].copy(), np.array([ok]), [status], ["newton"], [msg]
    if ok:
        sv = solvers_for(col, options or ContinuumOptions())
        check_accepted(sv, Z, p[None, :], okv, st, messages, used, stability=False)  # mesh resolution
    return BeamSolution(col, np.asarray(w, dtype=float), Z[0], bool(okv[0]), st[0], it, "newton", messages[0],
                        parameters=None if col.layout is None else p)
