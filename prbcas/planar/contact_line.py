"""A line contact of the planar continuum solved exactly: a contact interval [s_a, s_b] on a smooth obstacle.

On the interval the centreline lies on the obstacle (a Wall, a Circle or a round Point), so its angle
and curvature are the obstacle's: θ' = κ_obs (0 on a wall, ω = ±1/R on a circle of radius R, the sign
that of the way the member runs round it), and the moment is m = EI(κ_obs − κ0), constant for a
uniform EI and κ0 (the only case solved here). By Eq. (1)-(3), m' = −t×n = 0 leaves the internal
force tangential, n = n_t t, and n' = −(q + λν) gives, with ν = ∇g the obstacle's normal and
κ_ν = t'·ν (0 on a wall, 1/R in a lumen, −1/R outside a disc),

    λ(s) = −q(s)·ν(s) − κ_ν n_t(s),   n_t(s) = n(s_b⁺)·t(s_b) + ∫_s^{s_b} q·t dσ,

the distributed reaction (N/mm) from the loads alone (dead loads: n(s_b⁺) is the tip force and the
loads beyond s_b) and the interval's known geometry. At the ends the obstacle adds point forces
R_a ν(s_a), R_b ν(s_b) (the kinks of the curvature at lift-off). At a free tip (s_b = S) the normal
part of the internal force vanishes only if R_b = −n(S⁺)·ν(S), and the moment only if the tip moment
is EI(κ_obs − κ0): otherwise the contact cannot reach the tip and lifts off inside the span.

The free parts are the elastica: the library's loaded solve (:mod:`prbcas.planar.collocation_loads`,
the reaction a distributed load of :mod:`prbcas.planar.contact_line_loads`, mesh knots at s_a and
s_b) under all these loads. Unknowns (scaled): (s_a/S, R_a/f) on a wall, (s_a/S, R_a/f, ψ_a) on a
round obstacle (ψ_a the polar angle of the contact point r(s_a) about its centre), and (s_b/S,
R_b/f) more for a lift-off inside the span. Conditions: r(s_a) on the obstacle (one gap on a wall,
r(s_a) = c + R e(ψ_a) on a round one) and tangency sin(θ(s_a) − θ_obs) = 0; at an interior s_b the gap
and the tangency again. :class:`LinePlan` holds them for :mod:`prbcas.planar.contact`, which solves
them with the point contacts' by ``scipy.optimize.root``, then checks λ ≥ 0, R_a, R_b ≥ 0
(:func:`line_pulls`) and the penetration on the whole member.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.member_loads import PLANAR, parse_distributed
from ..core.profiles.profile import as_profile, evaluate_profile
from ..obstacles import Point, Wall
from .contact_line_loads import Reaction, gauss_integral

__all__ = ["LinePlan", "LineState", "uniform_section", "line_pulls"]


def uniform_section(beam, samples: int = 65) -> bool:
    """EI and κ0 constant along the member (to 1e-12 relative): the case whose moment on the interval is
    constant."""
    s = np.linspace(0.0, beam.length, samples)
    ei = np.asarray(beam.EI(s), float) * np.ones(samples)
    k0 = np.asarray(beam.curvature(s), float) * np.ones(samples)
    return bool(np.ptp(ei) <= 1e-12 * np.max(np.abs(ei))
                and np.ptp(k0) <= 1e-12 * max(np.max(np.abs(k0)), 1.0 / beam.length))


def _user_q(distributed):
    """q(s) of the user's distributed force as a function of arcs (M,) → (M, 2) (zeros without one)."""
    shapes, coeffs = parse_distributed(distributed, PLANAR)
    if shapes is None:
        return lambda s: np.zeros((np.size(s), 2))
    fns = [as_profile(v, n)[0] for v, n in zip(shapes, PLANAR.distributed)]
    return lambda s: np.column_stack([c * evaluate_profile(f, np.atleast_1d(np.asarray(s, float)))
                                      for f, c in zip(fns, coeffs)])


@dataclass
class LineState:
    """One line contact at given unknowns: the interval, end forces (N, along ν), the polar angle ψ_a (round
    obstacles), the reaction and the point loads it puts on the member."""

    s_a: float
    s_b: float
    R_a: float
    R_b: float
    psi_a: float
    reaction: Reaction
    point_loads: list
    pressure: object

    def distribution(self, s) -> np.ndarray:
        """λ(s) (N/mm) at arcs ``s``, zero outside the interval."""
        s = np.atleast_1d(np.asarray(s, float))
        inside = (s >= self.s_a) & (s <= self.s_b)
        out = np.zeros(s.size)
        if inside.any():
            out[inside] = self.pressure(s[inside])
        return out


