"""The normalised errors of Eq. (16) of a PRB model against the continuum model.

Definitions (all in percent, means over the loads that are *used*, see "Left-out loads"):

* e_x = mean |x_t − x̂_n| / S,  e_y = mean |y_t − ŷ_n| / S, where (x̂_n, ŷ_n) is the tip of the
  chain's *forward equilibrium* under w^q (K(φ − φ0) = J(φ)ᵀw, solved from the continuum IK as the
  guess), and (x_t, y_t) the continuum tip. The same for every ``wrench_estimate``.
* e_θ = mean |θ_t − θ̂_{n+1}| / θ_ref. The paper divides by θ_t^0, the no-load tip angle, which is
  zero for a straight member. prbcas uses θ_ref = |θ_t^0| when it is non-zero and, for a straight
  member, θ_ref = max_q |θ_t^q|, the largest tip rotation over the load set (``theta_scale`` overrides).
* e_fx, e_fy, e_m = mean |w − ŵ| / max_q |w| per component (``force_normaliser="max"``, Eq. 16) or
  / (max_q w − min_q w) (``"range"``).

Normalisers and "not applicable". The normalisers are returned under ``"normalisers"``: S (mm),
θ_ref (rad), and the force normalisers (N, N, N·mm). A component that never occurs in the loads
(for instance no moment in the load set, max_q |m| = 0) has no normaliser: its error is ``None``
("not applicable", printed "—" by the command line), its normaliser ``None``, and its key is listed
under ``"not_applicable"``; its absolute error (N or N·mm) is still under ``"absolute_errors"``.
Nothing is ever divided by a made-up 1 N·mm. Nor by round-off: a component whose normaliser is at
most :data:`ROUND_OFF_REL` (1e-12) times the largest of the three (the moment's taken over S, so all
three are forces) is the round-off of the others — ``psi = [0, 2π, 3]`` gives max_q |f_y| = f·sin(2π)
≈ 1e-18 N — and is not applicable in the same way.

Taring (``tare=True``, reading "tip" only). A user of a force sensor zeroes it at no load. The
model's unloaded tip p̂(φ0) (Eq. 6; φ0 is its no-load equilibrium) misses the continuum's unloaded
tip p_t^0 by d = p̂(φ0) − p_t^0 (returned as ``tip_offset``; Algorithm 2's 3-DoF CTR chain: about
(0.106, 0.058) mm). Tared, each measured tip pose p_t^q becomes p_t^q + d (x, y and θ alike) before
the tip inverse, so the unloaded continuum tip maps to the model's unloaded tip and reads ŵ = 0. The
position errors e_x, e_y, e_θ are not tared (they compare forward predictions).

Restricting the loads (``only``): a boolean mask over the solution's loads; the loads outside do
not enter at all, as if ``evaluate`` had been given that subset (``n_loads`` counts those that
entered). Comparing methods on the loads every one of them evaluated is then
``only = ok_1 & ok_2 & ...`` from the ``details`` masks of a first pass.

Readings of ŵ (``wrench_estimate``)
-----------------------------------
The paper writes ŵ = J⁻ᵀKΔφ without saying where J and Δφ are taken. :func:`evaluate` offers

* ``"ik"`` (default): J(φ^q) and Δφ^q = φ^q − φ^0 from the continuum IK at the model's joint arc
  lengths (Eq. 10): force from the measured *shape*, the quantities Algorithm 2 fits K with;
  J⁻ᵀ is the inverse for n = 3, the least-squares pseudo-inverse otherwise.
* ``"tip"``: force from the measured *tip pose* alone, the paper's stated use (indirect force
  sensing): the chain's minimum-spring-energy configuration reaching the continuum tip pose
  (x, y, θ), and ŵ its KKT multiplier = J⁺ᵀKΔφ (:mod:`prbcas.planar.chain.tip_ik`, which documents the
  branch). Needs n >= 3.
* ``"ik-jacobian"``: J at the continuum IK, Δφ from the chain's equilibrium under w; it measures
  only the mismatch between the two Jacobians.
* ``"equilibrium"``: J and Δφ both at the chain's equilibrium; K(φ−φ0) = Jᵀw there, so ŵ = w to
  solver precision (a consistency check, ~1e-12 %).

Measured on V-B (6820 loads, ``studies/results/v_b_force_error_readings.md``), 3 DoF,
e_fx / e_fy / e_m in %: paper 0.137 / 0.0168 / 0.595; "ik"/max 24.9 / 14.5 / 3.00; "ik"/range
12.4 / 7.27 / 3.00; "ik-jacobian"/max 0.0174 / 0.0118 / 0.0008; "equilibrium" ≈ 1e-12. None
reproduces Table V.

Loads along the member
----------------------
A load set with point loads or a distributed force (:class:`prbcas.LoadSet`) is evaluated as it is: the
chain's forward equilibrium carries all its loads (:mod:`prbcas.planar.chain.member_loads`), so e_x, e_y,
e_θ compare the two models under the same loads. The force errors read the *tip wrench* with the loads
along the member known (a sensor calibrated for the member's weight, or a known contact): Jᵀŵ = KΔφ −
τ_along(φ), τ_along the joint torques of the point and distributed loads at the φ of the reading, and
e_fx, e_fy, e_m are those of ŵ as above (normalised by the tip wrenches). With a distributed force the
result also has ``e_q``: its *magnitude* read from the deflection, the tip and point loads known, as the
least-squares scale λ̂ of its joint torques τ_q(φ) in KΔφ − τ_tip − τ_points; e_q = mean |λ̂ − 1|·Q / max Q
(percent; Q = ‖∫₀^S q ds‖ the total distributed force of each load, N; ``"range"``: over max Q − min Q),
under ``absolute_errors["q"]`` (N) and ``normalisers["q"]``; ``per_load["q_magnitude_estimate"]`` is
λ̂·Q. ``wrench_estimate="tip"`` is refused for such sets: the tip pose alone cannot tell a tip wrench
from loads along the member.

Left-out loads
--------------
A load is used for the position errors only if its continuum solve converged and the chain's
forward equilibrium is a success *and stable* (an unstable stationary point is not what the model
predicts). The force errors of "ik" use every converged continuum load; those of "tip" leave out
loads whose tip inverse failed; those of "ik-jacobian"/"equilibrium" follow the forward equilibrium.
The counts are in the result (``n_failed_continuum``, ``n_failed_equilibrium`` — failed or
unstable —, ``n_unstable_equilibrium``, ``n_failed_tip``, ``n_used``, ``n_used_force``), and any
non-zero count raises a :class:`LeftOutLoadsWarning`, so that a biased mean cannot pass unnoticed.
"""

