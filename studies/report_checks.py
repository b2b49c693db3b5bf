"""The side computations REPORT.md's explanations quote, so that every number there comes from a script.

``prbcas reproduce report-checks`` (part of ``prbcas reproduce all``) writes
``report_checks_*`` tables to the results folder:

* ``report_checks_ik_pose``: Eq. (16) position errors of the V-B models when the chain is placed at
  the continuum-IK configuration (Eq. 10) instead of at its own equilibrium (the definition
  :func:`prbcas.evaluate` uses), with the same normalisers: how much of the position error is the
  chord-versus-arc geometry of Algorithm 2 rather than its stiffness.
* ``report_checks_fig3_ik``: for the loads of Fig. 3 (10 and 100 mN at ψ = 156°), the tip miss of
  the chain at the continuum-IK configuration (Fig. 3 itself draws, and v_b_ctr.json lists, the
  chain at its equilibrium).
* ``report_checks_catheter_length``: k1, k2 of the catheter with S = 60 mm and the stated EI: the
  other reading of Table I's low stiffness (k ∝ EI·n/S).
* ``report_checks_vc_chords``: the largest |absolute chord angle| of the 3-DoF V-C fit over its
  6820 loads: below π/2, reading Eq. (10) with arctan instead of atan2 changes nothing.
* ``report_checks_ratios``: the ratios of table cells the report's explanations quote (how fast the
  errors fall with n, Table VIII against prbcas and against Table I), read from the tables the
  other studies wrote to the same results folder (``prbcas reproduce all`` runs this study last;
  a table that is missing is listed as such).

Run ``python -m studies.report_checks [--quick] [--out DIR]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import prbcas
from prbcas.planar.fit.joints import inverse_kinematics, model_joint_arc_lengths
from studies import _common as C
from studies import _tables as T
from studies import paper_values as P
from studies import v_a_catheter, v_b_ctr

NAME = "report_checks"
IK_DOFS = (3, 4, 10, 20)
FIG3_DOFS = (3, 4, 10, 30)


def ik_pose_errors(model, beam, sol) -> dict:
    """Eq. (16) e_x, e_y, e_θ of the chain at the continuum-IK configuration and at its equilibrium.

    Both use the per-load data and normalisers of :func:`prbcas.evaluate` (``details=True``); the
    equilibrium values are evaluate's own.
    """
    e = prbcas.evaluate(model, beam, solution=sol, details=True)
    pl, norms = e["per_load"], e["normalisers"]
    d = np.abs(pl["tip"] - model.tip(pl["phi_ik"]))
    ik = {"e_x": 100 * d[:, 0].mean() / norms["S"], "e_y": 100 * d[:, 1].mean() / norms["S"],
          "e_theta": 100 * d[:, 2].mean() / norms["theta"]}
    return {"ik": ik, "equilibrium": {k: e[k] for k in ik}, "n_loads": e["n_loads"],
            "n_failed_continuum": e["n_failed_continuum"], "n_failed_equilibrium": e["n_failed_equilibrium"]}


def fig3_ik_miss(beam, models, dofs) -> list[list]:
    """Rows [f (mN), dof, tip miss (mm)] of the chain at the continuum-IK configuration, Fig. 3's loads."""
    psi = np.deg2rad(P.FIG3_ANGLE_DEG)
    rows = []
    for f in P.FIG3_FORCES_N:
        w = np.array([f * np.cos(psi), f * np.sin(psi), 0.0])
        cs = prbcas.solve_beam(beam, w)
        if not cs.success:
            raise RuntimeError(f"continuum solve failed for the Fig. 3 load {w}: {cs.status.value}")
        for n in dofs:
            m = models[n]
            phi = inverse_kinematics(cs.shape(model_joint_arc_lengths(m, beam.length))[None, :, :2])[0]
            rows.append([1000 * f, n, float(np.hypot(*(m.tip(phi)[:2] - cs.tip[:2])))])
    return rows


