"""Case study V-A: the straight catheter — Tables I and II and Figs. 4-7.

Member: E = 350 MPa, I = 4.91e-2 mm⁴ (EI = 17.185 N·mm²), S = 50 mm (``Beam.catheter()``).

Loads (3410, the paper's count): the paper gives only the ranges, |f| <= 4 mN and m ∈ [-250, 250]
mN·mm. We use the polar construction that V-B states explicitly, f ∈ [0, 4] mN (11 values) ×
ψ ∈ [0, 2π] (31 values) × m ∈ [-250, 250] mN·mm (10 values) = 3410: the same 11 × 31 force grid as
V-B's 6820 = 11·31·20, with half as many moment levels (the catheter's moment range is symmetric).
The Cartesian grid fx (11) × fy (31) × m (10) = 3410 is run as a sensitivity check.

Also written (see REPORT.md):

* ``v_a_implied_EI``: the flexural rigidity that Table I implies (the interval of EI for which every
  printed k2 rounds to prbcas's value scaled by EI) and Tables I-II recomputed with it, labelled as such.
* ``v_a_theta_readings``: e_θ of Table II under the candidate normalisers θ_ref of a straight member.
* ``v_a_grid_sensitivity``: polar vs Cartesian 3410-load grids.
* ``v_a_chord_links``: a labelled extension, Algorithm 2 with chord links (``fit_prb(...,
  links="chord")``) beside the paper and the arc-link reproduction. The catheter is straight, so
  every unloaded chord is its arc and the two agree to round-off (the table shows it).
* ``v_a_length_combinations``: the 3-DoF models over 82 segment-length combinations (Figs. 4-7). The
  paper does not list them; we take every (l1, l2, l3) in steps of S/15 with each segment between
  S/15 and 11·S/15: of the 91 positive compositions of 15 into three parts, the 9 in which one segment
  is at least 12·S/15 = 40 mm are left out, which leaves exactly 82. Index 1 is the equal split
  (5, 5, 5)·S/15, as in the paper ("the first case, i.e. identical segment lengths"); the others
  follow in lexicographic order of (l1, l2).

Run ``python -m studies.v_a_catheter [--quick] [--out DIR]``.
"""

from __future__ import annotations

import sys

import numpy as np

import prbcas
from prbcas import plotting
from studies import _common as C
from studies import _links
from studies import _tables as T
from studies import paper_values as P

NAME = "v_a_catheter"
STEPS = 15  # segment lengths in multiples of S/15
MAX_PART = 11  # each segment at most 11·S/15


def loads(quick: bool, kind: str = "polar") -> prbcas.LoadSet:
    """The 3410 loads (quick: 3·5·2 = 30 over the same ranges); ``kind`` "polar" or "cartesian"."""
    if kind == "polar":
        if quick:
            return prbcas.LoadSet.polar(f=(0, 0.004, 3), psi=(0, 2 * np.pi, 5), m=(-0.25, 0.25, 2))
        return prbcas.LoadSet.polar(f=(0, 0.004, 11), psi=(0, 2 * np.pi, 31), m=(-0.25, 0.25, 10))
    if kind == "cartesian":
        if quick:
            return prbcas.LoadSet.grid(fx=(-0.004, 0.004, 3), fy=(-0.004, 0.004, 5), m=(-0.25, 0.25, 2))
        return prbcas.LoadSet.grid(fx=(-0.004, 0.004, 11), fy=(-0.004, 0.004, 31), m=(-0.25, 0.25, 10))
    raise ValueError(f"kind must be 'polar' or 'cartesian', got {kind!r}")


