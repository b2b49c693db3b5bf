"""Algorithm 1: the coupled PRB fit of Eq. (8) as one IPOPT NLP, the paper's baseline.

:func:`fit_prb_coupled` fits the joint arc lengths σ, the stiffness k and every load's joint angles
φ^q at once, minimising E_f* + weight·E_x* (:mod:`prbcas.planar.fit.coupled_terms`). The no-load chain is
the chords of the unloaded centreline between the joints, in closed form (the reduced NLP of
:mod:`prbcas.planar.fit.coupled_nlp`); the paper's form, with φ^0 and l as unknowns tied to σ by nonlinear
equalities, stays reachable as ``formulation="full"`` (:mod:`prbcas.planar.fit.coupled_full`).

Budget and outcome. The budget is IPOPT's iteration count (``max_iter``), never wall-clock time by
default, so the same call gives the same status on any machine; the same inputs give the same model
bits (IPOPT and MUMPS are deterministic on one thread). ``model.info["converged"]`` is True only
when IPOPT met its own tolerance (``Solve_Succeeded``), not its acceptable level.
"""

from __future__ import annotations

import numbers
import time

import numpy as np

from ...core.status import Status
from .. import BatchSolution, Beam, Mesh
from ..chain import PRBModel
from ..solve import solution_for
from .coupled_full import FullCoupledNLP
from .coupled_nlp import HESSIANS, L_MIN_REL, CoupledNLP
from .coupled_terms import load_terms, objectives, torque_scale
from .decoupled import fit_prb
from .joints import check_dof, inverse_kinematics

__all__ = ["fit_prb_coupled", "objectives", "load_terms", "torque_scale", "STARTS", "FORMULATIONS",
           "DEFAULT_REGULARIZATION"]

STARTS = ("unloaded", "equilibrium", "decoupled")
#: ρ of the log-stiffness pull (see :func:`fit_prb_coupled`).
DEFAULT_REGULARIZATION = 1e-8
FORMULATIONS = ("reduced", "full")


def _check_weight(weight) -> float:
    if isinstance(weight, bool) or not isinstance(weight, numbers.Real) or not np.isfinite(weight) or weight <= 0:
        raise ValueError(f"weight must be a positive finite number (the price of E_x* in E_f* units), got {weight!r}")
    return float(weight)


def _check_positive(value, name, allow_none=True, allow_zero=False):
    if value is None and allow_none:
        return None
    if (isinstance(value, bool) or not isinstance(value, numbers.Real) or not np.isfinite(value)
            or value < 0 or (value == 0 and not allow_zero)):
        raise ValueError(f"{name} must be a {'non-negative' if allow_zero else 'positive'} number, got {value!r}")
    return float(value)


def _check_choice(value, name, choices):
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
    return value


def _start_point(nlp: CoupledNLP, beam: Beam, sol: BatchSolution, start: str):
    """x0 of the reduced NLP: the equal-arc chain (σ_i = i·S/n) with the stiffness and φ^q of ``start``."""
    n, S = nlp.n, nlp.S
    sigma = np.linspace(0.0, S, n + 1)[1:]
    if start == "decoupled":
        # Algorithm 2's stiffness and its IK of the deformed shapes at the same arc lengths.
        k = fit_prb(beam, dof=n, solution=sol).stiffness
        s = np.concatenate([[0.0], sigma])
        Phi = inverse_kinematics(sol.shape(s))  # x, y, θ: chords on the tangent's branch
        return nlp.pack(Phi, sigma, k), 0
    k = nlp.k_ref * np.exp(nlp.u_ref)  # EI_i / l_i
    phi0, l, offset = (np.asarray(v).ravel() for v in nlp.geometry(sigma / S))
    Phi = np.repeat(phi0[None, :], nlp.N, axis=0)
    n_failed = 0
    if start == "equilibrium":
        eq = PRBModel(l, k, phi0, float(offset[0])).equilibrium(nlp.W)
        good = eq.success & eq.stable
        Phi = np.where(good[:, None], eq.phi, Phi)
        n_failed = int((~good).sum())
    return nlp.pack(Phi, sigma, k), n_failed


def _kkt_error(stats: dict) -> float:
    """IPOPT's last primal and dual infeasibility (its scaled measures), the larger of the two."""
    it = stats.get("iterations") or {}
    vals = [it[key][-1] for key in ("inf_pr", "inf_du") if it.get(key)]
    return float(max(vals)) if vals else float("nan")


