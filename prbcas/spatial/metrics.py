"""Errors of a spatial PRB model against the spatial continuum (the 3D analogue of Eq. 16).

Definitions (percent unless stated; means over the loads that converged in both models):

* e_x, e_y, e_z = mean |p_t − p̂|_component / S, with p̂ the tip of the chain's *equilibrium* under
  w^q (solved from the continuum IK as the guess) and p_t the continuum tip.
* e_dir = mean ∠(d3_t, d̂3) / ψ_ref: the angle between the continuum and the chain tip tangents,
  divided by ψ_ref = max_q ∠(d3_t^q, d3_t^0), the largest tip-direction change over the load set
  (the 3D reading of the planar e_θ's θ_ref for a straight member). ``e_dir_deg`` is the mean angle
  itself in degrees, and ``e_rot_deg`` the mean angle of the whole tip rotation error R_tᵀR̂
  (which includes the twist about d3).
* e_f = mean ‖F − F̂‖ / max_q ‖F‖ and e_m = mean ‖M − M̂‖ / max_q ‖M‖, with ŵ = (Jᵀ)⁺KΔφ (below Eq. 16)
  at the deflected configuration from the continuum IK (the force-from-shape use of the model,
  the planar default reading "ik").

With loads along the rod (a SpatialLoadSet carrying point wrenches or a distributed force, docs/loads.md), the
chain's equilibrium is that under the whole load set (:func:`prbcas.spatial.chain_loads.loaded_equilibrium`;
e_x … e_rot_deg as above), the tip wrench is read with the loads along the rod known, Jᵀŵ = KΔφ − τ_along(φ)
(τ_along the torques of the point wrenches and the distributed force), and, with a distributed force,
e_q = mean |λ̂ − 1|·Q / max Q, λ̂ the least-squares scale of the distributed force's joint torques in
KΔφ − τ_tip − τ_points (over all 3n coordinates) and Q = ‖∫₀^S q ds‖ (N) per load: how well the model reads
the distributed force's magnitude from the deflection, as the planar :func:`prbcas.evaluate` defines it.
With loads along the rod, e_f (e_m) is None, its normaliser too, when no load has a tip force (moment): no
tip value to compare with (as the planar "not applicable").

Loads whose continuum solve or chain equilibrium failed are counted (``n_failed_continuum``,
``n_failed_equilibrium``) and left out of the means; unstable chain equilibria are counted in
``n_unstable`` and kept.
"""

from __future__ import annotations

import numpy as np

from ..core.member_loads import fitted_scale
from ..core.mesh import Mesh
from ..planar.chain.member_loads import chain_length
from .chain import SpatialPRBModel
from .chain_loads import chain_arcs, load_torques
from .fit import chain_configuration, solution_for
from .member import Rod
from .solve import RodBatchSolution

ERROR_KEYS = ("e_x", "e_y", "e_z", "e_dir", "e_f", "e_m")