def length_combinations(S: float, quick: bool = False) -> np.ndarray:
    """The 82 (l1, l2, l3) of Figs. 4-7 (mm): equal split first, then lexicographic (quick: 4 of them)."""
    parts = [(a, b, STEPS - a - b) for a in range(1, STEPS) for b in range(1, STEPS)
             if 1 <= STEPS - a - b and max(a, b, STEPS - a - b) <= MAX_PART]
    equal = (STEPS // 3,) * 3
    parts.remove(equal)
    combos = np.array([equal] + parts, dtype=float) * S / STEPS
    if quick:
        combos = combos[[0, 1, len(combos) // 2, -1]]
    return combos


def implied_EI(k_cells, EI: float) -> dict:
    """EI interval implied by Table I's non-base joints (k2..k_n): :func:`studies._tables.implied_scale` × EI."""
    sc = T.implied_scale(k_cells, skip_rows=("k1",))
    per_dof = {c["dof"]: EI * c["paper"] / c["prbcas"] for c in k_cells if c["row"] == "k2"}
    return {"interval": (EI * sc["interval"][0], EI * sc["interval"][1]), "consistent": sc["consistent"],
            "per_dof_from_k2": per_dof, "estimate": EI * sc["estimate"]}


def theta_readings(model, beam, sol) -> dict:
    """e_θ (percent) under candidate θ_ref readings for a straight member (θ_t^0 = 0)."""
    e = prbcas.evaluate(model, beam, solution=sol, details=True)
    pl = e["per_load"]
    ok = pl["equilibrium_ok"]
    th = pl["tip"][ok, 2]
    d = np.abs(th - pl["prb_tip"][ok, 2])
    nz = np.abs(th) > 1e-9
    return {
        "max|θ_t| (prbcas default)": e["e_theta"],
        "1 rad (|Δθ| in rad × 100)": 100 * d.mean(),
        "mean|θ_t|": 100 * d.mean() / np.abs(th).mean(),
        "per load |θ_t^q|": 100 * float(np.mean(d[nz] / np.abs(th[nz]))),
        "π/2": 100 * d.mean() / (np.pi / 2),
    }


def combination_study(beam, sol, combos, progress):
    rows = []
    for i, l in enumerate(C.progress_iter(combos, progress, "V-A 82 length combinations", total=len(combos))):
        m = prbcas.fit_prb(beam, dof=3, lengths=l, solution=sol)
        e = prbcas.evaluate(m, beam, solution=sol)
        rows.append([i + 1, *l, *(m.stiffness / 1000), *(e[k] for k in prbcas.planar.metrics.ERROR_KEYS)])
    return np.array(rows)


def _length_bars(ax, idx, arr, S, legend_kw):
    """Stacked bars of l1, l2, l3 per combination index (Fig. 4, and the key under Figs. 5-7)."""
    bottom = np.zeros(len(idx))
    for j in range(3):
        ax.bar(idx, arr[:, 1 + j], bottom=bottom, color=plotting.series_color(j), width=0.85, label=f"l{j + 1}")
        bottom += arr[:, 1 + j]
    ax.set_ylim(0, S)
    ax.legend(**legend_kw)


def figures_4_to_7(arr, fig_dir, S):
    """Fig. 4 (the combinations) and Figs. 5-7 (stiffness, errors per combination, each with its key)."""
    idx = arr[:, 0]
    fig, ax = plotting.figure(aspect=0.5)
    _length_bars(ax, idx, arr, S, dict(ncol=1, loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=8))
    plotting.label(ax, "combination index (1 = equal lengths)", None, "segment length", "mm",
                   title=f"Fig. 4: 3-DoF segment-length combinations, l1 + l2 + l3 = S = {S:g} mm")
    C.save_figure(fig, fig_dir / "fig4_catheter_length_combinations.png")

    specs = [
        ("fig5_catheter_combination_stiffness.png", (4, 5, 6), ("k1", "k2", "k3"), "joint stiffness", "N·m/rad",
         "Fig. 5: stiffness of the 3-DoF models", False),
        ("fig6_catheter_combination_position_errors.png", (7, 8, 9), ("e_x", "e_y", "e_θ"), "error", "%",
         "Fig. 6: position errors of the 3-DoF models", True),
        ("fig7_catheter_combination_force_errors.png", (10, 11, 12), ("e_fx", "e_fy", "e_m"), "error", "%",
         "Fig. 7: force errors of the 3-DoF models", True),
    ]
    for fname, cols, labels, yname, unit, title, logy in specs:
        # the key under the plot shows each index's lengths (Fig. 4 in small), so the figure reads alone
        fig, (ax, key) = plotting.figure(2, 1, aspect=0.62, sharex=True, height_ratios=[3, 1])
        for j, (c, lab) in enumerate(zip(cols, labels)):
            ax.plot(idx, arr[:, c], color=plotting.series_color(j), marker="o", markersize=3, lw=1, label=lab)
        if logy:
            ax.set_yscale("log")
        ax.axvline(1, color="0.5", lw=0.8, ls=":")
        plotting.label(ax, "", None, yname, unit, title=title)
        ax.legend(ncol=1, loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=8)
        _length_bars(key, idx, arr, S, dict(ncol=1, loc="upper left", bbox_to_anchor=(1.005, 1.15), fontsize=7,
                                            title="lengths", title_fontsize=7))
        plotting.label(key, "combination index (1 = equal lengths)", None, "l1, l2, l3", "mm")
        key.set_yticks([0, S / 2, S])
        C.save_figure(fig, fig_dir / fname)


def implied_EI_tables(res_dir, beam, L, dofs, k_cells, progress, timing) -> dict:
    """Tables I-II recomputed with the EI Table I implies (a labelled sensitivity) and ``v_a_implied_EI``.

    Returns the implied EI (:func:`implied_EI`) with the member, solution, models, errors and stiffness
    cells computed with it.
    """
    EI = float(beam.EI(0.0))
    imp = implied_EI(k_cells, EI)
    with C.timed(timing, "implied_EI"):
        beam_imp = prbcas.Beam(beam.length, imp["estimate"], 0.0, name="catheter with Table I's implied EI")
        sol_imp, models_imp, errors_imp = C.solve_fit_evaluate(beam_imp, L, dofs, progress, "implied EI")
    note_imp = (f"Not the paper's stated parameters: EI = {imp['estimate']:.4g} N·mm², the value Table I implies "
                f"(interval {imp['interval'][0]:.4g}-{imp['interval'][1]:.4g} N·mm² from the k2..kn cells; "
                f"stated EI = {EI:.4g} N·mm²). Same loads.")
    k_imp, _ = T.write_comparisons(res_dir, ("table_I_implied_EI", "table_II_implied_EI"), (P.TABLE_I, P.TABLE_II),
                                   models_imp, errors_imp, note_imp)
    T.write_table(res_dir, "v_a_implied_EI", ["dof", "EI implied by k2 (N·mm²)"],
                  [[d, v] for d, v in imp["per_dof_from_k2"].items()] + [["interval low", imp["interval"][0]],
                                                                        ["interval high", imp["interval"][1]]],
                  "V-A: flexural rigidity implied by Table I",
                  f"EI·k2_paper/k2_prbcas per DoF, and the intersection of the rounding intervals of every "
                  f"non-base joint cell (consistent: {imp['consistent']}). Stated EI = 350 × 4.91e-2 = {EI:.4g} N·mm².")
    return {"implied_EI": imp, "beam": beam_imp, "solution": sol_imp, "models": models_imp, "errors": errors_imp,
            "k_cells": k_imp}


def theta_table(res_dir, dofs, stated, implied) -> None:
    """``v_a_theta_readings``: e_θ under each candidate θ_ref, with the stated and the implied EI.

    ``stated`` and ``implied`` are (beam, solution, models, errors).
    """
    rows = []
    for n in dofs:
        i = P.TABLE_II["dofs"].index(n)
        pv = P.TABLE_II["rows"]["e_theta"][i]
        for tag, (b_, sol_, models_, _) in (("stated EI", stated), ("implied EI", implied)):
            for key, v in theta_readings(models_[n], b_, sol_).items():
                rows.append([n, tag, key, v, pv, T.rel_diff(v, pv)])
    T.write_table(res_dir, "v_a_theta_readings", ["dof", "EI", "theta_ref", "e_theta (%)", "paper (%)", "rel_diff (%)"],
                  rows, "V-A: e_θ of a straight member under candidate normalisers θ_ref",
                  "Eq. (16) divides by θ_t^0, the no-load tip angle, which is 0 for a straight member. "
                  "Left-out counts are summed over the table's models (stated and implied EI, every DoF).",
                  left_out=T.combined_left_out([*(stated[3][n] for n in dofs), *(implied[3][n] for n in dofs)]))


def grid_table(res_dir, beam, quick, dofs, models, errors, progress, timing) -> None:
    """``v_a_grid_sensitivity``: Tables I-II from the Cartesian 11 × 31 × 10 grid next to the polar one."""
    keys = prbcas.planar.metrics.ERROR_KEYS
    with C.timed(timing, "grid_sensitivity"):
        Lc = loads(quick, "cartesian")
        _, models_c, errors_c = C.solve_fit_evaluate(beam, Lc, dofs, progress, "cartesian")
    rows = []
    for n in dofs:
        for tag, ms, es in (("polar 11x31x10", models, errors), ("cartesian 11x31x10", models_c, errors_c)):
            rows.append([n, tag, ms[n].stiffness[0] / 1000, ms[n].stiffness[1] / 1000, *(es[n][k] for k in keys)])
    T.write_table(res_dir, "v_a_grid_sensitivity",
                  ["dof", "grid", "k1 (N·m/rad)", "k2 (N·m/rad)", *(f"{k} (%)" for k in keys)],
                  rows, "V-A: sensitivity of Tables I-II to the 3410-load grid (stated EI)",
                  "Left-out counts are summed over the table's models (both grids, every DoF).",
                  left_out=T.combined_left_out([*(errors[n] for n in dofs), *(errors_c[n] for n in dofs)]))


def combinations_table(res_dir, fig_dir, beam, sol, quick, progress, timing) -> dict:
    """The 3-DoF models over the 82 segment-length combinations (``v_a_length_combinations``, Figs. 4-7)."""
    combos = length_combinations(beam.length, quick)
    with C.timed(timing, "combinations"):
        arr = combination_study(beam, sol, combos, progress)
    cols = ["index", "l1 (mm)", "l2 (mm)", "l3 (mm)", "k1 (N·m/rad)", "k2 (N·m/rad)", "k3 (N·m/rad)",
            *(f"{k} (%)" for k in prbcas.planar.metrics.ERROR_KEYS)]
    exy = arr[:, 7] + arr[:, 8]
    best = {"e_x+e_y": int(arr[np.argmin(exy), 0]), "e_theta": int(arr[np.argmin(arr[:, 9]), 0])}
    best_lengths = {k: arr[v - 1, 1:4].tolist() for k, v in best.items()}
    T.write_table(res_dir, "v_a_length_combinations", cols, arr.tolist(),
                  f"V-A: 3-DoF models over {len(combos)} segment-length combinations (Figs. 4-7)",
                  f"Combination with the least e_x + e_y: {best['e_x+e_y']} (lengths {best_lengths['e_x+e_y']} mm); "
                  f"least e_θ: {best['e_theta']} (lengths {best_lengths['e_theta']} mm).")
    with C.timed(timing, "figures"):
        figures_4_to_7(arr, fig_dir, beam.length)
    return {"n_combinations": len(combos), "best_combination": best, "best_combination_lengths": best_lengths}


def main(quick: bool = False, progress: bool = True) -> dict:
    """Run study V-A; write tables and figures; return a summary dict."""
    res_dir, fig_dir = C.output_dirs(quick)
    timing: dict = {}
    beam = prbcas.Beam.catheter()
    EI = float(beam.EI(0.0))
    dofs = [3, 4] if quick else list(P.DOFS)
    L = loads(quick)
    C.say(progress, f"[V-A] {beam!r}: {len(L)} loads, DoF {dofs}")
    with C.timed(timing, "tables"):
        sol, models, errors = C.solve_fit_evaluate(beam, L, dofs, progress, "polar")
    note = (f"Loads: {len(L)} ({'quick ' if quick else ''}polar grid f ∈ [0, 4] mN × ψ ∈ [0, 2π] × "
            f"m ∈ [-250, 250] mN·mm); EI = {EI:.4g} N·mm² as stated; continuum failures: {sol.n_failed}.")
    k_cells, e_cells = T.write_comparisons(
        res_dir, ("table_I", "table_II"), (P.TABLE_I, P.TABLE_II), models, errors, note,
        note + " e_θ with θ_ref = max_q |θ_t^q| (straight member, see v_a_theta_readings).")

    # extension: chord links from the same continuum solutions (straight member: identical to arc links)
    with C.timed(timing, "chord_links"):
        chord_models, chord_errors = C.fit_and_evaluate(beam, sol, dofs, links="chord")
    _links.links_table(res_dir, "v_a_chord_links", "V-A catheter", P.TABLE_I, P.TABLE_II, (models, errors),
                       (chord_models, chord_errors), dofs,
                       note + " The catheter is straight: its chords are its arcs, so both columns agree to round-off.")
    imp = implied_EI_tables(res_dir, beam, L, dofs, k_cells, progress, timing)
    theta_table(res_dir, dofs, (beam, sol, models, errors),
                (imp["beam"], imp["solution"], imp["models"], imp["errors"]))
    grid_table(res_dir, beam, quick, dofs, models, errors, progress, timing)
    combinations = combinations_table(res_dir, fig_dir, beam, sol, quick, progress, timing)
    keys = prbcas.planar.metrics.ERROR_KEYS
    summary = {
        "study": "V-A", "quick": quick, "n_loads": len(L), "n_failed": sol.n_failed, "EI": EI,
        "implied_EI": imp["implied_EI"], "stiffness_N_mm_per_rad": {n: models[n].stiffness.tolist() for n in dofs},
        "errors": {n: {k: errors[n][k] for k in keys} for n in dofs},
        "worst_stiffness_cell": T.worst(k_cells), "worst_error_cell": T.worst(e_cells),
        "worst_stiffness_cell_implied_EI": T.worst(imp["k_cells"]),
        "chord_links_errors": {n: {k: chord_errors[n][k] for k in keys} for n in dofs},
        **combinations, "timing_s": timing,
    }
    return C.finish(res_dir, NAME, summary, progress, f"[V-A] done in {sum(timing.values()):.1f} s")


if __name__ == "__main__":
    sys.exit(C.run(main))