from __future__ import annotations

import numbers
import warnings

import numpy as np

from ..core.member_loads import fitted_scale
from . import BatchSolution, Beam, Mesh
from .chain import PRBModel
from .chain.member_loads import chain_arcs, chain_length, load_torques
from .chain.tip_ik import tip_inverse
from .fit.joints import inverse_kinematics, model_joint_arc_lengths
from .solve import solution_for

ERROR_KEYS = ("e_x", "e_y", "e_theta", "e_fx", "e_fy", "e_m")
WRENCH_ESTIMATES = ("ik", "tip", "ik-jacobian", "equilibrium")
FORCE_NORMALISERS = ("max", "range")
#: A wrench component whose normaliser is at most this fraction of the largest one (moments over the
#: member's length S) is round-off of the others, not a load: its error is not applicable (module notes).
ROUND_OFF_REL = 1e-12


class LeftOutLoadsWarning(UserWarning):
    """Some loads were left out of the means of :func:`evaluate` (their count is in the result)."""


def _pos_or_none(value: float) -> float | None:
    return float(value) if value > 0 else None


def _percent(abs_errors: np.ndarray, normaliser: float | None) -> float | None:
    if normaliser is None or abs_errors.size == 0:
        return None
    return float(100.0 * abs_errors.mean() / normaliser)


