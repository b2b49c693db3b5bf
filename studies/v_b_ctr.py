"""Case study V-B: the CTR inner tube (Table III) — Tables IV and V and Fig. 3.

The pre-curved nitinol inner tube (E = 71 GPa, d = 0.203/0.406 mm, r = S = 27 mm) is solved once
under the 6820 loads of the paper, f ∈ [0, 7.5] mN (11 values), ψ ∈ [0, 2π] (31 values) and
m ∈ [0, 200] mN·mm (20 values), a polar grid whose 11·31·20 = 6820 matches the stated count. The
PRB models of DoF 3, 4, 10, 15, 20 (and 30 for Fig. 3) are fitted by Algorithm 2 from that one
solution and evaluated by Eq. (16).

Beyond the tables, the script writes ``v_b_force_error_readings``: the force errors of Eq. (16) under
the readings of ŵ = J⁻ᵀKΔφ and of the normaliser that :func:`prbcas.evaluate` offers, next to
Table V, and the relative deflection error that bounds what a force-from-deflection estimate can
achieve (see REPORT.md).

Two labelled extensions, beside the paper's numbers and never in place of them:

* ``v_b_chord_links``: Algorithm 2 with chord links (``fit_prb(..., links="chord")``) next to the
  arc-link reproduction and the paper, and ``figures/chord_links_e_x.png`` (e_x against DoF).
* ``v_b_distinct_loads``: Tables IV and V refitted on the 6020 distinct loads of the paper's grid
  (:meth:`LoadSet.unique`: the grid repeats f = 0 at every ψ and ψ = 2π at ψ = 0).

Run ``python -m studies.v_b_ctr [--quick] [--out DIR]``.
"""

from __future__ import annotations

import sys

import numpy as np

import prbcas
from prbcas import plotting
from prbcas.planar.fit.joints import inverse_kinematics
from studies import _common as C
from studies import _links
from studies import _tables as T
from studies import paper_values as P

NAME = "v_b_ctr"
FIG3_DOFS = (3, 4, 10, 30)


def loads(quick: bool) -> prbcas.LoadSet:
    """The paper's 6820 polar loads (quick: 3·5·3 = 45 over the same ranges)."""
    if quick:
        return prbcas.LoadSet.polar(f=(0, 0.0075, 3), psi=(0, 2 * np.pi, 5), m=(0, 0.2, 3))
    return prbcas.LoadSet.polar(f=(0, 0.0075, 11), psi=(0, 2 * np.pi, 31), m=(0, 0.2, 20))


def force_error_readings(model, beam, sol) -> dict:
    """Eq. (16) force errors under each reading of ŵ and of the normaliser, plus diagnostics."""
    out = {}
    for est in prbcas.planar.metrics.WRENCH_ESTIMATES:
        for norm in prbcas.planar.metrics.FORCE_NORMALISERS:
            e = prbcas.evaluate(model, beam, solution=sol, wrench_estimate=est, force_normaliser=norm)
            out[f"{est}/{norm}"] = (e["e_fx"], e["e_fy"], e["e_m"])
    e = prbcas.evaluate(model, beam, solution=sol, details=True)
    pl = e["per_load"]
    W, w_hat, ok = pl["wrench"], pl["wrench_estimate"], pl["equilibrium_ok"]
    wmax = np.abs(W).max(axis=0)
    # signed mean: |mean(w − ŵ)| / max|w| (errors of opposite sign cancel)
    out["ik/max, signed mean"] = tuple(100 * np.abs((W - w_hat).mean(axis=0)) / wmax)
    # deflection error relative to the deflection itself: how far the model's deformation is off
    p0 = sol.unloaded.tip
    defl = np.abs(pl["tip"][ok] - p0).mean(axis=0)
    err = np.abs(pl["tip"][ok] - pl["prb_tip"][ok]).mean(axis=0)
    out["relative deflection error (x, y, θ)"] = tuple(100 * err / defl)
    return out