class LinePlan:
    """The unknowns and conditions of one line contact (module notes) on obstacle ``index``, started from a
    detection run ``guess`` (:class:`prbcas.planar.contact_detect.ContactGuess`) and the shape ``shape_at``."""

    def __init__(self, index, obstacle, guess, shape_at, beam, wrench, point_loads, distributed):
        self.o, self.ob, self.S = index, obstacle, float(beam.length)
        self.q = _user_q(distributed)
        self.round = not isinstance(obstacle, Wall)
        core = np.flatnonzero(guess.forces >= 1e-3 * guess.forces.max())
        s_a, s_b = float(guess.arcs[core[0]]), float(guess.arcs[core[-1]])
        x, y, th = shape_at(s_a)
        t = np.array([np.cos(th), np.sin(th)])
        if self.round:
            self.c = obstacle.center
            self.R = obstacle.radius
            d = np.array([x, y]) - self.c
            self.sense = 1.0 if d[0] * t[1] - d[1] * t[0] >= 0.0 else -1.0
            inside = not isinstance(obstacle, Point) and obstacle.inside
            self.kappa_nu, self.kappa = (1.0 if inside else -1.0) / self.R, self.sense / self.R
            self.psi0 = float(np.arctan2(d[1], d[0]))
        else:
            n = obstacle.unit_normal
            t0 = np.array([-n[1], n[0]])
            self.sense = 1.0 if t @ t0 >= 0.0 else -1.0
            self.kappa_nu, self.kappa, self.psi0 = 0.0, 0.0, 0.0
        EI, k0 = float(beam.EI(self.S)), float(beam.curvature(self.S))
        m_tip = float(wrench[2]) + sum(float(p[3]) for p in (point_loads or []) if p[0] >= self.S)
        f_tip = np.asarray(wrench[:2], float) + sum((np.array(p[1:3]) for p in (point_loads or []) if p[0] >= self.S),
                                                    np.zeros(2))
        pushes = -float(f_tip @ obstacle.normal(np.array([shape_at(self.S)[:2]]))[0]) >= 0.0  # R_b ≥ 0 at the tip
        self.tip = (bool(guess.tip) and pushes and abs(m_tip - EI * (self.kappa - k0)) <= 1e-9 * EI / self.S)
        if not self.tip and s_b >= self.S - 1e-3 * self.S:
            s_b = self.S - 0.05 * self.S  # the tip moment does not allow the contact there
        self.f_ref = max(guess.force, 1e-12)
        r_a0 = float(guess.forces[core[0]:core[0] + 2].sum())
        u0 = [s_a / self.S, r_a0 / self.f_ref] + ([self.psi0] if self.round else [])
        if not self.tip:
            u0 += [s_b / self.S, float(guess.forces[max(core[-1] - 1, 0):core[-1] + 1].sum()) / self.f_ref]
        self.u0 = np.array(u0)

    @property
    def size(self) -> int:
        return self.u0.size

    # -- the interval's geometry (given s_a, ψ_a) ----------------------------------------------------------
    def _psi(self, s, s_a, psi_a):
        return psi_a + self.kappa * (np.asarray(s, float) - s_a)

    def normal(self, s, s_a, psi_a) -> np.ndarray:
        """ν = ∇g on the interval: (len(s), 2)."""
        s = np.atleast_1d(np.asarray(s, float))
        if not self.round:
            return np.tile(self.ob.unit_normal, (s.size, 1))
        psi = self._psi(s, s_a, psi_a)
        e = np.column_stack([np.cos(psi), np.sin(psi)])
        return -e if self.kappa_nu > 0 else e

    def tangent(self, s, s_a, psi_a) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, float))
        if not self.round:
            n = self.ob.unit_normal
            return np.tile(self.sense * np.array([-n[1], n[0]]), (s.size, 1))
        psi = self._psi(s, s_a, psi_a)
        return self.sense * np.column_stack([-np.sin(psi), np.cos(psi)])

    # -- unknowns → loads -----------------------------------------------------------------------------------
    def state(self, u, w, loads, later) -> LineState:
        """The contact at unknowns ``u`` under tip wrench ``w``, the point ``loads`` [(s, fx, fy, m)] of the
        others (user's, point contacts', later line contacts') and the ``later`` line states beyond it."""
        S = self.S
        s_a = float(np.clip(u[0], 1e-6, 1.0)) * S
        psi_a = float(u[2]) if self.round else 0.0
        R_a = float(u[1]) * self.f_ref
        j = 3 if self.round else 2
        s_b = S if self.tip else float(np.clip(u[j], u[0] + 1e-6, 1.0)) * S
        n_b = np.asarray(w[:2], float) + sum((np.array(p[1:3]) for p in loads if p[0] > s_b or p[0] >= S),
                                             np.zeros(2))
        if s_b < S:
            n_b = n_b + gauss_integral(self.q, [s_b], [S], panels=16)[0] + sum((st.reaction.total() for st in later),
                                                                                 np.zeros(2))
        nu_b = self.normal([s_b], s_a, psi_a)[0]
        R_b = -float(n_b @ nu_b) if self.tip else float(u[j + 1]) * self.f_ref
        inner = [p for p in loads if s_a < p[0] < s_b]
        t_b = self.tangent([s_b], s_a, psi_a)[0]

        def pressure(s):
            s = np.atleast_1d(np.asarray(s, float))
            nu = self.normal(s, s_a, psi_a)
            lam = -np.einsum("ij,ij->i", self.q(s), nu)
            if self.round:
                qt = lambda x: np.einsum("ij,ij->i", self.q(x), self.tangent(x, s_a, psi_a))[:, None]  # noqa: E731
                n_t = float(n_b @ t_b) + gauss_integral(qt, s, np.full(s.size, s_b))[:, 0]
                for p in inner:  # point loads inside the interval change n_t by their tangential part
                    n_t = n_t + (s < p[0]) * float(np.array(p[1:3]) @ self.tangent([p[0]], s_a, psi_a)[0])
                lam = lam - self.kappa_nu * n_t
            return lam

        def force(s):
            return pressure(s)[:, None] * self.normal(s, s_a, psi_a)

        shape_of = (*self.ob.unit_normal, *self.ob.point) if not self.round else (*self.c, self.R, self.kappa_nu)
        key = (self.o, *shape_of, self.sense, s_a, s_b, psi_a, *n_b.tolist(), *(v for p in inner for v in p[:3]))
        nu_a = self.normal([s_a], s_a, psi_a)[0]
        pts = [(s_a, *(R_a * nu_a), 0.0), (s_b, *(R_b * nu_b), 0.0)]
        return LineState(s_a, s_b, R_a, R_b, psi_a, Reaction(s_a, s_b, force, key), pts, pressure)

    # -- conditions ---------------------------------------------------------------------------------------
    def residual(self, sol, st: LineState) -> list:
        """Gap and tangency at s_a (and at an interior s_b), positions relative to S."""
        ends = [st.s_a] if self.tip else [st.s_a, st.s_b]
        pose = sol.shape(ends)
        out = []
        for k, (x, y, th) in enumerate(pose):
            t = self.tangent([ends[k]], st.s_a, st.psi_a)[0]
            if self.round and k == 0:
                p = self.c + self.R * np.array([np.cos(st.psi_a), np.sin(st.psi_a)])
                out += [(x - p[0]) / self.S, (y - p[1]) / self.S]
            else:
                out.append(float(self.ob.gaps(np.array([[x, y]]))[0]) / self.S)
            out.append(float(np.cos(th) * t[1] - np.sin(th) * t[0]))  # sin(θ − θ_obs)
        return out