def evaluate(model: PRBModel, beam: Beam, loads=None, solution: BatchSolution | None = None,
             mesh: Mesh | None = None, theta_scale: float | None = None, details: bool = False,
             wrench_estimate: str = "ik", force_normaliser: str = "max", tare: bool = False,
             only=None) -> dict:
    """Eq. (16) errors of ``model`` against the continuum model of ``beam`` under ``loads``.

    Parameters
    ----------
    model : PRBModel
    beam : Beam
    loads : LoadSet, optional
        Loads to evaluate on (omit when ``solution`` is given).
    solution : BatchSolution, optional
        Precomputed continuum solutions (reused, not re-solved).
    mesh : Mesh, optional
    theta_scale : float, optional
        θ_ref of e_θ (rad); see the module notes for the default.
    details : bool
        Also return per-load arrays under ``"per_load"``.
    wrench_estimate : {"ik", "tip", "ik-jacobian", "equilibrium"}
        Where ŵ = J⁻ᵀKΔφ comes from (module notes): the measured shape (``"ik"``, default), the
        measured tip pose alone (``"tip"``), or the two consistency readings.
    force_normaliser : {"max", "range"}
        Divide the wrench errors by max_q |w| (default, Eq. 16) or by the range max_q w − min_q w.
    tare : bool
        With ``wrench_estimate="tip"`` only: shift each measured tip pose by the model's unloaded
        tip offset before the tip inverse (module notes, "Taring").
    only : array_like of bool (N,), optional
        Evaluate on these loads of the solution only (the others do not enter at all: not in
        ``n_loads``, the means or the normalisers; the same as evaluating on that subset).

    Returns
    -------
    dict
        Plain Python numbers: ``e_x, e_y, e_theta, e_fx, e_fy, e_m`` (percent; ``None`` when not
        applicable or when no load is left to average), ``absolute_errors`` (mm, mm, rad, N, N,
        N·mm), ``normalisers``, ``not_applicable``, ``n_loads``, ``n_used``, ``n_used_force``,
        ``n_failed_continuum``, ``n_failed_equilibrium``, ``n_unstable_equilibrium``, ``n_failed_tip``,
        ``wrench_estimate``, ``force_normaliser``.

    Warns
    -----
    LeftOutLoadsWarning
        When any load is left out of a mean (module notes).
    """
    _check_arguments(model, wrench_estimate, force_normaliser, tare)
    theta_scale = _check_theta_scale(theta_scale)
    sol = solution_for(beam, loads, solution, mesh)
    if model.total_length > beam.length * (1 + 1e-6):
        raise ValueError(f"model length {model.total_length:g} mm exceeds the beam's {beam.length:g} mm")
    keep = _only_mask(only, len(sol))
    n_entered = int(keep.sum())
    good = _select(sol, keep & np.asarray(sol.success, dtype=bool))
    n_fail_c = int((keep & ~np.asarray(sol.success, dtype=bool)).sum())
    if len(good) == 0:
        raise ValueError("every continuum solve failed; no errors can be computed")
    W = good.loads.wrenches
    S = float(beam.length)
    along = _along(model, good.loads, wrench_estimate)
    tips, phi_ik = _continuum_ik(model, good, S)
    offset = tip_offset(model, good) if tare else np.zeros(3)
    eq = model.equilibrium(W if along is None else good.loads, guess=phi_ik)
    ok = np.asarray(eq.success, dtype=bool) & np.asarray(eq.stable, dtype=bool)
    n_unstable = int((np.asarray(eq.success, dtype=bool) & ~np.asarray(eq.stable, dtype=bool)).sum())
    norms = _normalisers(good, tips, S, theta_scale, force_normaliser)
    w_hat, used_w, n_fail_tip = _wrench_estimate(model, wrench_estimate, phi_ik, tips + offset, eq, ok, along)
    dp = np.abs(tips[ok] - eq.tip[ok])
    dw = np.abs(W - w_hat)[used_w]
    out = {
        **_errors(dp, dw, norms),
        "n_loads": n_entered,
        "n_used": int(ok.sum()),
        "n_used_force": int(used_w.sum()),
        "n_failed_continuum": n_fail_c,
        "n_failed_equilibrium": int((~ok).sum()),
        "n_unstable_equilibrium": n_unstable,
        "n_failed_tip": n_fail_tip,
        "wrench_estimate": wrench_estimate,
        "force_normaliser": force_normaliser,
        "tare": bool(tare),
        "tip_offset": offset.tolist(),
    }
    q_hat = None
    if along is not None and along[0].shapes is not None:
        e_q, abs_q, norm_q, q_hat = _distributed_error(model, along, wrench_estimate, phi_ik, eq, used_w,
                                                       force_normaliser)
        out["e_q"], out["absolute_errors"]["q"], out["normalisers"]["q"] = e_q, abs_q, norm_q
        if e_q is None:
            out["not_applicable"].append("e_q")
    _warn_left_out(out, n_entered)
    if details:
        out["per_load"] = {"wrench": W, "tip": tips, "prb_tip": eq.tip, "equilibrium_ok": ok,
                           "wrench_estimate": w_hat, "wrench_estimate_ok": used_w, "phi_ik": phi_ik,
                           "phi_eq": eq.phi}
        if q_hat is not None:
            out["per_load"]["q_magnitude_estimate"] = q_hat
    return out