def fig3(beam, models, out_path, progress, dofs=FIG3_DOFS):
    """Continuum shape vs PRB equilibria of 3, 4, 10, 30 DoF under 10 and 100 mN at 156°.

    Top row: the shapes; bottom row: the tip region magnified (the paper's inset).
    """
    psi = np.deg2rad(P.FIG3_ANGLE_DEG)
    fig, axes = plotting.figure(2, 2, aspect=0.95, height_ratios=[1.25, 1])
    s_fine = np.linspace(0, beam.length, 400)
    tip_errors = {}
    for col, f in enumerate(P.FIG3_FORCES_N):
        ax, axz = axes[0, col], axes[1, col]
        w = np.array([f * np.cos(psi), f * np.sin(psi), 0.0])
        cs = prbcas.solve_beam(beam, w)
        if not cs.success:
            raise RuntimeError(f"continuum solve failed for Fig. 3 load {w}: {cs.status}")
        xy = cs.shape(s_fine)
        ax.plot(xy[:, 0], xy[:, 1], color=plotting.CONTINUUM_COLOR, lw=2.4, label="continuum", zorder=1)
        errs = []
        for n in dofs:
            m = models[n]
            s = np.linspace(0, beam.length, n + 1)
            guess = inverse_kinematics(cs.shape(s))  # x, y, θ: chord angles on the tangent's branch
            eq = m.equilibrium(w, guess=guess)
            if not eq.success:
                raise RuntimeError(f"{n}-DoF equilibrium failed for Fig. 3 load {w}")
            pts = m.joints(eq.phi)
            d = float(np.hypot(*(eq.tip[:2] - cs.tip[:2])))
            errs.append(d)
            tip_errors[f"{1000 * f:g} mN, {n} DoF"] = d
            ax.plot(pts[:, 0], pts[:, 1], color=plotting.dof_color(n), lw=1.1, ls="--", marker="o",
                    markersize=2.5 if n < 30 else 1.2, label=f"PRB {n} DoF", zorder=2)
        ax.set_aspect("equal", adjustable="datalim")
        plotting.label(ax, "x", "mm", "y", "mm", title=f"f = {1000 * f:g} mN at ψ = {P.FIG3_ANGLE_DEG:g}°")
        half = max(1.3 * max(errs), 2e-3)
        plotting.zoom_panel(ax, axz, cs.tip[:2], half, connect=False)
        plotting.label(axz, "x", "mm", "y", "mm")
        axz.set_title(f"tip region: the grey square above,\nmagnified (±{half:.2g} mm)", fontsize=9)
        axz.tick_params(labelsize=7.5)
        axz.text(0.97, 0.03, "tip error |Δp|\n" + "\n".join(f"{n} DoF: {e:.1e} mm" for n, e in zip(dofs, errs)),
                 transform=axz.transAxes, fontsize=7, va="bottom", ha="right",
                 bbox=dict(boxstyle="round", fc="white", ec="0.7", alpha=0.9))
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=5, fontsize=8.5)
    fig.suptitle("CTR inner tube: continuum shape vs PRB equilibria under the same tip force (Fig. 3)",
                 fontsize=10.5)
    C.save_figure(fig, out_path)
    return tip_errors


def fig_stiffness(models, dofs, out_path):
    """k1 and k2 (N·m/rad) against DoF: Table IV and prbcas."""
    fig, ax = plotting.figure(aspect=0.6)
    n = np.array(dofs)
    for j, lab in ((0, "k1"), (1, "k2")):
        ours = [models[d].stiffness[j] / 1000 for d in dofs]
        paper = [P.TABLE_IV["rows"][lab][P.TABLE_IV["dofs"].index(d)] for d in dofs]
        col = plotting.series_color(j)
        ax.plot(n, ours, color=col, marker="o", label=f"{lab}, prbcas")
        ax.plot(n, paper, color=col, marker="s", ls="none", mfc="none", markersize=8, label=f"{lab}, paper (Table IV)")
    plotting.label(ax, "PRB degrees of freedom n", None, "joint stiffness", "N·m/rad",
                   title="CTR inner tube: PRB joint stiffness (Table IV)")
    ax.set_xticks(list(dofs))
    ax.legend()
    C.save_figure(fig, out_path)