def _model(nlp, xs, weight, stats, extra) -> tuple[PRBModel, np.ndarray]:
    return_status = str(stats.get("return_status", "unknown"))
    converged = return_status == "Solve_Succeeded"
    status = Status.from_ipopt(return_status)
    if not np.isfinite(xs).all():
        raise RuntimeError(f"IPOPT returned a non-finite iterate ({return_status}); no model can be built")
    Phi, sigma, k, phi0, l, offset = nlp.unpack(xs)
    provisional = PRBModel(l, k, phi0, offset)
    obj = objectives(provisional, Phi, nlp.W, nlp.tips, nlp.S, nlp.tau_ref)
    centre_err = float(np.linalg.norm(provisional.joints(phi0)[2:] - nlp.sol.unloaded.shape(sigma)[:, :2],
                                      axis=1).max())
    k_max = nlp.k_max_rel * nlp.k_ref
    info = {
        "method": "coupled (Algorithm 1)",
        "status": status.value,
        "converged": converged,
        "return_status": return_status,
        "kkt_error": _kkt_error(stats),
        "iterations": int(stats.get("iter_count", -1)),
        "weight": float(weight),
        "objective_unregularised": obj["E_f_scaled"] + weight * obj["E_x_scaled"],
        **obj,
        **extra,
        "n_unknowns": int(nlp.nx),
        "n_loads": int(nlp.N),
        "tau_ref": nlp.tau_ref,
        "joint_arc_lengths": sigma.tolist(),
        "centreline_violation": centre_err,
        "k_max": k_max,
        "k_at_upper_bound": (np.flatnonzero(k >= (1 - 1e-6) * k_max) + 1).tolist(),
    }
    if isinstance(nlp, CoupledNLP):
        info["u_ref"] = nlp.u_ref.tolist()
    else:
        info["l_at_lower_bound"] = (np.flatnonzero(l <= (1 + 1e-6) * L_MIN_REL * nlp.l_ref) + 1).tolist()
    return PRBModel(l, k, phi0, offset, info=info), Phi