def tip_offset(model: PRBModel, solution: BatchSolution) -> np.ndarray:
    """The model's unloaded tip pose minus the continuum's, (Δx, Δy, Δθ) (mm, mm, rad): the tare.

    The chain's unloaded pose is φ0 (K(φ − φ0) = Jᵀ·0 there), so its unloaded tip is p̂(φ0), Eq. (6);
    the continuum's is ``solution.unloaded.tip``.
    """
    return np.asarray(model.tip(model.phi0), dtype=float).ravel() - np.asarray(solution.unloaded.tip, dtype=float)


def _check_theta_scale(theta_scale) -> float | None:
    if theta_scale is None:
        return None
    if (isinstance(theta_scale, (bool, np.bool_)) or not isinstance(theta_scale, numbers.Real)
            or not np.isfinite(theta_scale) or theta_scale <= 0):
        raise ValueError(f"theta_scale must be a positive finite angle (rad), got {theta_scale!r}")
    return float(theta_scale)


def _only_mask(only, n: int) -> np.ndarray:
    """The boolean mask of ``only`` (all loads when None), checked against the n loads of the solution."""
    if only is None:
        return np.ones(n, dtype=bool)
    mask = np.asarray(only)
    if mask.dtype != bool or mask.shape != (n,):
        raise ValueError(f"only must be a boolean mask of the solution's {n} loads, got dtype {mask.dtype} "
                         f"shape {mask.shape}")
    if not mask.any():
        raise ValueError("only selects no load; no errors can be computed")
    return mask


def _select(sol: BatchSolution, keep: np.ndarray) -> BatchSolution:
    """The solutions of the loads where ``keep`` (the generalisation of ``sol.converged()``)."""
    idx = np.flatnonzero(keep)
    return type(sol)(sol.collocation, sol.loads.subset(idx), sol.Z[idx], sol.success[idx],
                     [sol.status[i] for i in idx], sol.iterations[idx], [sol.solver[i] for i in idx],
                     sol.unloaded, sol.wall_time, [sol.messages[i] for i in idx])