def _cells(res_dir: Path, stem: str) -> dict | None:
    """{(quantity, dof): (paper, prbcas)} of a comparison table in ``res_dir``, or None if it is missing."""
    import csv

    path = Path(res_dir) / f"{stem}.csv"
    if not path.is_file():
        return None
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    pick = lambda r, w: float(r[next(k for k in r if k.startswith(w))])  # noqa: E731
    return {(r["quantity"], int(r["dof"])): (pick(r, "paper"), pick(r, "prbcas")) for r in rows}


def ratio_rows(res_dir: Path) -> list[list]:
    """Rows [what, paper, prbcas, note] of the cell ratios REPORT.md quotes (see the module notes)."""
    rows = []
    for stem, keys, (a, b) in (("table_V", ("e_x", "e_y", "e_theta"), (15, 20)), ("table_II", ("e_theta",), (15, 20)),
                               ("table_VII", ("e_x",), (3, 4))):
        cells = _cells(res_dir, stem)
        for key in keys:
            if cells is None or (key, a) not in cells or (key, b) not in cells:
                rows.append([f"{stem} {key}: n = {a} / n = {b}", None, None, "table or DoF missing in this run"])
                continue
            rows.append([f"{stem} {key}: n = {a} / n = {b}", cells[key, a][0] / cells[key, b][0],
                         cells[key, a][1] / cells[key, b][1], f"order 1: {b / a:.4g}, order 2: {(b / a) ** 2:.4g}"])
    viii, first = _cells(res_dir, "table_VIII"), P.TABLE_I
    if viii is None:
        rows.append(["table_VIII paper / prbcas", None, None, "table missing in this run"])
    else:
        r = np.array([pv / ours for pv, ours in viii.values()])
        rows.append([f"table_VIII paper / prbcas, min over {r.size} cells", float(r.min()), None, ""])
        rows.append([f"table_VIII paper / prbcas, max over {r.size} cells", float(r.max()), None, ""])
        for group in (("k1", "k2"), ("k3", "k4")):
            t1 = np.array([pv / first["rows"][q][first["dofs"].index(n)] for (q, n), (pv, _) in viii.items()
                           if q in group and first["rows"][q][first["dofs"].index(n)]])
            rows.append([f"Table VIII / Table I (paper), {', '.join(group)}: min and max over {t1.size} cells",
                         float(t1.min()), float(t1.max()), "both columns are paper values"])
    return rows


