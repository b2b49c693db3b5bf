"""Case study V-D: the straight catheter with stiffness decreasing along its length — Tables VIII, IX.

Member (``Beam.variable_stiffness_catheter()``): the V-A catheter with EI(s) = EI·(1 − s/(2S)),
EI = 350 MPa × 4.91e-2 mm⁴ at the base, half of it at the tip. Loads: "under a similar loading
condition" as V-A, so V-A's 3410 polar loads.

Table VIII is about 4× Table I although the member is softer than V-A's everywhere. The script
finds the base rigidity EI_0 that Table VIII implies (the factor under which every printed cell
rounds to prbcas's stiffness, :func:`_common.implied_scale`), re-solves with it and writes Tables
VIII-IX again, labelled as computed with the implied value, not the stated one.

Run ``python -m studies.v_d_variable_stiffness [--quick] [--out DIR]``.
"""

from __future__ import annotations

import sys

import numpy as np

import prbcas
from prbcas import plotting
from studies import _common as C
from studies import _tables as T
from studies import paper_values as P
from studies import v_a_catheter

NAME = "v_d_variable_stiffness"


def beam_with_base_EI(EI0: float, S: float = 50.0) -> prbcas.Beam:
    """The V-D member with base rigidity ``EI0`` (N·mm²): EI(s) = EI0·(1 − s/(2S))."""
    return prbcas.Beam(S, f"{EI0!r}*(1 - s/(2*{S:g}))", 0.0, name=f"variable-stiffness catheter, EI0 = {EI0:.4g}")


def fig_stiffness(models, dofs, out_path, models_imp=None):
    """k_i (N·m/rad) against joint position, prbcas (stated and implied EI0) vs Table VIII."""
    from matplotlib.lines import Line2D

    shown = [n for n in (3, 10, 20) if n in dofs] or list(dofs)
    fig, ax = plotting.figure(aspect=0.6)
    for n in shown:
        m = models[n]
        s = np.concatenate([[0.0], np.cumsum(m.lengths)[:-1]])
        col = plotting.dof_color(n)
        j = P.TABLE_VIII["dofs"].index(n)
        paper = [P.TABLE_VIII["rows"][f"k{i + 1}"][j] for i in range(n)]
        ax.plot(s, paper, color=col, marker="s", ls="none", mfc="none", markersize=6)
        ax.plot(s, m.stiffness / 1000, color=col, marker="o", markersize=3, lw=1.2)
        if models_imp is not None:
            ax.plot(s, models_imp[n].stiffness / 1000, color=col, ls="--", lw=1)
    ax.set_yscale("log")
    plotting.label(ax, "joint position s_i", "mm", "joint stiffness k_i", "N·m/rad",
                   title="Variable-stiffness catheter: joint stiffness (Table VIII)")
    handles = [Line2D([], [], color=plotting.dof_color(n), lw=3, label=f"{n} DoF") for n in shown]
    handles += [Line2D([], [], color="0.3", marker="s", ls="none", mfc="none", label="paper (Table VIII)"),
                Line2D([], [], color="0.3", marker="o", markersize=3, label="prbcas, stated EI0 = 17.2 N·mm²")]
    if models_imp is not None:
        handles.append(Line2D([], [], color="0.3", ls="--", label="prbcas, EI0 implied by Table VIII"))
    ax.legend(handles=handles, fontsize=7.5, ncol=2, loc="upper right")
    C.save_figure(fig, out_path)


def main(quick: bool = False, progress: bool = True) -> dict:
    """Run study V-D; write tables and a figure; return a summary dict."""
    res_dir, fig_dir = C.output_dirs(quick)
    timing: dict = {}
    beam = prbcas.Beam.variable_stiffness_catheter()
    EI0 = float(beam.EI(0.0))
    L = v_a_catheter.loads(quick)
    dofs = [3, 4] if quick else list(P.DOFS)
    C.say(progress, f"[V-D] {beam!r}: {len(L)} loads, DoF {dofs}")
    with C.timed(timing, "tables"):
        sol, models, errors = C.solve_fit_evaluate(beam, L, dofs, progress, "V-D")
    note = (f"Loads: {len(L)} ({'quick ' if quick else ''}V-A polar grid); EI(s) = {EI0:.4g}·(1 − s/(2S)) N·mm² "
            f"as stated; continuum failures: {sol.n_failed}.")
    tables = (P.TABLE_VIII, P.TABLE_IX)
    k_cells, e_cells = T.write_comparisons(res_dir, ("table_VIII", "table_IX"), tables, models, errors, note)

    sc = T.implied_scale(k_cells, skip_rows=("k1",))
    EI0_imp = EI0 * sc["estimate"]
    with C.timed(timing, "implied_EI0"):
        beam_imp = beam_with_base_EI(EI0_imp)
        _, models_imp, errors_imp = C.solve_fit_evaluate(beam_imp, L, dofs, progress, "V-D implied EI0")
    ratios = np.array(sc["per_cell"])
    note_imp = (f"Not the paper's stated parameters: EI0 = {EI0_imp:.4g} N·mm², the base rigidity Table VIII implies "
                f"(factor {sc['estimate']:.4f} on the stated {EI0:.4g}, from the non-base joints k2..kn; "
                f"all those cells consistent: {sc['consistent']}, "
                f"interval {EI0 * sc['interval'][0]:.4g}-{EI0 * sc['interval'][1]:.4g} N·mm²). Same loads.")
    k_imp, e_imp = T.write_comparisons(res_dir, ("table_VIII_implied_EI", "table_IX_implied_EI"), tables, models_imp,
                                       errors_imp, note_imp)
    T.write_table(res_dir, "v_d_implied_EI", ["quantity", "value"],
                  [["stated EI0 (N·mm²)", EI0], ["implied factor (estimate)", sc["estimate"]],
                   ["implied factor, interval low", sc["interval"][0]],
                   ["implied factor, interval high", sc["interval"][1]],
                   ["paper/prbcas ratio, min over cells", float(ratios.min())],
                   ["paper/prbcas ratio, max over cells", float(ratios.max())],
                   ["implied EI0 (N·mm²)", EI0_imp]],
                  "V-D: base flexural rigidity implied by Table VIII")
    with C.timed(timing, "figures"):
        fig_stiffness(models, dofs, fig_dir / "v_d_stiffness.png", models_imp)
    summary = {
        "study": "V-D", "quick": quick, "n_loads": len(L), "n_failed": sol.n_failed, "EI0": EI0,
        "implied_factor": sc, "implied_EI0": EI0_imp,
        "stiffness_N_mm_per_rad": {n: models[n].stiffness.tolist() for n in dofs},
        "errors": {n: {k: errors[n][k] for k in prbcas.planar.metrics.ERROR_KEYS} for n in dofs},
        "worst_stiffness_cell": T.worst(k_cells), "worst_error_cell": T.worst(e_cells),
        "worst_stiffness_cell_implied": T.worst(k_imp), "worst_error_cell_implied": T.worst(e_imp),
        "timing_s": timing,
    }
    return C.finish(res_dir, NAME, summary, progress, f"[V-D] done in {sum(timing.values()):.1f} s")


if __name__ == "__main__":
    sys.exit(C.run(main))