def _check_arguments(model: PRBModel, wrench_estimate: str, force_normaliser: str, tare) -> None:
    if not isinstance(tare, (bool, np.bool_)):
        raise ValueError(f"tare must be True or False, got {tare!r}")
    if tare and wrench_estimate != "tip":
        raise ValueError(f"tare=True applies to wrench_estimate='tip' (a measured tip pose), not {wrench_estimate!r}")
    if wrench_estimate not in WRENCH_ESTIMATES:
        raise ValueError(f"wrench_estimate must be one of {WRENCH_ESTIMATES}, got {wrench_estimate!r}")
    if force_normaliser not in FORCE_NORMALISERS:
        raise ValueError(f"force_normaliser must be one of {FORCE_NORMALISERS}, got {force_normaliser!r}")
    if wrench_estimate == "tip" and model.dof < 3:
        raise ValueError(f"wrench_estimate='tip' needs dof >= 3: a {model.dof}-DoF chain cannot reach an arbitrary "
                         "tip pose (x, y, θ); use 'ik'")


def _continuum_ik(model: PRBModel, good: BatchSolution, S: float) -> tuple[np.ndarray, np.ndarray]:
    """(continuum tips N×3, joint angles φ^q of the continuum IK at the model's joints, Eq. 10).

    The IK is the guess for the equilibrium and the measured deflection. The shape is x, y, θ (the
    tangent puts each chord angle on its branch); the tips come with it, from the same quadrature sums.
    """
    s = model_joint_arc_lengths(model, S)
    points, tips = good.collocation.shape(good.Z, s, tips=True)
    points[:, 0, :2] = (model.base_length, 0.0)  # joint 1 ends the rigid base segment, which stays on the x axis
    return tips, inverse_kinematics(points)


def _normalisers(good: BatchSolution, tips: np.ndarray, S: float, theta_scale: float | None,
                 force_normaliser: str) -> dict:
    """S, θ_ref and the force normalisers of Eq. (16) (module notes); None where not applicable."""
    theta0 = float(good.unloaded.tip[2])
    if theta_scale is not None:
        theta_ref = theta_scale
    elif abs(theta0) > 1e-12:
        theta_ref = abs(theta0)
    else:
        theta_ref = _pos_or_none(float(np.abs(tips[:, 2]).max()))
    W = good.loads.wrenches
    wnorm = np.abs(W).max(axis=0) if force_normaliser == "max" else W.max(axis=0) - W.min(axis=0)
    scale = wnorm / np.array([1.0, 1.0, S])  # N, N, N (the moment over the member's length)
    wnorm = np.where(scale > ROUND_OFF_REL * scale.max(), wnorm, 0.0)  # round-off of the others: not applicable
    return {"S": S, "theta": theta_ref, "fx": _pos_or_none(wnorm[0]), "fy": _pos_or_none(wnorm[1]),
            "m": _pos_or_none(wnorm[2])}


def _wrench_estimate(model: PRBModel, wrench_estimate: str, phi_ik, tips, eq, ok, along=None):
    """(ŵ N×3, which loads the force errors use, how many tip inverses failed) of one reading of
    ŵ = J⁻ᵀKΔφ (module notes); with loads along the member (``along``), of Jᵀŵ = KΔφ − τ_along(φ)."""
    if wrench_estimate == "tip":
        _, w_hat, used_w = tip_inverse(model, tips)
        return w_hat, used_w, int((~used_w).sum())
    phi, dphi, used = _reading(model, wrench_estimate, phi_ik, eq, ok)
    if along is not None:  # the loads along the member are known: their torques are not the tip's
        dphi = dphi - _along_torques(model, along, phi, tip=False, points=True, distributed=True) / model.stiffness
    return model.estimate_wrench(phi, delta_phi=dphi), used, 0


def _reading(model: PRBModel, wrench_estimate: str, phi_ik, eq, ok):
    """(φ where J is taken, Δφ, loads used) of the readings "ik", "ik-jacobian" and "equilibrium"."""
    if wrench_estimate == "ik":
        return phi_ik, phi_ik - model.phi0[None, :], np.ones(len(phi_ik), dtype=bool)
    if wrench_estimate == "ik-jacobian":
        return phi_ik, eq.phi - model.phi0[None, :], ok
    return eq.phi, eq.phi - model.phi0[None, :], ok  # "equilibrium"