def line_pulls(st: LineState, samples: int = 401) -> tuple[float, float]:
    """(min λ on a sampling of the interval (N/mm), min(R_a, R_b) (N)): both ≥ 0 for a contact that pushes."""
    return float(st.pressure(np.linspace(st.s_a, st.s_b, samples)).min()), float(min(st.R_a, st.R_b))


def line_plans(guesses, obstacles, shape_at, beam, wrench, point_loads, distributed):
    """The :class:`LinePlan` of each line-contact run of the detection, or None where one cannot be refined
    here (a pin, a member whose EI or κ0 varies along it)."""
    if not guesses:
        return []
    if not uniform_section(beam) or any(not obstacles[g.obstacle].smooth for g in guesses):
        return None
    return [LinePlan(g.obstacle, obstacles[g.obstacle], g, shape_at, beam, wrench, point_loads, distributed)
            for g in guesses]


def line_states(plans, u, wrench, loads) -> list:
    """The :class:`LineState` of each plan at its slice of ``u``, from the tip backwards (each sees the point
    loads and reactions beyond it), in the plans' order."""
    offsets = np.cumsum([0] + [p.size for p in plans])
    states, later, loads = [None] * len(plans), [], list(loads)
    for k in sorted(range(len(plans)), key=lambda i: -plans[i].u0[0]):
        st = plans[k].state(u[offsets[k]:offsets[k + 1]], wrench, loads, later)
        states[k] = st
        later.append(st)
        loads += st.point_loads
    return states


def line_summary(plan: LinePlan, st: LineState) -> dict:
    """The reported quantities of a solved line contact: interval, end forces and resultant (N), distribution."""
    nu = plan.normal([st.s_a, st.s_b], st.s_a, st.psi_a)
    ends = (st.R_a * nu[0], st.R_b * nu[1])
    return {"interval": (st.s_a, st.s_b), "end_forces": ends, "distribution": st.distribution,
            "force": ends[0] + ends[1] + st.reaction.total()}
