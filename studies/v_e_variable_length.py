"""Case study V-E: the variable-length pre-curved tube — k1 and k2 of 30-DoF models against length,
the power law k = κ·s^(−σ) of Eq. (17), and Fig. 8.

Member: the V-B inner tube (EI of Table III, radius of curvature 27 mm) cut to lengths
S = 10, 12.5, …, 40 mm (13 lengths; the paper's Fig. 8 spans a similar range around V-B's 27 mm).
For each length the 30-DoF equal-length model is fitted by Algorithm 2 under V-B's 6820 polar loads
(same member, same loading conditions), and k1, k2 = the first and the (mean) remaining joint
stiffness are recorded. Eq. (17) is fitted by linear least squares on log k = log κ − σ·log s; the
fit quality is R² in log space and the largest relative residual |k_fit/k − 1|.

Reference: for a uniform member under pure moments, Eq. (14) gives k1 = 2EI/l and k_i = EI/l with
l = s/n, i.e. κ = 2nEI (k1), nEI (k2) and σ = 1 exactly; the fitted values are compared with it.

Run ``python -m studies.v_e_variable_length [--quick] [--out DIR]``.
"""

from __future__ import annotations

import sys

import numpy as np

import prbcas
from prbcas import plotting
from studies import _common as C
from studies import _tables as T
from studies import v_b_ctr

NAME = "v_e_variable_length"
DOF = 30
RADIUS = 27.0


def lengths(quick: bool) -> np.ndarray:
    """Member lengths (mm): 10 to 40 in steps of 2.5 (quick: 10, 25, 40)."""
    return np.array([10.0, 25.0, 40.0]) if quick else np.arange(10.0, 40.0 + 1e-9, 2.5)


def tube(S: float) -> prbcas.Beam:
    """The V-B inner tube cut to length ``S`` (mm), radius of curvature 27 mm."""
    ref = prbcas.Beam.ctr_inner_tube()
    return prbcas.Beam(S, float(ref.EI(0.0)), 1.0 / RADIUS, name=f"CTR inner tube, S = {S:g} mm")


def power_fit(s: np.ndarray, k: np.ndarray) -> dict:
    """Least-squares fit of log k = log κ − σ log s (Eq. 17), with R² (log space) and residuals."""
    s, k = np.asarray(s, float), np.asarray(k, float)
    if s.size < 2 or (s <= 0).any() or (k <= 0).any():
        raise ValueError("power_fit needs >= 2 positive lengths and stiffness values")
    A = np.column_stack([np.ones_like(s), -np.log(s)])
    coef, *_ = np.linalg.lstsq(A, np.log(k), rcond=None)
    pred = A @ coef
    ss_res = float(((np.log(k) - pred) ** 2).sum())
    ss_tot = float(((np.log(k) - np.log(k).mean()) ** 2).sum())
    rel = np.exp(pred) / k - 1
    return {"kappa": float(np.exp(coef[0])), "sigma": float(coef[1]),
            "r2_log": 1 - ss_res / ss_tot if ss_tot > 0 else 1.0, "max_rel_residual": float(np.abs(rel).max())}


