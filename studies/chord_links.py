"""Algorithm 2 with chord links (issue 18): the table of the issue for three paper members, and what a
cheap tip-angle correction would give.

Members and loads as in the case studies: the CTR tube (V-B, 6820 loads), the straight catheter
(V-A, 3410 loads) and the variable-curvature tube (V-C, V-B's 6820 loads). For DoF 3, 4, 10, 20 the
models are fitted by :func:`prbcas.fit_prb` with ``links="arc"`` (the paper's) and ``links="chord"``
from the same continuum solutions, and evaluated by :func:`prbcas.evaluate` (Eq. 16, defaults).
Written: ``chord_links`` (stiffness of both, refitted, and the six errors of both).

Tip angle (``chord_links_tip_angle``)
-------------------------------------
Chord links leave e_θ as it is: the chain's tip angle is the last chord's direction plus the fixed
no-load offset φ_{n+1}, while under load the continuum's tip tangent turns away from the last chord by
roughly half the last segment's bending. Two equally cheap (closed-form) corrections are measured on
the chord-link models:

* *output only*: report θ̂ = Σφ + φ_{n+1} + c·Δφ_n, the offset growing with the last joint's
  deflection, with c the least-squares fit of θ_t − (Σφ^q + φ_{n+1}) on Δφ_n^q over the loads (at
  the continuum-IK angles) or c = 1/2 (exact for a circular arc: the tangent at the end of a chord
  is half the chord's turning beyond it). The chain's statics and force estimates are untouched.
* *consistent*: the corrected angle is what the tip moment works on. Then J gains c in the θ row at
  joint n, so τ_n = (Jᵀw)_n + c·m, k is refitted by Eq. (14), the equilibrium is
  K(φ − φ0) = Jᵀw + c·m·e_n (solved as the chain with φ0_n shifted by c·m/k_n, per moment level), and
  ŵ = J'⁻ᵀKΔφ with the corrected J'. This is what a load-dependent tip offset costs in force error.

Also shown: the miss of a last link *aimed at the tip tangent* in the no-load pose (the other
correction the issue names): the last link from joint n along θ_t^0 instead of along its chord.

Run ``python -m studies.chord_links [--quick] [--out DIR]``.
"""

from __future__ import annotations

import sys

import numpy as np

import prbcas
from prbcas.planar.fit.decoupled import eq14_stiffness
from prbcas.planar.fit.joints import inverse_kinematics
from studies import _common as C
from studies import _tables as T
from studies import v_a_catheter, v_b_ctr

NAME = "chord_links"
DOFS = (3, 4, 10, 20)
MEMBERS = (("CTR tube (V-B)", prbcas.Beam.ctr_inner_tube, v_b_ctr.loads),
           ("catheter (V-A)", prbcas.Beam.catheter, v_a_catheter.loads),
           ("variable-curvature tube (V-C)", prbcas.Beam.variable_curvature_tube, v_b_ctr.loads))
KEYS = prbcas.planar.metrics.ERROR_KEYS


def tip_angle_corrections(model, beam, sol) -> dict:
    """e_θ (and, for the consistent variant, every Eq. 16 error) under the tip-angle corrections."""
    S = beam.length
    base = prbcas.evaluate(model, beam, solution=sol, details=True)
    pl, norms = base["per_load"], base["normalisers"]
    good = sol.converged()
    W, tips = good.loads.wrenches, good.tips
    s = np.asarray(model.info["joint_arc_lengths"])
    phi_ik = inverse_kinematics(good.shape(s))
    dphi = phi_ik - model.phi0[None, :]
    miss = tips[:, 2] - (phi_ik.sum(axis=1) + model.tip_offset)  # tip tangent − chain tip angle at the IK angles
    c_fit = float((miss * dphi[:, -1]).sum() / (dphi[:, -1] ** 2).sum())
    ok = pl["equilibrium_ok"]
    theta_eq = pl["prb_tip"][ok, 2]
    dn_eq = pl["phi_eq"][ok, -1] - model.phi0[-1]
    out = {"c_fit": c_fit, "e_theta": base["e_theta"]}
    for tag, c in (("fit", c_fit), ("half", 0.5)):
        out[f"e_theta_output_{tag}"] = _percent(np.abs(tips[ok, 2] - theta_eq - c * dn_eq).mean(), norms["theta"])
    out.update(consistent_correction(model, W, tips, phi_ik, dphi, c_fit, norms, S))
    # a last link aimed at the no-load tip tangent: where its end lands against the continuum tip
    p = good.unloaded.shape(s)
    end = p[-2, :2] + model.lengths[-1] * np.array([np.cos(p[-1, 2]), np.sin(p[-1, 2])])
    out["tangent_link_tip_miss_percent_S"] = 100 * float(np.linalg.norm(end - p[-1, :2])) / S
    return out


