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

Loads whose continuum solve or chain equilibrium failed are counted (``n_failed_continuum``,
``n_failed_equilibrium``) and left out of the means; unstable chain equilibria are counted in
``n_unstable`` and kept.
"""

from __future__ import annotations

import numpy as np

from ..core.mesh import Mesh
from .chain import SpatialPRBModel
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
        ``normalisers``; with ``details`` also per-load arrays under ``"per_load"``.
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
    eq = model.equilibrium(W, guess=phi_ik)
    ok = np.atleast_1d(eq.success)
    tips, R_t = good.tip_positions, good.tip_rotations
    p_hat, R_hat = np.atleast_2d(eq.tip_position), eq.tip_rotation.reshape(-1, 3, 3)
    d3_0 = good.unloaded.tip_rotation[:, 2]
    psi_ref = float(_angle(R_t[:, :, 2], d3_0[None]).max()) or 1.0
    dir_err = _angle(R_t[:, :, 2], R_hat[:, :, 2])
    rel = np.swapaxes(R_t, -1, -2) @ R_hat
    rot_err = np.arccos(np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1) / 2, -1, 1))
    w_hat = np.atleast_2d(model.estimate_wrench(phi_ik))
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
    return out