def main(quick: bool = False, progress: bool = True) -> dict:
    """Run the checks; write the report_checks_* tables; return a summary dict."""
    res_dir, _ = C.output_dirs(quick)
    timing: dict = {}
    summary: dict = {"study": "report checks", "quick": quick}

    # V-B: chain at the IK configuration vs at its equilibrium
    ctr = prbcas.Beam.ctr_inner_tube()
    L = v_b_ctr.loads(quick)
    dofs = (3, 4) if quick else IK_DOFS
    fig3_dofs = (3, 4) if quick else FIG3_DOFS
    with C.timed(timing, "ik_pose"):
        sol = prbcas.solve_beams(ctr, L, progress=progress)
        fit_dofs = sorted(set(dofs) | set(fig3_dofs))
        models = dict(zip(fit_dofs, prbcas.fit_prb(ctr, dof=fit_dofs, solution=sol)))
        ik = {n: ik_pose_errors(models[n], ctr, sol) for n in C.progress_iter(dofs, progress, "IK pose")}
    rows = [[n, where, *(ik[n][where][k] for k in ("e_x", "e_y", "e_theta")),
             ik[n]["n_loads"], ik[n]["n_failed_continuum"], ik[n]["n_failed_equilibrium"]]
            for n in dofs for where in ("ik", "equilibrium")]
    T.write_table(res_dir, "report_checks_ik_pose",
                  ["dof", "chain pose", "e_x (%)", "e_y (%)", "e_theta (%)", "n_loads", "n_left_out_continuum",
                   "n_left_out_equilibrium"], rows,
                  "V-B: Eq. (16) position errors, chain at the continuum-IK configuration or at its equilibrium",
                  f"Loads: {len(L)} (V-B polar grid); normalisers of prbcas.evaluate (S, θ_t^0). 'ik': the chain "
                  "at the joint angles of Eq. (10) from the continuum shape; 'equilibrium': prbcas.evaluate's "
                  "e_x, e_y, e_θ (Table V).", left_out=ik[dofs[0]])
    summary["ik_pose"] = ik

    with C.timed(timing, "fig3_ik"):
        miss = fig3_ik_miss(ctr, models, fig3_dofs)
    T.write_table(res_dir, "report_checks_fig3_ik", ["f (mN)", "dof", "tip miss at the IK configuration (mm)"], miss,
                  f"Fig. 3 loads (ψ = {P.FIG3_ANGLE_DEG:g}°): tip miss of the chain at the continuum-IK configuration",
                  "The chain at its own equilibrium under the same loads is what Fig. 3 draws "
                  "(v_b_ctr.json, fig3_tip_errors_mm).")
    summary["fig3_ik_miss_mm"] = {f"{f:g} mN, {n} DoF": d for f, n, d in miss}

    # V-A: the same k from S = 60 mm with the stated EI
    cath_dofs = (3,) if quick else (3, 20)
    with C.timed(timing, "catheter_length"):
        long = prbcas.Beam(60.0, float(prbcas.Beam.catheter().EI(0.0)))
        sol_long = prbcas.solve_beams(long, v_a_catheter.loads(quick), progress=progress)
        k_long = {n: m.stiffness[:2] / 1000 for n, m in
                  zip(cath_dofs, prbcas.fit_prb(long, dof=list(cath_dofs), solution=sol_long))}
    T.write_table(res_dir, "report_checks_catheter_length", ["dof", "k1 (mN·m/rad)", "k2 (mN·m/rad)"],
                  [[n, 1000 * k[0], 1000 * k[1]] for n, k in k_long.items()],
                  "V-A: stiffness of a 60 mm catheter with the stated EI (V-A loads)",
                  f"Beam(60, {long.EI(0.0):.5g}); continuum failures: {sol_long.n_failed} of {len(sol_long)}.")
    summary["catheter_60mm_k_mN_m_per_rad"] = {n: (1000 * k).tolist() for n, k in k_long.items()}

    # V-C: do any 3-DoF chords turn beyond π/2?
    with C.timed(timing, "vc_chords"):
        vc = prbcas.Beam.variable_curvature_tube()
        sol_vc = prbcas.solve_beams(vc, v_b_ctr.loads(quick), progress=progress)
        m3 = prbcas.fit_prb(vc, dof=3, solution=sol_vc)
        good = sol_vc.converged()
        phi = inverse_kinematics(good.shape(model_joint_arc_lengths(m3, vc.length))[:, :, :2])
        largest = float(np.abs(np.cumsum(phi, axis=1)).max())
    T.write_table(res_dir, "report_checks_vc_chords", ["quantity", "value"],
                  [["largest |chord angle| of the 3-DoF fit (rad)", largest], ["π/2 (rad)", np.pi / 2],
                   ["loads", len(good)], ["k1, k2, k3 (N·m/rad)", ", ".join(f"{k / 1000:.4g}" for k in m3.stiffness)]],
                  "V-C: absolute chord angles of the 3-DoF fit (Eq. 10) over its loads",
                  f"Continuum failures: {sol_vc.n_failed} of {len(sol_vc)} (left out).")
    summary["vc_largest_chord_angle_rad"] = largest

    ratios = ratio_rows(res_dir)
    T.write_table(res_dir, "report_checks_ratios", ["ratio", "paper", "prbcas", "note"], ratios,
                  "Ratios of table cells quoted by REPORT.md",
                  "Read from the comparison tables of the same results folder (written by the other studies).")
    summary["ratios"] = {r[0]: r[1:3] for r in ratios}
    summary["timing_s"] = timing
    return C.finish(res_dir, NAME, summary, progress, f"[report checks] done in {sum(timing.values()):.1f} s")


if __name__ == "__main__":
    sys.exit(C.run(main))