def fig_errors(errors, dofs, out_path):
    """Eq. (16) errors against DoF, prbcas (lines) and Table V (open markers), log-log."""
    fig, axes = plotting.figure(1, 2, aspect=0.45)
    groups = ((("e_x", "e_x"), ("e_y", "e_y"), ("e_theta", "e_θ")),
              (("e_fx", "e_fx"), ("e_fy", "e_fy"), ("e_m", "e_m")))
    for ax, group, title in zip(axes, groups, ("position errors", "force errors")):
        for i, (key, lab) in enumerate(group):
            col = plotting.series_color(i)
            ax.loglog(dofs, [errors[d][key] for d in dofs], color=col, marker="o", label=f"{lab} prbcas")
            ax.loglog(dofs, [P.TABLE_V["rows"][key][P.TABLE_V["dofs"].index(d)] for d in dofs], color=col,
                      marker="s", ls=":", mfc="none", markersize=7, label=f"{lab} paper")
        plotting.label(ax, "DoF n", None, "error", "%", title=f"CTR: {title} (Table V)")
        ax.set_xticks(dofs)
        ax.set_xticklabels([str(d) for d in dofs])
        ax.minorticks_off()
        # below the axes, so that no legend hides a point (the paper's e_fy at n = 3, 4 sits low left)
        ax.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.2))
    C.save_figure(fig, out_path)


def distinct_loads_table(res_dir, beam, L, dofs, models, errors, progress) -> dict:
    """Tables IV and V refitted on ``L.unique()`` next to the paper's grid ``L``; returns the changes (%)."""
    U = L.unique()
    sol_u, models_u, errors_u = C.solve_fit_evaluate(beam, U, dofs, progress, "distinct loads")
    rows, change = [], {}
    for n in dofs:
        for key in _links.QUANTITIES:
            if key in ("k1", "k2"):
                j = int(key[1]) - 1
                grid, uniq = models[n].stiffness[j] / 1000, models_u[n].stiffness[j] / 1000
            else:
                grid, uniq = errors[n][key], errors_u[n][key]
            table = P.TABLE_IV if key in ("k1", "k2") else P.TABLE_V
            paper = table["rows"][key][table["dofs"].index(n)]
            rows.append([key, n, paper, grid, uniq, T.rel_diff(uniq, grid)])
            change[f"{key}, n={n}"] = T.rel_diff(uniq, grid)
    T.write_table(res_dir, "v_b_distinct_loads",
                  ["quantity", "dof", "paper", f"prbcas, paper's grid ({len(L)} loads)",
                   f"prbcas, distinct loads ({len(U)})", "change (%)"], rows,
                  "V-B: Tables IV and V on the distinct loads of the paper's grid",
                  f"The paper's polar grid repeats the f = 0 wrench at each of its ψ values and ψ = 2π repeats "
                  f"ψ = 0: of its {len(L)} loads {len(U)} are distinct (prbcas.LoadSet.unique). The repeats weigh "
                  "more in the sums of Eq. (14) and the means of Eq. (16). k1, k2 in N·m/rad, errors in %; "
                  "change = (distinct − grid)/|grid|. The reproduction (Tables IV, V) keeps the paper's grid, "
                  f"which is what its count {len(L)} means. "
                  f"Continuum failures on the distinct loads: {sol_u.n_failed}.")
    return {"n_distinct": len(U), "n_failed": sol_u.n_failed, "change_percent": change}