def fit_prb_coupled(beam: Beam, loads=None, dof: int = 3, *, start: str = "unloaded", hessian: str = "exact",
                    max_iter: int = 3000, weight=1.0, regularization: float | None = None,
                    solution: BatchSolution | None = None, mesh: Mesh | None = None, k_max: float | None = None,
                    tol: float = 1e-8, max_wall_time: float | None = None, ipopt_options: dict | None = None,
                    formulation: str = "reduced", full_output: bool = False):
    """Fit an n-DoF PRB model by the coupled method (Algorithm 1, Eq. 8): one IPOPT NLP.

    Parameters
    ----------
    beam : Beam
    loads : LoadSet or array_like (N, 3)
        The loading conditions w^q; may be omitted when ``solution`` is given.
    dof : int
        DoF n (>= 1).
    start : {"unloaded", "equilibrium", "decoupled"}
        Starting point. All start from segment ends at equal arc lengths σ_i = i·S/n on the unloaded
        centreline. ``"unloaded"``: k_i = EI_i/l_i and φ^q = φ^0 for every load. ``"equilibrium"``:
        the same chain, φ^q its equilibrium under w^q. ``"decoupled"``: Algorithm 2's model
        (:func:`prbcas.fit_prb`, its k and its IK φ^q of the deformed shapes at those arc lengths;
        its segments become the chords between them) — Algorithm 1 as a refinement of Algorithm 2.
        The full formulation accepts the first two.
    hessian : {"exact", "gauss-newton"}
        Exact Hessian of the Lagrangian, or 2·JᵀJ of the per-load residuals (reduced form only).
    max_iter : int
        IPOPT's iteration budget per solve (the only budget used by default).
    weight : float or sequence of float
        Price of E_x* in units of E_f*. A sequence solves the same NLP (built once) for each weight,
        each from the last converged solution, and returns one model per weight (a trade-off sweep).
    regularization : float, optional
        ρ >= 0: adds ρ·mean((log k − log k^ref)²), k^ref_i = EI_i/l_i, which makes the flat optimum
        unique (:mod:`prbcas.planar.fit.coupled_nlp`). Default :data:`DEFAULT_REGULARIZATION` (1e-8) for the
        reduced form, 0 for the full one; 0 is the paper's problem. For n > 3 on nearly linear load
        sets that problem has a flat valley of optima (the loads identify little more than the 3×3
        tip compliance), in which IPOPT creeps and stops at its acceptable level; 1e-8 weighs the
        valley without visibly moving the fit (measured: CTR, n = 5, N = 100, E_x* 1.9e-10 with it
        against 1.5e-11 without, both far below Algorithm 2's 5.7e-6).
    solution : BatchSolution, optional
        Precomputed continuum solutions of ``beam`` under ``loads``. Loads whose continuum solve
        failed are left out (``info["n_failed"]``).
    mesh : Mesh, optional
        Collocation mesh for the continuum solves when ``solution`` is not given.
    k_max : float, optional
        Upper bound of every k_i (N·mm/rad); default K_MAX_REL·k_ref, k_ref = n·mean(EI)/S.
    tol : float
        IPOPT ``tol`` (its default 1e-8). The reduced form hands IPOPT the objective divided by its
        data scale (:attr:`CoupledNLP.objective_scale`, the mean squared relative tip deflection), so
        the tolerance is relative to the deflections being fitted.
    max_wall_time : float, optional
        IPOPT wall-clock limit (s); off by default (the outcome would depend on the machine).
    ipopt_options : dict, optional
        Extra IPOPT options (without the ``ipopt.`` prefix), applied last.
    formulation : {"reduced", "full"}
        The reduced NLP (default) or the paper's full one (reference; exact Hessian only).
    full_output : bool
        Also return a dict with the per-load ``phi`` (N×n; a list for a weight sequence), the
        ``wrenches`` and continuum ``tips`` used, and IPOPT's ``stats``.

    Returns
    -------
    PRBModel or list of PRBModel (or with a dict, see ``full_output``)
        ``model.info`` holds ``status`` (a :class:`prbcas.Status` value), ``converged`` (IPOPT's own
        tolerance met), ``return_status`` (IPOPT's), ``kkt_error`` (IPOPT's last scaled primal/dual
        infeasibility), ``objective`` (IPOPT's final value, regularisation included),
        ``objective_unregularised``, ``iterations``, ``wall_time_s`` (build + solve), ``E_f``, ``E_x``,
        ``E_f_scaled``, ``E_x_scaled``, ``joint_arc_lengths`` (σ, mm), ``centreline_violation`` (mm,
        on the continuum solution), ``k_at_upper_bound`` (1-based), ``start``, ``hessian``,
        ``formulation``, ``regularization``, ``weight``, ``n_unknowns``, ``n_loads``, ``n_failed``.

    Raises
    ------
    ValueError
        For a bad dof, weight, start, hessian, formulation, bound or budget, loads that are all zero,
        or continuum solves that all failed.
    """
    t_start = time.perf_counter()
    n = check_dof(dof)
    many = isinstance(weight, (list, tuple, np.ndarray))
    weights = [_check_weight(w) for w in (weight if many else [weight])]
    if not weights:
        raise ValueError("weight must be a positive number or a non-empty sequence of them")
    _check_choice(start, "start", STARTS)
    _check_choice(hessian, "hessian", HESSIANS)
    _check_choice(formulation, "formulation", FORMULATIONS)
    if regularization is None:
        regularization = DEFAULT_REGULARIZATION if formulation == "reduced" else 0.0
    regularization = _check_positive(regularization, "regularization", allow_none=False, allow_zero=True)
    if formulation == "full" and (start == "decoupled" or hessian != "exact" or regularization):
        raise ValueError("formulation='full' supports start 'unloaded' or 'equilibrium', the exact Hessian and "
                         "no regularization")
    max_wall_time = _check_positive(max_wall_time, "max_wall_time")
    k_max = _check_positive(k_max, "k_max")
    if isinstance(max_iter, bool) or not isinstance(max_iter, numbers.Integral) or max_iter < 0:
        raise ValueError(f"max_iter must be an integer >= 0, got {max_iter!r}")
    tol = _check_positive(tol, "tol", allow_none=False)
    sol = solution_for(beam, loads, solution, mesh)
    if not sol.success.any():
        raise ValueError(f"all {len(sol)} continuum solves failed; nothing to fit")
    n_failed = sol.n_failed
    good = sol.converged() if n_failed else sol

    if formulation == "reduced":
        nlp = CoupledNLP(beam, good, n, k_max=k_max, regularization=regularization, hessian=hessian)
        x0, n_start_failed = _start_point(nlp, beam, good, start)
    else:
        nlp = FullCoupledNLP(beam, good, n, start, k_max)
        x0, n_start_failed = nlp.x0, nlp.n_eq_failed
    solver = nlp.solver(tol, max_iter, max_wall_time, ipopt_options)
    setup_time = time.perf_counter() - t_start
    models, phis, all_stats = [], [], []
    for i, w in enumerate(weights):
        t0 = time.perf_counter()
        res = solver(x0=x0, p=w, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)
        stats = solver.stats()
        solve_time = time.perf_counter() - t0
        xs = np.asarray(res["x"]).ravel()
        extra = {"objective": float(res["f"]), "objective_start": float(nlp.objective(x0, w)),
                 "wall_time_s": (setup_time if i == 0 else 0.0) + solve_time, "build_time_s": setup_time,
                 "solve_time_s": solve_time, "max_iter": int(max_iter), "max_wall_time": max_wall_time,
                 "n_failed": int(n_failed), "start": start if i == 0 else "previous weight",
                 "n_start_equilibrium_failed": n_start_failed, "hessian": hessian, "formulation": formulation,
                 "regularization": regularization}
        model, Phi = _model(nlp, xs, w, stats, extra)
        models.append(model)
        phis.append(Phi)
        all_stats.append(stats)
        if model.info["converged"]:  # warm-start the next weight from a converged point only
            x0 = xs
    out = models if many else models[0]
    if full_output:
        return out, {"phi": phis if many else phis[0], "wrenches": nlp.W, "tips": nlp.tips,
                     "stats": all_stats if many else all_stats[0]}
    return out