def _along(model: PRBModel, loads, wrench_estimate: str):
    """(layout, parameters, joint arcs) of the loads along the member on the model's chain, or None."""
    if loads.along.is_empty:
        return None
    if wrench_estimate == "tip":
        raise ValueError("wrench_estimate='tip' reads a tip wrench from the tip pose alone, which cannot tell it "
                         "from loads along the member; use 'ik' (the loads along the member known)")
    sigma = chain_arcs(model)
    return loads.along.layout(chain_length(sigma)), loads.along.parameters(loads.wrenches), sigma


def _along_torques(model: PRBModel, along, phi, *, tip: bool, points: bool, distributed: bool) -> np.ndarray:
    """Joint torques (N, n) at φ of the selected parts of the loads (tip wrench, point loads, distributed)."""
    layout, P, sigma = along
    return np.atleast_2d(load_torques(model, phi, layout, layout.select(P, tip, points, distributed), sigma))


def _distributed_error(model: PRBModel, along, wrench_estimate: str, phi_ik, eq, used, force_normaliser: str):
    """(e_q %, its absolute mean (N), normaliser (N), the estimates ‖∫q̂‖ (N,)): the distributed force's
    magnitude read from the deflection, the tip and point loads known (module notes)."""
    layout, P, _ = along
    phi, dphi, _ = _reading(model, wrench_estimate, phi_ik, eq, np.ones(len(phi_ik), bool))
    rest = model.stiffness * dphi - _along_torques(model, along, phi, tip=True, points=True, distributed=False)
    t_q = _along_torques(model, along, phi, tip=False, points=False, distributed=True)
    lam, total = fitted_scale(t_q, rest), layout.distributed_total(P)
    err = (np.abs(lam - 1.0) * total)[used]
    norm = _pos_or_none(float(total.max() if force_normaliser == "max" else total.max() - total.min()))
    return _percent(err, norm), (float(err.mean()) if err.size else None), norm, lam * total


def _errors(dp: np.ndarray, dw: np.ndarray, norms: dict) -> dict:
    """The Eq. (16) errors (percent), their absolute means, the normalisers and the keys not applicable."""
    S, theta_ref = norms["S"], norms["theta"]
    errors = {
        "e_x": _percent(dp[:, 0], S), "e_y": _percent(dp[:, 1], S), "e_theta": _percent(dp[:, 2], theta_ref),
        "e_fx": _percent(dw[:, 0], norms["fx"]), "e_fy": _percent(dw[:, 1], norms["fy"]),
        "e_m": _percent(dw[:, 2], norms["m"]),
    }
    absolute = {key: (float(v.mean()) if v.size else None)
                for key, v in zip(("x", "y", "theta", "fx", "fy", "m"), (*dp.T, *dw.T))}
    not_applicable = [key for key, norm in zip(("e_theta", "e_fx", "e_fy", "e_m"),
                                               (theta_ref, norms["fx"], norms["fy"], norms["m"])) if norm is None]
    return {**errors, "absolute_errors": absolute, "normalisers": norms, "not_applicable": not_applicable}


def _warn_left_out(out: dict, n_loads: int) -> None:
    left = {"continuum solve failed": out["n_failed_continuum"],
            "chain equilibrium failed or unstable": out["n_failed_equilibrium"],
            "tip inverse failed": out["n_failed_tip"]}
    if any(left.values()):
        said = "; ".join(f"{v} {k}" for k, v in left.items() if v)
        warnings.warn(f"evaluate: loads left out of the Eq. (16) means ({said}) of {n_loads} loads; "
                      "the counts are in the result", LeftOutLoadsWarning, stacklevel=3)
