"""The PRB chain against rigid obstacles: its links as segments, frictionless unilateral contact.

The equilibrium is the constrained minimiser of the chain's potential (Eq. 7's energy)

    min_φ V(φ) = ½(φ − φ0)ᵀK(φ − φ0) − wᵀp̂(φ)   subject to   g_o(segment_i(φ)) ≥ 0,

one constraint per obstacle o and link i (the rigid base segment included): for a Wall the smaller
gap of the link's two ends (g is linear along a segment), for a lumen (a Circle kept inside) the same
(|r − c| is convex along a segment, so its largest value is at an end), and for a Point (or a Circle
kept outside) the gap of the link's point nearest the centre (the projection, clamped to the link).
IPOPT solves it from φ0; the multiplier λ ≥ 0 of an active constraint is the contact force (N)
along ∇g at that point, reported as :class:`prbcas.planar.contact.Contact` with the arc s measured
along the chain (l0 + Σ l_j + t·l_i).

IPOPT's point is then tested for stability as a *constrained* minimum (the free chain's test would
take the contact forces for dead loads): the Hessian of the Lagrangian projected on the null space of
the active contacts' gradients, :mod:`prbcas.planar.chain.contact_stability`; where it is not positive
definite the result is ``success`` False with :attr:`Status.UNSTABLE`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ...core.status import Status
from ...obstacles import Circle, Point, Wall, check_obstacles
from ..contact import Contact
from .contact_stability import chain_contact_stability

__all__ = ["ChainContactEquilibrium", "chain_contact_equilibrium"]


@dataclass
class ChainContactEquilibrium:
    """A chain equilibrium against obstacles: ``phi`` (n,), ``tip`` (3,), ``contacts``, ``success``,
    ``status``, ``message``, ``energy`` (N·mm), ``penetration`` (the largest of the links, mm);
    ``stable`` (None where not tested: IPOPT failed or a link penetrates), ``min_eigenvalue`` (the
    smallest eigenvalue of the projected Hessian of the Lagrangian, N·mm/rad²) and ``stability`` (the
    :class:`~prbcas.planar.chain.contact_stability.ChainContactStability`) of the constrained test."""

    phi: np.ndarray
    tip: np.ndarray
    success: bool
    status: Status
    message: str
    energy: float
    contacts: list = field(default_factory=list)
    penetration: float = 0.0
    stable: bool | None = None
    min_eigenvalue: float = float("nan")
    stability: object = field(default=None, repr=False)

    @property
    def tip_position(self) -> np.ndarray:
        return self.tip[:2]


def _ends_only(o) -> bool:
    return isinstance(o, Wall) or (isinstance(o, Circle) and o.inside)


def _segment_gap(o, a, b):
    """(gap, t) of segment a→b for obstacle o (CasADi or NumPy columns)."""
    if _ends_only(o):
        ga, gb = o.gap(a[0], a[1]), o.gap(b[0], b[1])
        return ca.fmin(ga, gb), ca.if_else(ga <= gb, 0.0, 1.0)
    c = o.center
    ab = b - a
    t = ca.fmin(1.0, ca.fmax(0.0, ((c[0] - a[0]) * ab[0] + (c[1] - a[1]) * ab[1]) / (ab[0] ** 2 + ab[1] ** 2)))
    q = a + t * ab
    return o.gap(q[0], q[1]), t


def _segments(model):
    """Indices (i, i+1) of the chain's points that bound a link of positive length, and their lengths."""
    lengths = np.concatenate([[model.base_length], model.lengths])
    return [(i, float(L)) for i, L in enumerate(lengths) if L > 0.0]


def _build(model, obstacles):
    phi = ca.SX.sym("phi", model.dof)
    w = ca.SX.sym("w", 3)
    par = ca.DM(model.parameters)
    xy = model.function("joints")(phi, par)  # 2×(n+2)
    g, t = [], []
    for o in obstacles:
        for i, _ in _segments(model):
            gi, ti = _segment_gap(o, xy[:, i], xy[:, i + 1])
            g.append(gi)
            t.append(ti)
    V = model.function("energy")(phi, w, par)
    scale = float(np.max(model.stiffness))
    nlp = {"x": phi, "p": w, "f": V / scale, "g": ca.vertcat(*g)}
    opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-12,
            "ipopt.max_iter": 2000, "ipopt.bound_relax_factor": 0.0}
    where = ca.Function("contact_where", [phi], [ca.vertcat(*t)])
    return ca.nlpsol("chain_contact", "ipopt", nlp, opts), where, scale