def main(quick: bool = False, progress: bool = True) -> dict:
    """Run study V-E; write the table and Fig. 8; return a summary dict."""
    res_dir, fig_dir = C.output_dirs(quick)
    timing: dict = {}
    n = 5 if quick else DOF
    L = v_b_ctr.loads(quick)
    S_all = lengths(quick)
    C.say(progress, f"[V-E] {len(S_all)} lengths × {len(L)} loads, {n} DoF")
    rows = []
    with C.timed(timing, "lengths"):
        for S in C.progress_iter(S_all, progress, "V-E lengths", total=len(S_all)):
            beam = tube(float(S))
            sol = prbcas.solve_beams(beam, L)
            m = prbcas.fit_prb(beam, dof=n, solution=sol)
            rows.append([float(S), m.stiffness[0], float(m.stiffness[1:].mean()),
                         float(np.ptp(m.stiffness[1:]) / m.stiffness[1:].mean()), sol.n_failed])
    arr = np.array(rows)
    EI = float(tube(10.0).EI(0.0))
    fits = {"k1": power_fit(arr[:, 0], arr[:, 1]), "k2": power_fit(arr[:, 0], arr[:, 2])}
    ref = {"k1": 2 * n * EI, "k2": n * EI}
    T.write_table(res_dir, "v_e_variable_length",
                  ["S (mm)", "k1 (N·mm/rad)", "k2 mean of k2..kn (N·mm/rad)", "k2..kn spread (relative)",
                   "continuum failures"],
                  rows, f"V-E: {n}-DoF stiffness against member length (V-B tube, {len(L)} loads per length)")
    fit_rows = [[key, f["kappa"], f["sigma"], f["r2_log"], 1 - f["r2_log"], f["max_rel_residual"], ref[key], 1.0,
                 T.rel_diff(f["kappa"], ref[key])] for key, f in fits.items()]
    T.write_table(res_dir, "v_e_power_law",
                  ["stiffness", "kappa (N·mm^(1+sigma)/rad)", "sigma", "R² (log-log)", "1 − R²", "max |k_fit/k − 1|",
                   "kappa, pure-moment reference", "sigma, reference", "kappa vs reference (%)"],
                  fit_rows, "V-E: Eq. (17) k = κ·s^(−σ) fitted by log-log least squares",
                  f"Reference: uniform member under pure moments, k1 = 2nEI/s and k_i = nEI/s (n = {n}, "
                  f"EI = {EI:.5g} N·mm²). The paper gives no κ or σ to compare with.")
    with C.timed(timing, "figure"):
        fig, ax = plotting.figure(aspect=0.6)
        s_fine = np.linspace(arr[0, 0], arr[-1, 0], 200)
        for j, key in enumerate(("k1", "k2")):
            col = plotting.series_color(j)
            f = fits[key]
            ax.plot(arr[:, 0], arr[:, 1 + j] / 1000, "o", color=col, label=f"{key}, prbcas ({n} DoF)")
            ax.plot(s_fine, f["kappa"] * s_fine ** (-f["sigma"]) / 1000, "-", color=col, lw=1.2,
                    label=f"{key} = {f['kappa'] / 1000:.4g}·s^(−{f['sigma']:.4f}), 1 − R² = {1 - f['r2_log']:.1e}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ticks = [10, 15, 20, 25, 30, 40]
        ax.set_xticks(ticks)
        ax.set_xticklabels([str(t) for t in ticks])
        from matplotlib.ticker import FormatStrFormatter, LogLocator
        ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 3.0, 5.0)))
        ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
        ax.yaxis.set_minor_formatter(FormatStrFormatter(""))
        ax.text(0.02, 0.03, "k in N·m/rad, s in mm", transform=ax.transAxes, fontsize=8, color="0.3")
        plotting.label(ax, "member length s", "mm", "joint stiffness", "N·m/rad",
                       title=f"Fig. 8: {n}-DoF PRB stiffness of a variable-length tube (Eq. 17 fit)")
        ax.legend(fontsize=8)
        C.save_figure(fig, fig_dir / "fig8_variable_length_stiffness.png")
    summary = {"study": "V-E", "quick": quick, "dof": n, "n_loads": len(L), "lengths_mm": S_all.tolist(),
               "k1": arr[:, 1].tolist(), "k2": arr[:, 2].tolist(), "fits": fits, "reference": ref,
               "n_failed": int(arr[:, 4].sum()), "timing_s": timing}
    C.write_json(res_dir / f"{NAME}.json", summary)
    C.say(progress, f"[V-E] done in {sum(timing.values()):.1f} s; sigma k1 {fits['k1']['sigma']:.4f}, "
                    f"k2 {fits['k2']['sigma']:.4f}")
    return summary


if __name__ == "__main__":
    sys.exit(C.run(main))
