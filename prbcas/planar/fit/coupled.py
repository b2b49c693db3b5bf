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

import time

import numpy as np

from ...core.status import Status
from .. import BatchSolution, Beam, Mesh
from ..chain import PRBModel
from ..solve import solution_for
from .coupled_full import FullCoupledNLP
from .coupled_nlp import L_MIN_REL, CoupledNLP
from .coupled_options import DEFAULT_REGULARIZATION, FORMULATIONS, HESSIANS, STARTS, CoupledOptions
from .coupled_terms import load_terms, objectives, torque_scale
from .decoupled import fit_prb
from .joints import check_dof, inverse_kinematics

__all__ = ["fit_prb_coupled", "CoupledOptions", "objectives", "load_terms", "torque_scale", "STARTS",
           "FORMULATIONS", "HESSIANS", "DEFAULT_REGULARIZATION"]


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


def fit_prb_coupled(beam: Beam, loads=None, dof: int = 3, *, options: CoupledOptions | None = None,
                    start: str | None = None, hessian: str | None = None, max_iter: int | None = None, weight=None,
                    regularization: float | None = None, solution: BatchSolution | None = None,
                    mesh: Mesh | None = None, k_max: float | None = None, tol: float | None = None,
                    max_wall_time: float | None = None, ipopt_options: dict | None = None,
                    formulation: str | None = None, full_output: bool = False):
    """Fit an n-DoF PRB model by the coupled method (Algorithm 1, Eq. 8): one IPOPT NLP.

    Parameters
    ----------
    beam : Beam
    loads : LoadSet or array_like (N, 3)
        The loading conditions w^q; may be omitted when ``solution`` is given.
    dof : int
        DoF n (>= 1).
    options : CoupledOptions, optional
        Start, Hessian, formulation, weight(s), regularisation, stiffness bound and IPOPT's budget
        and tolerance (:class:`~prbcas.planar.fit.coupled_options.CoupledOptions`, whose defaults
        apply when omitted).
    start, hessian, max_iter, weight, regularization, k_max, tol, max_wall_time, ipopt_options, formulation
        The fields of :class:`~prbcas.planar.fit.coupled_options.CoupledOptions` of those names, which
        they override when given (not None). ``weight`` may be a sequence: the same NLP (built once)
        is solved for each weight, each from the last converged solution, and one model is returned
        per weight (a trade-off sweep).
    solution : BatchSolution, optional
        Precomputed continuum solutions of ``beam`` under ``loads``. Loads whose continuum solve
        failed are left out (``info["n_failed"]``).
    mesh : Mesh, optional
        Collocation mesh for the continuum solves when ``solution`` is not given.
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
    if options is not None and not isinstance(options, CoupledOptions):
        raise ValueError(f"options must be a CoupledOptions, got {type(options).__name__}")
    opts = (options or CoupledOptions()).with_overrides(
        start=start, hessian=hessian, max_iter=max_iter, weight=weight, regularization=regularization, k_max=k_max,
        tol=tol, max_wall_time=max_wall_time, ipopt_options=ipopt_options, formulation=formulation)
    refuse_loads_along(loads if solution is None else solution.loads)
    sol = solution_for(beam, loads, solution, mesh)
    if not sol.success.any():
        raise ValueError(f"all {len(sol)} continuum solves failed; nothing to fit")
    n_failed = sol.n_failed
    good = sol.converged() if n_failed else sol
    nlp, x0, n_start_failed = _nlp_and_start(beam, good, n, opts)
    solver = nlp.solver(opts.tol, opts.max_iter, opts.max_wall_time, opts.ipopt_options)
    setup_time = time.perf_counter() - t_start
    models, phis, all_stats = _solve_weights(nlp, solver, x0, opts, setup_time, int(n_failed), n_start_failed)
    out = models if opts.many else models[0]
    if full_output:
        return out, {"phi": phis if opts.many else phis[0], "wrenches": nlp.W, "tips": nlp.tips,
                     "stats": all_stats if opts.many else all_stats[0]}
    return out


def refuse_loads_along(loads) -> None:
    """ValueError for a load set with point loads or a distributed force: Algorithm 1 does not fit those.

    Its NLP moves the joints' arc lengths σ, so the chain point where a load along the member acts (the
    same fraction of the link holding its arc, :mod:`prbcas.planar.chain.member_loads`) would move with σ,
    and the torque terms of Eq. (8) (:mod:`.coupled_terms`) hold the tip wrench only.
    """
    along = getattr(loads, "along", None)
    if along is not None and not along.is_empty:
        raise ValueError("fit_prb_coupled (Algorithm 1) takes tip loads only: its joints move along the member "
                         "during the fit, and the torques of point loads and distributed forces (which act at "
                         "the chain points of their arcs) are not in its NLP; use fit_prb (Algorithm 2), which "
                         "fits them")


def _solve_weights(nlp, solver, x0, opts: CoupledOptions, setup_time: float, n_failed: int, n_start_failed: int):
    """(models, per-load angles Φ, IPOPT stats), one per weight of ``opts``, each solve from the last
    converged solution (the start ``x0`` until one converges)."""
    models, phis, all_stats = [], [], []
    for i, w in enumerate(opts.weights):
        t0 = time.perf_counter()
        res = solver(x0=x0, p=w, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)
        stats = solver.stats()
        solve_time = time.perf_counter() - t0
        xs = np.asarray(res["x"]).ravel()
        extra = {"objective": float(res["f"]), "objective_start": float(nlp.objective(x0, w)),
                 "wall_time_s": (setup_time if i == 0 else 0.0) + solve_time, "build_time_s": setup_time,
                 "solve_time_s": solve_time, "max_iter": int(opts.max_iter), "max_wall_time": opts.max_wall_time,
                 "n_failed": n_failed, "start": opts.start if i == 0 else "previous weight",
                 "n_start_equilibrium_failed": n_start_failed, "hessian": opts.hessian,
                 "formulation": opts.formulation, "regularization": opts.rho}
        model, Phi = _model(nlp, xs, w, stats, extra)
        models.append(model)
        phis.append(Phi)
        all_stats.append(stats)
        if model.info["converged"]:  # warm-start the next weight from a converged point only
            x0 = xs
    return models, phis, all_stats


def _nlp_and_start(beam: Beam, good: BatchSolution, n: int, opts: CoupledOptions):
    """(NLP of ``opts.formulation``, its start x0, how many start equilibria failed)."""
    if opts.formulation == "reduced":
        nlp = CoupledNLP(beam, good, n, k_max=opts.k_max, regularization=opts.rho, hessian=opts.hessian)
        x0, n_start_failed = _start_point(nlp, beam, good, opts.start)
        return nlp, x0, n_start_failed
    nlp = FullCoupledNLP(beam, good, n, opts.start, opts.k_max)
    return nlp, nlp.x0, nlp.n_eq_failed