def consistent_correction(model, W, tips, phi_ik, dphi, c, norms, S) -> dict:
    """The chain whose tip angle Σφ + φ_{n+1} + c·Δφ_n is the moment's conjugate: refit, solve, estimate."""
    tau = model.torques(phi_ik, W)
    tau[:, -1] += c * W[:, 2]  # J' = J + c·e_θ·e_nᵀ, so (J'ᵀw)_n = (Jᵀw)_n + c·m
    k = eq14_stiffness(tau, dphi)
    tip_hat = np.full_like(tips, np.nan)
    for m in np.unique(W[:, 2]):  # K(φ − φ0) = Jᵀw + c·m·e_n is the chain with φ0_n shifted by c·m/k_n
        rows = np.flatnonzero(W[:, 2] == m)
        phi0 = model.phi0.copy()
        phi0[-1] += c * m / k[-1]
        shifted = prbcas.PRBModel(model.lengths, k, phi0, model.tip_offset)
        eq = shifted.equilibrium(W[rows], guess=phi_ik[rows])
        t = eq.tip.copy()
        t[:, 2] += c * (eq.phi[:, -1] - model.phi0[-1])
        t[~eq.success] = np.nan
        tip_hat[rows] = t
    ok = np.isfinite(tip_hat).all(axis=1)
    J = model.jacobian(phi_ik)
    J[:, 2, -1] += c
    rhs = (k[None, :] * dphi)[..., None]
    w_hat = (np.linalg.pinv(np.transpose(J, (0, 2, 1))) @ rhs)[..., 0]
    d = np.abs(tips[ok] - tip_hat[ok]).mean(axis=0)
    dw = np.abs(W - w_hat).mean(axis=0)
    return {"consistent_k_n_over_k_n": float(k[-1] / model.stiffness[-1]), "consistent_n_failed": int((~ok).sum()),
            "consistent_e_x": 100 * d[0] / S, "consistent_e_y": 100 * d[1] / S,
            "consistent_e_theta": _percent(d[2], norms["theta"]),
            "consistent_e_fx": _percent(dw[0], norms["fx"]), "consistent_e_fy": _percent(dw[1], norms["fy"]),
            "consistent_e_m": _percent(dw[2], norms["m"])}


def _percent(value: float, normaliser) -> float | None:
    """100·value/normaliser, or None where the component never occurs (evaluate's normaliser is None)."""
    return None if normaliser is None else 100 * float(value) / normaliser


