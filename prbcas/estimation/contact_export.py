"""The frozen PRB contact-force estimator: one CasADi Function (and C code) per marker layout.

The function ``NAME(y) → (arcs, forces, tip, step, converged, cost)`` takes the marker coordinates
y = [x_1..x_m, y_1..y_m] (mm) at fixed arcs and returns k contact arcs (mm, increasing), their
forces (k × 2 as [f_1x, f_1y, f_2x, …], N), the tip wrench when estimated (``tip="free"``), the
largest undamped Gauss-Newton step left at the estimate in natural scales (S for an arc, k̄/L² for a
force, k̄/L for a moment: a small ``step`` means a stationary point), ``converged`` (1 when ``step``
<= :data:`STEP_TOL` and the chain's equilibrium residual is at rounding level, else 0) and the
whitened |r|². It is the fit of :class:`.contact_prb.ChainContactProblem` written out branch-free:

* The chain point of arc s is p(s) = (min(s, l_0), 0) + Σ_i clip((s − e_i)/l_i, 0, 1)·l_i·(cos Φ_i,
  sin Φ_i) (e_i the start arc of link i): the point of :mod:`.contact_prb` on the link holding s, as
  one continuous expression of s. The equilibrium is ∇V(φ) = 0 with V = ½ Σ K_i(φ_i − φ0_i)² − F·p_tip
  − m·Φ_n − Σ_c f_c·p(s_c) (the torques J_tipᵀw + Σ J_cᵀf_c of Eq. 7 for dead loads), solved by
  :data:`INNER` Newton steps (each at most 0.5 rad) per trial from the last state.
* Starts: every k-subset of :data:`.contact_fit.START_FRACTIONS`·S, the forces (and tip) by the same
  ridge-limited linear fit at the unloaded chain as :func:`.contact_fit.starts`. Every start is refined
  by :data:`ITERATIONS` Levenberg-Marquardt iterations in natural scales with the exact Jacobian
  dŷ/dθ = J_p (∇²V)⁻¹(−∂∇V/∂θ): a trial is accepted (branch-free, by ``if_else``) when its residual
  does not grow and its equilibrium residual is small, the damping then divided by 3, else
  multiplied by 10. The start of least residual is the estimate.

What the frozen function does not do that :func:`prbcas.estimate_contact_forces` does: no rule of
:mod:`.prior` (the maximum-likelihood point only: no covariance, no MAP estimate when the data leave
an unknown unresolved, where the two then differ); a fixed number of iterations from every start (no
early stop at a residual the noise explains, no halving of a start that does not solve, no check that
the equilibrium is stable); arcs only clipped into [GAP·S, S − GAP·S] during the fit (not kept ordered
and apart: on a chain two contacts may pass each other) and sorted at the end; markers with known
arcs only (no re-projection of unknown arcs, no curvatures, no distributed load), as the Python
``method="prb"``.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import casadi as ca
import numpy as np

from .contact_fit import START_FRACTIONS, TRUST
from .contact_problem import GAP
from .prior import LOAD_RANGE_SCALE

#: Levenberg-Marquardt iterations per start, Newton steps on the equilibrium per trial.
ITERATIONS, INNER = 40, 4
#: ``converged`` when the undamped Gauss-Newton step left is below this in natural scales.
STEP_TOL = 1e-6

_OUTPUTS = ["arcs", "forces", "tip", "step", "converged", "cost"]


def _chain_point(model, phi, s):
    """The chain point of arc s (SX), as in :mod:`.contact_prb` (module notes)."""
    Phi = ca.cumsum(phi)
    start = model.base_length + np.r_[0.0, np.cumsum(model.lengths)[:-1]]
    x, y = ca.fmin(s, model.base_length), 0
    for i, li in enumerate(model.lengths):
        t = ca.fmin(ca.fmax((s - start[i]) / li, 0), 1)
        x += t * li * ca.cos(Phi[i])
        y += t * li * ca.sin(Phi[i])
    return x, y


def _symbolic(model, point_s, k: int, tip_free: bool, tip_known):
    """SX Functions: eq(φ, θ) → (∇V, ∇²V, ∂∇V/∂θ) and obs(φ) → (ŷ, ∂ŷ/∂φ)."""
    n = model.dof
    phi = ca.SX.sym("phi", n)
    theta = ca.SX.sym("theta", 3 * k + (3 if tip_free else 0))
    tip = theta[3 * k:3 * k + 3] if tip_free else ca.DM(tip_known)
    K, phi0 = ca.DM(model.stiffness), ca.DM(model.phi0)
    S_chain = model.base_length + float(np.sum(model.lengths))
    xt, yt = _chain_point(model, phi, S_chain)
    V = 0.5 * ca.dot(K, (phi - phi0) ** 2) - tip[0] * xt - tip[1] * yt - tip[2] * ca.sum1(phi)
    for c in range(k):
        xc, yc = _chain_point(model, phi, theta[c])
        V -= theta[k + 2 * c] * xc + theta[k + 2 * c + 1] * yc
    g = ca.gradient(V, phi)
    eq = ca.Function("contact_eq", [phi, theta], [g, ca.jacobian(g, phi), ca.jacobian(g, theta)])
    pts = [_chain_point(model, phi, float(si)) for si in point_s]
    yhat = ca.vertcat(*[p[0] for p in pts], *[p[1] for p in pts])
    obs = ca.Function("contact_obs", [phi], [yhat, ca.jacobian(yhat, phi)])
    return eq, obs


class _Fit:
    """The MX pieces of the branch-free fit for one layout (module notes)."""

    def __init__(self, model, point_s, sigma, k, tip_free, tip_known):
        from .prb import wrench_scales_of_chain

        self.model, self.k, self.tip_free = model, k, tip_free
        self.S = model.total_length
        sc = wrench_scales_of_chain(model)
        self.D = np.r_[np.full(k, self.S), np.tile(sc[:2], k), sc if tip_free else []]
        self.sig = ca.DM(np.r_[sigma, sigma])
        self.eq, self.obs = _symbolic(model, point_s, k, tip_free, tip_known)
        self.gtol = 1e-9 * float(np.max(model.stiffness))

    def newton(self, phi, theta, steps=INNER):
        for _ in range(steps):
            g, H, _ = self.eq(phi, theta)
            d = ca.solve(H, g, "qr")
            phi = phi - d * ca.fmin(1, 0.5 / ca.fmax(ca.norm_inf(d), 1e-300))
        return phi

    def linearise(self, phi, theta, y):
        """(r, J·D, |∇V|∞): whitened residual, Jacobian of ŷ/σ over θ in natural scales, equilibrium residual."""
        g, H, Gt = self.eq(phi, theta)
        yhat, Jp = self.obs(phi)
        r = (y - yhat) / self.sig
        J = ca.mtimes(Jp, ca.solve(H, -Gt, "qr")) / ca.repmat(self.sig, 1, self.D.size)
        return r, ca.mtimes(J, ca.diag(ca.DM(self.D))), ca.norm_inf(g)

    def clip(self, theta):
        k, gap = self.k, GAP * self.S
        arcs = ca.fmin(ca.fmax(theta[:k], gap), self.S - gap)
        return ca.vertcat(arcs, theta[k:])

    def step_function(self):
        """One Levenberg-Marquardt iteration as an MX Function (φ, θ, λ, y) → (φ, θ, λ)."""
        nt, m2 = self.D.size, self.sig.numel()
        phi, theta = ca.MX.sym("phi", self.model.dof), ca.MX.sym("theta", nt)
        lam, y = ca.MX.sym("lam"), ca.MX.sym("y", m2)
        r, Js, _ = self.linearise(phi, theta, y)
        A = ca.mtimes(Js.T, Js)
        dA = ca.fmax(ca.diag(A), 1e-12 * ca.fmax(ca.trace(A), 1e-300))
        step = ca.solve(A + lam * ca.diag(dA), ca.mtimes(Js.T, r), "qr")
        theta_t = self.clip(theta + step * ca.DM(self.D))
        phi_t = self.newton(phi, theta_t)
        r_t, _, g_t = self.linearise(phi_t, theta_t, y)
        cost, cost_t = ca.dot(r, r), ca.dot(r_t, r_t)
        ok = ca.logic_and(cost_t <= cost * (1 + 1e-13) + 1e-300, g_t <= self.gtol)
        out = [ca.if_else(ok, phi_t, phi), ca.if_else(ok, theta_t, theta),
               ca.if_else(ok, ca.fmax(lam / 3, 1e-12), lam * 10)]
        return ca.Function("contact_lm_step", [phi, theta, lam, y], out)

    def start(self, arcs, y):
        """θ0 of a start: the arcs, the ridge-limited linear fit of the loads at the unloaded chain."""
        k, nt = self.k, self.D.size
        theta = ca.vertcat(ca.DM(arcs), ca.DM.zeros(nt - k))
        phi = self.newton(ca.DM(self.model.phi0), theta, 2 * INNER)
        r, Js, _ = self.linearise(phi, theta, y)
        Jf = Js[:, k:]
        A = ca.mtimes(Jf.T, Jf) + ca.DM.eye(nt - k) / LOAD_RANGE_SCALE**2
        step = ca.solve(A, ca.mtimes(Jf.T, r), "qr")
        step = step * ca.fmin(1, TRUST / ca.fmax(ca.norm_inf(step), 1e-300)) * ca.DM(self.D[k:])
        theta = ca.vertcat(ca.DM(arcs), step)
        return self.newton(phi, theta, 2 * INNER), theta


def _sorted(k, theta):
    """θ with the contacts (arc, fx, fy) sorted by arc: compare-and-swap passes with if_else."""
    arcs = [theta[c] for c in range(k)]
    forces = [theta[k + 2 * c:k + 2 * c + 2] for c in range(k)]
    for _ in range(k):
        for c in range(k - 1):
            swap = arcs[c] > arcs[c + 1]
            a0, a1 = ca.if_else(swap, arcs[c + 1], arcs[c]), ca.if_else(swap, arcs[c], arcs[c + 1])
            f0, f1 = ca.if_else(swap, forces[c + 1], forces[c]), ca.if_else(swap, forces[c], forces[c + 1])
            arcs[c], arcs[c + 1], forces[c], forces[c + 1] = a0, a1, f0, f1
    return ca.vertcat(*arcs), ca.vertcat(*forces) if k else ca.DM.zeros(0)


def contact_function(model, point_s, sigma=None, contacts: int = 1, tip="unloaded",
                     name: str = "prb_contact_estimator") -> ca.Function:
    """The frozen estimator (module notes) as a CasADi Function y (2m) → (arcs, forces, tip, step, converged, cost)."""
    point_s, sig, k, tip_free, tip_known = _check(model, point_s, sigma, contacts, tip)
    fit = _Fit(model, point_s, sig, k, tip_free, tip_known)
    lm = fit.step_function()
    y = ca.MX.sym("y", 2 * point_s.size)
    best = None
    for sub in itertools.combinations(START_FRACTIONS, k):
        phi, theta = fit.start(np.array(sub) * fit.S, y)
        lam = ca.MX(1e-3)
        for _ in range(ITERATIONS):
            phi, theta, lam = lm(phi, theta, lam, y)
        phi = fit.newton(phi, theta)
        r, Js, g = fit.linearise(phi, theta, y)
        cost = ca.dot(r, r)
        if best is None:
            best = [phi, theta, cost, Js, r, g]
        else:
            better = cost < best[2]
            best = [ca.if_else(better, a, b) for a, b in zip([phi, theta, cost, Js, r, g], best)]
    phi, theta, cost, Js, r, g = best
    full = ca.solve(ca.mtimes(Js.T, Js), ca.mtimes(Js.T, r), "qr")  # the undamped Gauss-Newton step left
    step = ca.norm_inf(full)
    converged = ca.logic_and(step <= STEP_TOL, g <= fit.gtol)
    arcs, forces = _sorted(k, theta)
    tip_out = theta[3 * k:3 * k + 3] if tip_free else ca.DM(tip_known)
    return ca.Function(name, [y], [arcs, forces, tip_out, step, converged, cost], ["y"], _OUTPUTS)


def export_contact_estimator(model, point_s, out_dir, contacts: int = 1, sigma=None, tip="unloaded",
                             name: str = "prb_contact_estimator") -> dict:
    """Write the frozen PRB contact-force estimator of a marker layout as ``NAME.casadi`` and C ``NAME.c``/``.h``.

    Parameters
    ----------
    model : PRBModel
        The fitted chain (as ``estimate_contact_forces(method="prb", model=...)`` takes it).
    point_s : array_like (m,)
        Arc lengths of the markers (mm).
    out_dir : path
    contacts : int
        Number k of contacts (1 … 4).
    sigma : float or array_like (m,), optional
        Marker noise (mm): weights of the least squares (None: equal weights).
    tip : "unloaded", "free" or array_like (3,)
        As :func:`prbcas.estimate_contact_forces`.
    name : str
        A C identifier.

    Returns
    -------
    dict
        Paths written: ``casadi``, ``c``, ``h``.

    Notes
    -----
    ``NAME(y) → (arcs, forces, tip, step, converged, cost)``, see :mod:`.contact_export` for what
    each output is and what the frozen function cannot do that the Python estimator does.
    """
    from ..io.c_solve import mark_unused_parameters

    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"name must be a C identifier, got {name!r}")
    f = contact_function(model, point_s, sigma, contacts, tip, name)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"casadi": out / f"{name}.casadi", "c": out / f"{name}.c", "h": out / f"{name}.h"}
    f.save(str(paths["casadi"]))
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": True})
    gen.add(f)
    gen.generate(str(out) + "/")
    paths["c"].write_text(mark_unused_parameters(paths["c"].read_text()))
    return {key: str(v) for key, v in paths.items()}


def _check(model, point_s, sigma, contacts, tip):
    from ..planar.chain import PRBModel
    from .contact_forces import MAX_CONTACTS, check_contacts, check_tip
    from .observations import as_array

    if not isinstance(model, PRBModel):
        raise ValueError("export_contact_estimator needs a fitted prbcas.PRBModel as model")
    s = as_array(point_s, "point_s", "marker arcs (mm)").ravel()
    if s.size == 0 or (s < 0).any() or (s > model.total_length).any():
        raise ValueError(f"point_s must be marker arcs in [0, {model.total_length:g}] mm")
    k = check_contacts(contacts)
    tip_free, tip_known = check_tip(tip)
    if 2 * s.size < 3 * k + (3 if tip_free else 0):
        raise ValueError(f"{s.size} markers carry {2 * s.size} values, fewer than the {3 * k} unknowns of {k} "
                         f"contact(s) (at most {MAX_CONTACTS})")
    if sigma is None:
        sig = np.ones(s.size)
    else:
        sig = np.broadcast_to(as_array(sigma, "sigma", "marker noise (mm)").ravel(), s.shape).astype(float)
        if not (np.isfinite(sig).all() and (sig > 0).all()):
            raise ValueError("sigma must be positive and finite")
    return s, sig, k, tip_free, tip_known
