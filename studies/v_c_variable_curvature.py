"""Case study V-C: a tube whose radius of curvature varies linearly — Tables VI and VII.

Member (``Beam.variable_curvature_tube()``): the V-B inner tube (EI of Table III, S = 27 mm) with
r(s) = a·s + b, 27 mm at the base and 9 mm at the tip, i.e. κ0(s) = 1/(27 − 18·s/S) 1/mm.
Loads: "the loading condition and all the other parameters are similar to" V-B, so the same 6820
polar loads f ∈ [0, 7.5] mN × ψ ∈ [0, 2π] × m ∈ [0, 200] mN·mm (11·31·20).

Run ``python -m studies.v_c_variable_curvature [--quick] [--out DIR]``.
"""

from __future__ import annotations

import sys

import numpy as np

import prbcas
from prbcas import plotting
from studies import _common as C
from studies import _tables as T
from studies import paper_values as P
from studies import v_b_ctr

NAME = "v_c_variable_curvature"


def fig_stiffness_profile(models, dofs, beam, out_path):
    """k_i·l_i (N·mm²) against the joint's arc length: the 'EI seen by each joint'."""
    fig, ax = plotting.figure(aspect=0.55)
    for n in dofs:
        m = models[n]
        s = np.concatenate([[0.0], np.cumsum(m.lengths)[:-1]])
        ax.plot(s, m.stiffness * m.lengths, color=plotting.dof_color(n), marker="o", markersize=3, label=f"{n} DoF")
    ax.axhline(float(beam.EI(0.0)), color="0.4", ls=":", label="EI")
    ax.axhline(2 * float(beam.EI(0.0)), color="0.6", ls="--", label="2·EI")
    plotting.label(ax, "joint position s_i", "mm", "k_i · l_i", "N·mm²",
                   title="Variable-curvature tube: joint stiffness × segment length")
    ax.legend(ncol=3, fontsize=8)
    C.save_figure(fig, out_path)


def main(quick: bool = False, progress: bool = True) -> dict:
    """Run study V-C; write tables and a figure; return a summary dict."""
    res_dir, fig_dir = C.output_dirs(quick)
    timing: dict = {}
    beam = prbcas.Beam.variable_curvature_tube()
    L = v_b_ctr.loads(quick)
    dofs = [3, 4] if quick else list(P.DOFS)
    C.say(progress, f"[V-C] {beam!r}: {len(L)} loads, DoF {dofs}")
    with C.timed(timing, "tables"):
        sol, models, errors = C.solve_fit_evaluate(beam, L, dofs, progress, "V-C")
    theta0 = float(sol.unloaded.tip[2])
    note = (f"Loads: {len(L)} ({'quick ' if quick else ''}V-B polar grid); r(s) = 27 − 18·s/S mm; "
            f"no-load tip angle θ_t^0 = {theta0:.4f} rad (the e_θ normaliser); continuum failures: {sol.n_failed}.")
    k_cells, e_cells = T.write_comparisons(res_dir, ("table_VI", "table_VII"), (P.TABLE_VI, P.TABLE_VII), models,
                                           errors, note,
                                           note + " Table VII's e_θ for DoF 4-20 repeats Table V's digit for digit.")
    with C.timed(timing, "figures"):
        fig_stiffness_profile(models, dofs, beam, fig_dir / "v_c_stiffness_profile.png")
    summary = {
        "study": "V-C", "quick": quick, "n_loads": len(L), "n_failed": sol.n_failed, "theta0": theta0,
        "stiffness_N_mm_per_rad": {n: models[n].stiffness.tolist() for n in dofs},
        "errors": {n: {k: errors[n][k] for k in prbcas.planar.metrics.ERROR_KEYS} for n in dofs},
        "worst_stiffness_cell": T.worst(k_cells), "worst_error_cell": T.worst(e_cells), "timing_s": timing,
    }
    return C.finish(res_dir, NAME, summary, progress, f"[V-C] done in {sum(timing.values()):.1f} s")


if __name__ == "__main__":
    sys.exit(C.run(main))