def main(quick: bool = False, progress: bool = True) -> dict:
    """Write the chord-link table of three members and the tip-angle measurement; return a summary."""
    res_dir, _ = C.output_dirs(quick)
    timing: dict = {}
    dofs = (3, 4) if quick else DOFS
    rows, tip_rows, summary = [], [], {"study": "chord links", "quick": quick, "members": {}}
    for label, make_beam, make_loads in MEMBERS:
        beam, L = make_beam(), make_loads(quick)
        C.say(progress, f"[chord links] {label}: {len(L)} loads, DoF {list(dofs)}")
        with C.timed(timing, label):
            sol = prbcas.solve_beams(beam, L, progress=progress)
            fits, errs = {}, {}
            for links in ("arc", "chord"):
                fits[links], errs[links] = C.fit_and_evaluate(beam, sol, dofs, links=links)
            corr = {n: tip_angle_corrections(fits["chord"][n], beam, sol) for n in dofs}
        for n in dofs:
            a, c = errs["arc"][n], errs["chord"][n]
            ka, kc = fits["arc"][n].stiffness, fits["chord"][n].stiffness
            rows.append([label, n, ka[0], kc[0], ka[1], kc[1], *(v for k in KEYS for v in (a[k], c[k])),
                         a["n_used"], c["n_used"], len(L) - sol.n_failed])
            t = corr[n]
            tip_rows.append([label, n, t["e_theta"], t["c_fit"], t["e_theta_output_fit"], t["e_theta_output_half"],
                             t["consistent_e_theta"], t["consistent_e_x"], c["e_fx"], t["consistent_e_fx"],
                             c["e_fy"], t["consistent_e_fy"], c["e_m"], t["consistent_e_m"],
                             t["consistent_k_n_over_k_n"], t["consistent_n_failed"],
                             t["tangent_link_tip_miss_percent_S"]])
        summary["members"][label] = {
            "n_loads": len(L), "n_failed": sol.n_failed,
            "errors": {links: {n: {k: errs[links][n][k] for k in KEYS} for n in dofs} for links in errs},
            "stiffness_N_mm_per_rad": {links: {n: fits[links][n].stiffness.tolist() for n in dofs} for links in fits},
            "tip_angle_corrections": corr}
    cols = ["member", "dof", "k1 arc", "k1 chord", "k2 arc", "k2 chord",
            *(f"{k} {links}" for k in KEYS for links in ("arc", "chord")), "n_used arc", "n_used chord", "n_converged"]
    T.write_table(res_dir, NAME, cols, rows, "Algorithm 2 with arc links (the paper's) and chord links (extension)",
                  "Stiffness in N·mm/rad (1 N·m/rad = 1000 N·mm/rad), each refitted by Eq. (14) with its own "
                  "links' Jacobian; errors in % (Eq. 16, prbcas.evaluate defaults); n_used = loads whose continuum "
                  "solve and chain equilibrium both succeeded. Loads: V-B's 6820 (CTR, V-C) and V-A's 3410 "
                  "(catheter) polar grids" + (" (quick: reduced grids)" if quick else "") + ".")
    tcols = ["member", "dof", "e_theta chord links", "c (fitted)", "e_theta output, c fitted",
             "e_theta output, c = 1/2",
             "e_theta consistent", "e_x consistent", "e_fx chord links", "e_fx consistent", "e_fy chord links",
             "e_fy consistent", "e_m chord links", "e_m consistent", "k_n consistent / k_n", "n failed consistent",
             "tangent-aimed last link: tip miss (% of S)"]
    T.write_table(res_dir, f"{NAME}_tip_angle", tcols, tip_rows,
                  "Chord links: cheap corrections of the tip angle and what they cost in force error",
                  "Errors in %. Output only: θ̂ = Σφ + φ_{n+1} + c·Δφ_n reported, statics and force errors unchanged "
                  "(those of chord links). Consistent: the corrected angle is the tip moment's conjugate; k refitted "
                  "by Eq. (14) with the corrected Jacobian, equilibria and ŵ = J'⁻ᵀKΔφ recomputed. Last column: a last "
                  "link aimed along the no-load tip tangent instead of its chord misses the no-load tip by this much "
                  "(% of S), before any load is applied. See studies/chord_links.py.")
    summary["timing_s"] = timing
    return C.finish(res_dir, NAME, summary, progress, f"[chord links] done in {sum(timing.values()):.1f} s")


if __name__ == "__main__":
    sys.exit(C.run(main))