def _angle(a, b):
    """Angles between unit vectors (rows), robust near 0 and π."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def evaluate(model: SpatialPRBModel, rod: Rod, loads=None, solution: RodBatchSolution | None = None,
             mesh: Mesh | None = None, details: bool = False) -> dict:
    """Errors of ``model`` against the continuum of ``rod`` under ``loads`` (module notes).

    Returns
    -------
    dict
        ``e_x, e_y, e_z, e_dir, e_f, e_m`` (percent), ``e_dir_deg``, ``e_rot_deg``, ``n_loads``,
        ``n_used``, ``n_failed_continuum``, ``n_failed_equilibrium``, ``n_unstable``,
        ``normalisers``; with a distributed force along the rod also ``e_q`` (percent, None when no load
        has one) and ``normalisers["Q_max"]`` (N); with ``details`` also per-load arrays under ``"per_load"``.
    """
    if not isinstance(model, SpatialPRBModel):
        raise ValueError(f"model must be a SpatialPRBModel, got {type(model).__name__}")
    if abs(model.lengths.sum() - rod.length) > 1e-6 * rod.length:
        raise ValueError(f"model length {model.lengths.sum():g} mm differs from the rod's {rod.length:g} mm")
    sol = solution_for(rod, loads, solution, mesh)
    good = sol.converged()
    if len(good) == 0:
        raise ValueError("every continuum solve failed; no errors can be computed")
    S, W = rod.length, good.loads.wrenches
    phi_ik, _ = chain_configuration(good, model.lengths, S)
    along = None if good.loads.along.is_empty else _along(model, good.loads)
    eq = model.equilibrium(W if along is None else good.loads, guess=phi_ik)
    ok = np.atleast_1d(eq.success)
    tips, R_t = good.tip_positions, good.tip_rotations
    p_hat, R_hat = np.atleast_2d(eq.tip_position), eq.tip_rotation.reshape(-1, 3, 3)
    d3_0 = good.unloaded.tip_rotation[:, 2]
    psi_ref = float(_angle(R_t[:, :, 2], d3_0[None]).max()) or 1.0
    dir_err = _angle(R_t[:, :, 2], R_hat[:, :, 2])
    rel = np.swapaxes(R_t, -1, -2) @ R_hat
    rot_err = np.arccos(np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1) / 2, -1, 1))
    dphi = phi_ik - model.phi0[None]
    if along is not None:  # the loads along the rod are known: their torques are not the tip's
        dphi = dphi - _along_torques(model, along, phi_ik, tip=False, points=True, distributed=True) / model.stiffness
    w_hat = np.atleast_2d(model.estimate_wrench(phi_ik, delta_q=dphi))
    fmax = float(np.linalg.norm(W[:, :3], axis=1).max()) or 1.0
    mmax = float(np.linalg.norm(W[:, 3:], axis=1).max()) or 1.0
    dp = np.abs(tips - p_hat)[ok]
    inf = float("inf")
    out = {
        "e_x": 100 * float(dp[:, 0].mean()) / S if ok.any() else inf,
        "e_y": 100 * float(dp[:, 1].mean()) / S if ok.any() else inf,
        "e_z": 100 * float(dp[:, 2].mean()) / S if ok.any() else inf,
        "e_dir": 100 * float(dir_err[ok].mean()) / psi_ref if ok.any() else inf,
        "e_dir_deg": float(np.degrees(dir_err[ok].mean())) if ok.any() else inf,
        "e_rot_deg": float(np.degrees(rot_err[ok].mean())) if ok.any() else inf,
        "e_f": 100 * float(np.linalg.norm(W[:, :3] - w_hat[:, :3], axis=1).mean()) / fmax,
        "e_m": 100 * float(np.linalg.norm(W[:, 3:] - w_hat[:, 3:], axis=1).mean()) / mmax,
        "n_loads": int(len(sol)), "n_used": int(ok.sum()), "n_failed_continuum": int(sol.n_failed),
        "n_failed_equilibrium": int((~ok).sum()), "n_unstable": int((ok & ~np.atleast_1d(eq.stable)).sum()),
        "normalisers": {"S": S, "psi_ref_rad": psi_ref, "F_max": fmax, "M_max": mmax},
    }
    if details:
        out["per_load"] = {"wrench": W, "tip": tips, "prb_tip": p_hat, "equilibrium_ok": ok,
                           "wrench_estimate": w_hat, "q_ik": phi_ik, "q_eq": np.asarray(eq.phi)}
    if along is not None:  # a tip force (moment) that no load has is not applicable beside the loads along the rod
        for key, norm, cols in (("e_f", "F_max", slice(0, 3)), ("e_m", "M_max", slice(3, 6))):
            if not np.any(W[:, cols]):
                out[key], out["normalisers"][norm] = None, None
    if along is not None and along[0].shapes is not None:
        e_q, q_max, q_hat = _distributed_error(model, along, phi_ik)
        out["e_q"], out["normalisers"]["Q_max"] = e_q, q_max
        if details:
            out["per_load"]["q_magnitude_estimate"] = q_hat
    return out


def _along(model: SpatialPRBModel, loads) -> tuple:
    """(layout, parameters (N, n_params)) of the loads along the rod on the model's chain (its joint arcs)."""
    return loads.along.layout(chain_length(chain_arcs(model))), loads.along.parameters(loads.wrenches)


def _along_torques(model: SpatialPRBModel, along, phi, *, tip: bool, points: bool, distributed: bool) -> np.ndarray:
    """Joint torques (N, n, 3) at φ of the selected parts of the loads (tip wrench, point wrenches, distributed)."""
    layout, P = along
    return np.asarray(load_torques(model, phi, layout, layout.select(P, tip, points, distributed))).reshape(
        -1, model.dof, 3)


def _distributed_error(model: SpatialPRBModel, along, phi) -> tuple:
    """(e_q %, max_q Q (N), the estimates λ̂·Q (N,)): the distributed force's magnitude read from the deflection at
    the continuum IK φ, the tip and point wrenches known (module notes)."""
    layout, P = along
    N = phi.shape[0]
    rest = (model.stiffness[None] * (phi - model.phi0[None])
            - _along_torques(model, along, phi, tip=True, points=True, distributed=False)).reshape(N, -1)
    t_q = _along_torques(model, along, phi, tip=False, points=False, distributed=True).reshape(N, -1)
    lam, total = fitted_scale(t_q, rest), layout.distributed_total(P)
    q_max = float(total.max())
    e_q = 100 * float((np.abs(lam - 1.0) * total).mean()) / q_max if q_max > 0 else None
    return e_q, q_max, lam * total