def chain_contact_equilibrium(model, wrench, obstacles, guess=None, active_tol: float = 1e-10):
    """The equilibrium of ``model`` under the tip ``wrench`` [fx, fy, m] against ``obstacles``: see the module notes.

    Parameters
    ----------
    model : PRBModel
    wrench : array_like (3,)
    obstacles : sequence of prbcas.obstacles Point / Wall / Circle
    guess : array_like (n,), optional
        Joint angles to start from (default φ0; IPOPT may start from a pose that penetrates). The
        unloaded pose φ0 must clear the obstacles.
    active_tol : float
        A multiplier above ``active_tol`` × the largest one (and 1e-9 of |F| + (|m| + max k)/L, N) is a contact.

    Returns
    -------
    ChainContactEquilibrium
        ``success`` True only for a converged, non-penetrating *and* stable constrained equilibrium
        (``stable``; :attr:`Status.UNSTABLE` otherwise).
    """
    obstacles = check_obstacles(obstacles)
    for o in obstacles:
        if isinstance(o, Point) and o.radius == 0.0:
            raise ValueError(f"{o!r}: a zero-radius pin cannot be told from a link by a gap; give the chain a "
                             "Point of positive radius")
    w = np.asarray(wrench, dtype=float)
    if w.shape != (3,) or not np.isfinite(w).all():
        raise ValueError(f"wrench must be three finite numbers [fx, fy, m] (N, N, N·mm), got {wrench!r}")
    _check_clear(model, obstacles, model.phi0)
    phi0 = np.asarray(model.phi0 if guess is None else guess, dtype=float)
    if phi0.shape != (model.dof,) or not np.isfinite(phi0).all():
        raise ValueError(f"guess must be {model.dof} finite joint angles (rad), got {guess!r}")
    solver, where, scale = _build(model, obstacles)
    res = solver(x0=phi0, p=w, lbg=0.0, ubg=np.inf)
    stats = solver.stats()
    phi = np.asarray(res["x"]).ravel()
    lam = -np.asarray(res["lam_g"]).ravel() * scale
    t = np.asarray(where(phi)).ravel()
    pts = model.joints(phi)
    segs = _segments(model)
    starts = np.concatenate([[0.0], np.cumsum([model.base_length, *model.lengths])])
    force_scale = np.hypot(w[0], w[1]) + (abs(w[2]) + float(np.max(model.stiffness))) / model.total_length
    tol = max(1e-9 * force_scale, active_tol * float(np.max(np.abs(lam), initial=0.0)))
    contacts = []
    for k, lk in enumerate(lam):
        if lk <= tol:
            continue
        o, (i, L) = divmod(k, len(segs))[0], segs[k % len(segs)]
        q = pts[i] + t[k] * (pts[i + 1] - pts[i])
        n = obstacles[o].normal(q[None, :])[0]
        contacts.append(Contact(o, float(starts[i] + t[k] * L), lk * n, q, "point", obstacles[o]))
    pen = _penetration(model, obstacles, phi)
    ok = bool(stats["success"]) and pen <= 1e-9
    status = Status.SUCCESS if ok else Status.INFEASIBLE
    msg = str(stats["return_status"]) + ("" if pen <= 1e-9 else f"; a link penetrates by {pen:.3g} mm")
    energy = float(model.function("energy")(phi, w, model.parameters))
    out = ChainContactEquilibrium(phi, model.tip(phi), ok, status, msg, energy,
                                  sorted(contacts, key=lambda c: c.s), pen)
    if ok:  # the second-order test of the constrained minimum
        out.stability = chain_contact_stability(model, w, obstacles, phi)
        out.stable, out.min_eigenvalue = out.stability.stable, out.stability.min_eigenvalue
        if not out.stable:
            out.success, out.status = False, Status.UNSTABLE
            out.message = f"{msg}; {out.stability.message}"
    return out


def _penetration(model, obstacles, phi) -> float:
    """max(0, −gap) over the links and obstacles (mm)."""
    pts = model.joints(phi)
    gaps = [float(_segment_gap(o, ca.DM(pts[i]), ca.DM(pts[i + 1]))[0]) for o in obstacles for i, _ in _segments(model)]
    return max(0.0, -min(gaps, default=0.0))


def _check_clear(model, obstacles, phi) -> None:
    pts = model.joints(phi)  # the unloaded pose
    for j, o in enumerate(obstacles):
        for i, _ in _segments(model):
            g, _t = _segment_gap(o, ca.DM(pts[i]), ca.DM(pts[i + 1]))
            if float(g) < -1e-9:
                raise ValueError(f"obstacle {j} ({o!r}) is penetrated by the chain's starting pose (link {i}, "
                                 f"gap {float(g):.3g} mm): place it outside the unloaded shape")