def main(quick: bool = False, progress: bool = True) -> dict:
    """Run study V-B; write tables to the results folder and figures; return a summary dict."""
    res_dir, fig_dir = C.output_dirs(quick)
    timing: dict = {}
    beam = prbcas.Beam.ctr_inner_tube()
    L = loads(quick)
    dofs = [3, 4] if quick else list(P.DOFS)
    C.say(progress, f"[V-B] {beam!r}: {len(L)} loads, DoF {dofs}")
    with C.timed(timing, "continuum"):
        sol = prbcas.solve_beams(beam, L, progress=progress)
    fig3_dofs = (3, 4) if quick else FIG3_DOFS
    fit_dofs = sorted(set(dofs) | set(fig3_dofs))
    with C.timed(timing, "fit"):
        models = dict(zip(fit_dofs, prbcas.fit_prb(beam, dof=fit_dofs, solution=sol)))
    errors = {}
    with C.timed(timing, "evaluate"):
        for n in C.progress_iter(dofs, progress, "V-B evaluate"):
            errors[n] = prbcas.evaluate(models[n], beam, solution=sol)
    grid_note = (f"Loads: {len(L)} ({'quick ' if quick else ''}polar grid f ∈ [0, 7.5] mN, ψ ∈ [0, 2π], "
                 f"m ∈ [0, 200] mN·mm); continuum failures: {sol.n_failed}.")
    k_cells, e_cells = T.write_comparisons(res_dir, ("table_IV", "table_V"), (P.TABLE_IV, P.TABLE_V), models, errors,
                                           grid_note,
                                           grid_note + " Errors by prbcas.evaluate defaults (see prbcas/metrics.py).")

    # force-error readings next to Table V
    with C.timed(timing, "readings"):
        readings = {n: force_error_readings(models[n], beam, sol) for n in dofs}
    rows = []
    for n in dofs:
        i = P.TABLE_V["dofs"].index(n)
        rows.append(["paper (Table V)", n] + [P.TABLE_V["rows"][k][i] for k in ("e_fx", "e_fy", "e_m")])
        for key, vals in readings[n].items():
            rows.append([key, n, *vals])
    T.write_table(res_dir, "v_b_force_error_readings", ["reading", "dof", "e_fx (%)", "e_fy (%)", "e_m (%)"], rows,
                  "V-B: force errors of Eq. (16) under each reading of ŵ and of the normaliser",
                  "Readings: wrench_estimate/force_normaliser of prbcas.evaluate. 'ik': J and Δφ at the "
                  "continuum-IK configuration (default); 'ik-jacobian': J there, Δφ from the chain's "
                  "equilibrium; 'equilibrium': both at the chain's equilibrium (≈ 0 by construction). "
                  "The last row per DoF is not a force error: it is the mean tip-pose error of the chain's "
                  "equilibrium divided by the mean tip displacement from the no-load pose (x, y, θ). "
                  "Left-out counts are summed over the table's models (every DoF).",
                  left_out=T.combined_left_out([errors[n] for n in dofs]))

    # extension 1: chord links, from the same continuum solutions
    with C.timed(timing, "chord_links"):
        chord_models, chord_errors = C.fit_and_evaluate(beam, sol, dofs, links="chord")
    _links.links_table(res_dir, "v_b_chord_links", "V-B CTR tube", P.TABLE_IV, P.TABLE_V,
                       ({n: models[n] for n in dofs}, errors), (chord_models, chord_errors), dofs, grid_note)
    # extension 2: Tables IV and V on the distinct loads of the paper's grid
    with C.timed(timing, "distinct_loads"):
        distinct = distinct_loads_table(res_dir, beam, L, dofs, models, errors, progress)

    with C.timed(timing, "figures"):
        _links.fig_e_x_links(dofs, [P.TABLE_V["rows"]["e_x"][P.TABLE_V["dofs"].index(n)] for n in dofs],
                             [errors[n]["e_x"] for n in dofs], [chord_errors[n]["e_x"] for n in dofs],
                             fig_dir / "chord_links_e_x.png",
                             f"CTR inner tube ({len(L)} loads): tip position error of Algorithm 2",
                             paper_label="paper (Table V)")
        tip_errors = fig3(beam, models, fig_dir / "fig3_ctr_shapes.png", progress, fig3_dofs)
        fig_stiffness(models, dofs, fig_dir / "v_b_stiffness.png")
        fig_errors(errors, dofs, fig_dir / "v_b_errors.png")
    summary = {
        "study": "V-B", "quick": quick, "n_loads": len(L), "n_failed": sol.n_failed,
        "stiffness_N_mm_per_rad": {n: models[n].stiffness.tolist() for n in fit_dofs},
        "errors": {n: {k: errors[n][k] for k in prbcas.planar.metrics.ERROR_KEYS} for n in dofs},
        "worst_stiffness_cell": T.worst(k_cells), "worst_error_cell": T.worst(e_cells),
        "force_error_readings": readings, "fig3_tip_errors_mm": tip_errors, "timing_s": timing,
        "chord_links": {"stiffness_N_mm_per_rad": {n: chord_models[n].stiffness.tolist() for n in dofs},
                        "errors": {n: {k: chord_errors[n][k] for k in prbcas.planar.metrics.ERROR_KEYS} for n in dofs},
                        "e_x_arc_over_chord": _links.ratio_summary(errors, chord_errors)},
        "distinct_loads": distinct,
    }
    done = (f"[V-B] done in {sum(timing.values()):.1f} s; worst stiffness "
            f"{T.worst(k_cells).get('rel_diff', float('nan')):+.2f}%")
    return C.finish(res_dir, NAME, summary, progress, done)


if __name__ == "__main__":
    sys.exit(C.run(main))
