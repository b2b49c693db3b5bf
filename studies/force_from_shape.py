"""Force from shape: the tip wrench of the CTR tube and the catheter from what a sensor sees.

The paper's stated future work ("interaction force estimation"). For each member at one load inside
the paper's range, seeded Monte-Carlo trials of Gaussian noise on:

* points with known arc lengths (markers: camera, fluoroscope), 3 to 50 of them;
* points with unknown arc lengths (a segmented centreline), 25;
* curvatures (a fibre-Bragg shape sensor), 3 to 50;
* the tip pose only (electromagnetic tracker), σ_θ = σ / (1 mm) rad, with the continuum model or
  the PRB chain (n = 10);

and methods: the continuum estimator (weighted least squares on the collocation model), the PRB
estimator (n = 3, 10, 20, one marker per joint, the chain fitted by Algorithm 2's inverse kinematics
and the wrench from K(φ − φ0) = Jᵀw) and the tip-only estimator. Every estimate starts from the unloaded
shape (nothing known about the load). Errors and bounds are in percent of the paper's load range:
|f| ≤ 7.5 mN and m ∈ [0, 0.2] N·mm for the CTR tube (V-B), |f| ≤ 4 mN and m ∈ [−0.25, 0.25] N·mm
for the catheter (V-A), taken as the largest magnitude of each component, (7.5 mN, 7.5 mN, 0.2 N·mm)
and (4 mN, 4 mN, 0.25 N·mm): the reading that reproduces the issue's Cramér-Rao table.

Outputs: ``force_from_shape`` (main table), ``force_from_shape_observability`` (the Cramér-Rao table of
issue 19, side by side), figures ``force_from_shape_error_vs_noise``, ``force_from_shape_error_vs_time``
and ``force_from_shape_observability``.

Run ``python -m studies.force_from_shape [--quick] [--out DIR]``.
"""

from __future__ import annotations

import sys
import time

import numpy as np

import prbcas
from prbcas.estimation import (
    PRBEstimator,
    SensorLayout,
    estimate_wrench_from_shape,
    estimate_wrench_from_tip,
    observability,
    plot_std_against_count,
)
from studies import _common as C
from studies import _tables as T

NAME = "force_from_shape"

MEMBERS = {
    "CTR tube": dict(beam=prbcas.Beam.ctr_inner_tube, wrench=(0.003, -0.005, 0.1), range=(0.0075, 0.0075, 0.2),
                     loads=dict(f=(0.0, 0.0075, 6), psi=(0.0, 2 * np.pi, 13), m=(0.0, 0.2, 6))),
    "catheter": dict(beam=prbcas.Beam.catheter, wrench=(0.002, 0.003, -0.1), range=(0.004, 0.004, 0.25),
                     loads=dict(f=(0.0, 0.004, 6), psi=(0.0, 2 * np.pi, 13), m=(-0.25, 0.25, 6))),
}

#: Issue 19's Cramér-Rao table (25 sensors, s known; % of the load range), computed on main by
#: finite differences of solve_beam at a load the issue does not state (the catheter's rows match the
#: study load below, the CTR's points row holds at zero load and at the study load alike).
ISSUE_TABLE = {
    ("CTR tube", "points"): (402, 160, 72), ("CTR tube", "curvatures"): (19, 11, 2.5),
    ("catheter", "points"): (592, 9.7, 7.3), ("catheter", "curvatures"): (54, 0.7, 0.46),
}
SIGMA = {"points": 0.02, "curvatures": 1e-4}
NOISE = {"points": (0.005, 0.02, 0.1), "curvatures": (1e-5, 1e-4, 1e-3)}


def _curvature(beam, sol, s):
    return beam.curvature(s) + sol.moment(s) / beam.EI(s)


def run_case(beam, sol, kind, count, sigma, trials, rng, method="continuum", model=None, noise=1.0):
    """Monte-Carlo of one configuration: estimates, their std, success flags, seconds per estimate.

    ``noise`` scales the simulated noise (0: the noise-free observation, weighted by the same σ).
    """
    S = beam.length
    s = np.arange(1, count + 1) * S / count
    sh = sol.shape(s)
    prb = PRBEstimator(model, s, sigma) if method == "prb" and kind != "tip" else None
    W, SD, ok, times = [], [], [], []
    for _ in range(trials):
        if kind == "tip":
            cov = np.diag([sigma**2, sigma**2, (sigma / 1.0) ** 2])
            noisy = sol.tip + noise * rng.multivariate_normal(np.zeros(3), cov)
            t0 = time.perf_counter()
            est = (estimate_wrench_from_tip(beam, noisy, cov, method="prb", model=model) if model is not None
                   else estimate_wrench_from_tip(beam, noisy, cov))
        elif kind == "curvatures":
            k = _curvature(beam, sol, s) + noise * sigma * rng.standard_normal(count)
            t0 = time.perf_counter()
            est = estimate_wrench_from_shape(beam, curvatures=k, curvature_s=s, sigma_curvature=sigma)
        else:
            pts = sh[:, :2] + noise * sigma * rng.standard_normal((count, 2))
            t0 = time.perf_counter()
            if prb is not None:
                est = prb.estimate(np.concatenate([pts[:, 0], pts[:, 1]]))
            else:
                est = estimate_wrench_from_shape(beam, pts, s if kind == "points" else None, sigma)
        times.append(time.perf_counter() - t0)
        W.append(est.wrench)
        SD.append(est.std)
        ok.append(est.success)
    return np.array(W), np.array(SD), np.array(ok), float(np.median(times))


def _configs(quick):
    counts = (3, 10, 25) if quick else (3, 10, 20, 25, 50)
    mid = {k: v[1] for k, v in NOISE.items()}
    out = []
    for kind in ("points", "curvatures"):
        for sig in NOISE[kind]:
            out.append(("continuum", kind, 25, sig))
        out += [("continuum", kind, c, mid[kind]) for c in counts if c != 25]
    out += [("continuum", "points-unknown-s", 25, mid["points"])]
    out += [("tip", "tip", 1, sig) for sig in NOISE["points"]]
    for n in ((3, 10) if quick else (3, 10, 20)):
        out += [(f"PRB n={n}", "points", n, sig) for sig in NOISE["points"]]
    out += [("PRB n=10", "tip", 1, sig) for sig in NOISE["points"]]
    return out


def main(quick: bool = False, progress: bool = True) -> dict:
    """Run the study; write the tables and figures; return a summary dict."""
    res_dir, fig_dir = C.output_dirs(quick)
    trials = 3 if quick else 20
    rows, md_rows, plot_data, time_rows = [], [], {}, []
    obs_rows, obs_md = [], []
    for member, spec in MEMBERS.items():
        beam, w = spec["beam"](), np.array(spec["wrench"])
        rng_scale = np.array(spec["range"])
        sol = prbcas.solve_beam(beam, w)
        loads = prbcas.LoadSet.polar(**(dict(f=(0, spec["range"][0], 3), psi=(0, 2 * np.pi, 5),
                                             m=spec["loads"]["m"][:2] + (3,)) if quick else spec["loads"]))
        dofs = sorted({int(m.split("=")[1]) for m, *_ in _configs(quick) if m.startswith("PRB")})
        models = dict(zip(dofs, prbcas.fit_prb(beam, loads, dof=dofs)))
        rng = np.random.default_rng(19)
        for method, kind, count, sigma in C.progress_iter(_configs(quick), progress, f"force from shape, {member}"):
            model = models[int(method.split("=")[1])] if method.startswith("PRB") else None
            W, SD, ok, t = run_case(beam, sol, kind, count, sigma, trials, rng,
                                    "prb" if model is not None else "continuum", model)
            # noise-free error: the method's bias (model error of the PRB, ~0 for the continuum)
            W0, _, ok0, _ = run_case(beam, sol, kind, count, sigma, 1, rng, "prb" if model is not None else "continuum",
                                     model, noise=0.0)
            good = ok & np.isfinite(W).all(axis=1)
            err = np.sqrt(np.mean((W[good] - w) ** 2, axis=0)) / rng_scale * 100 if good.any() else np.full(3, np.nan)
            sd = np.median(SD[good], axis=0) / rng_scale * 100 if good.any() else np.full(3, np.nan)
            bias = np.abs(W0[0] - w) / rng_scale * 100
            label = {"points": "points, s known", "points-unknown-s": "points, s unknown",
                     "curvatures": "curvatures", "tip": "tip pose"}[kind]
            rows.append([member, method, label, count, sigma, *err, *sd, *bias, int(good.sum()), trials])
            time_rows.append([member, method, label, count, sigma, t * 1e3])
            md_rows.append([member, method, label, count, T.fmt(sigma, 2),
                            " / ".join(T.fmt(v, 3) for v in err), " / ".join(T.fmt(v, 3) for v in sd),
                            " / ".join(T.fmt(v, 2) for v in bias), f"{int(good.sum())}/{trials}"])
            plot_data.setdefault(member, []).append((method, label, count, sigma, err, sd, t))
        # the Cramér-Rao table of the issue, at zero load and at the study's load
        for kind in ("points", "curvatures"):
            for load_name, load in (("zero load", np.zeros(3)), ("study load", w)):
                ob = observability(beam, load, SensorLayout(kind, SIGMA[kind], 25))
                pct = 100 * ob.std / rng_scale
                issue = ISSUE_TABLE[(member, kind)]
                obs_rows.append([member, kind, SIGMA[kind], load_name, *load, *pct, *issue])
                obs_md.append([member, f"{kind}, σ = {SIGMA[kind]:g}", load_name,
                               " / ".join(T.fmt(v, 3) for v in pct), " / ".join(T.fmt(v, 3) for v in issue)])
        layouts = [SensorLayout("points", 0.02), SensorLayout("points", 0.02, s_known=False),
                   SensorLayout("curvatures", 1e-4)]
        fig = plot_std_against_count(beam, w, layouts, counts=(3, 5, 10, 25, 50) if quick else (3, 5, 10, 25, 50, 100),
                                     load_range=rng_scale,
                                     title=f"{member}: Cramér-Rao std against the number of sensors (evenly spread), "
                                           f"w = ({', '.join(f'{float(v):g}' for v in w)}) (N, N, N·mm)")
        C.save_figure(fig, fig_dir / f"{NAME}_observability_{member.split()[0].lower()}.png", dpi=120)
    cols = ["member", "method", "sensors", "count", "sigma",
            "rms_err_fx_pct", "rms_err_fy_pct", "rms_err_m_pct", "std_fx_pct", "std_fy_pct", "std_m_pct",
            "bias_fx_pct", "bias_fy_pct", "bias_m_pct", "successes", "trials"]
    md_cols = ["member", "method", "sensors", "count", "σ", "RMS error fx / fy / m (%)",
               "reported std fx / fy / m (%)", "noise-free error (%)", "ok"]
    notes = (f"{trials} seeded trials per row, every estimate from the unloaded shape; percentages of the load "
             "range (7.5 mN, 7.5 mN, 0.2 N·mm) for the CTR tube, (4 mN, 4 mN, 0.25 N·mm) for the catheter. "
             "'reported std' is the median of the estimator's own .std; 'noise-free error' the error without "
             "noise (the PRB's model error). Failed estimates ('ok' below trials) are left out of the RMS and "
             "counted. Tip σ_θ = σ/(1 mm) rad. Times per estimate (machine-dependent) are written to "
             "timings/force_from_shape_timings, not here (the exported C PRB estimator: "
             "studies/benchmarks/force_estimation.py).")
    T.write_table(res_dir, NAME, cols, rows, "Force from shape: estimation error and bound", notes,
                  md_columns=md_cols, md_rows=md_rows)
    T.write_table(C.timings_dir(res_dir), f"{NAME}_timings", ["member", "method", "sensors", "count", "sigma",
                                                             "ms_per_estimate"], time_rows,
                  "Median wall time per estimate (ms, Python; machine-dependent, not committed)")
    T.write_table(res_dir, f"{NAME}_observability",
                  ["member", "kind", "sigma", "load", "fx", "fy", "m", "std_fx_pct", "std_fy_pct", "std_m_pct",
                   "issue_fx_pct", "issue_fy_pct", "issue_m_pct"], obs_rows,
                  "Cramér-Rao std (% of the load range), 25 sensors evenly spread at s_i = i·S/25, s known",
                  "prbcas.observability (AD sensitivities of the collocation) next to issue 19's table "
                  "(finite differences of solve_beam on main, load not stated). ∞: unobservable (a straight "
                  "member's axial force at zero deflection). 'study load': CTR (3, −5 mN, 0.1 N·mm), catheter "
                  "(2, 3 mN, −0.1 N·mm).",
                  md_columns=["member", "measurement", "load", "prbcas fx / fy / m (%)", "issue 19 fx / fy / m (%)"],
                  md_rows=obs_md)
    _figures(plot_data, fig_dir)
    return {"rows": len(rows), "trials": trials}


def _family(method, label):
    if label == "tip pose":
        return f"{'continuum' if method == 'tip' else method}, tip pose"
    if method == "continuum":
        return f"continuum, {label}"
    return "PRB, one marker per joint" if method.startswith("PRB") else label


def _figures(plot_data, fig_dir):
    """Error against noise (per component) and error of fy against time per estimate."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(14, 7.5), constrained_layout=True)
    for r, (member, data) in enumerate(plot_data.items()):
        series = {}
        for method, label, count, sigma, err, sd, _ in data:
            if (method == "continuum" and count != 25) or label == "points, s unknown":
                continue
            name = "continuum" if method == "tip" else method
            key = f"{name}, {label}" + (f", {count}" if method == "continuum" else "")
            x = sigma * (200 if label == "curvatures" else 1)  # 1e-4 1/mm drawn at 0.02
            series.setdefault(key, []).append((x, err, sd))
        for j, comp in enumerate(("fx", "fy", "m")):
            ax = axes[r, j]
            for k, (key, pts) in enumerate(series.items()):
                pts.sort(key=lambda p: p[0])
                x = np.array([p[0] for p in pts])
                e = np.array([p[1][j] for p in pts])
                held = ~np.isfinite(np.array([p[2][j] for p in pts]))
                line, = ax.loglog(x, e, "-", marker="o" if "curv" not in key else "s", label=key, color=f"C{k}")
                if held.any():
                    ax.loglog(x[held], e[held], "x", color="k", ms=9, mew=2,
                              label="held (std = ∞): error = |true value|" if k == 0 or j == 0 else None)
            ax.set_title(f"{member}: {comp}")
            ax.set_xlabel("point noise σ (mm); curvature noise σ × 200 (1/mm)")
            ax.set_ylabel(f"RMS error of {comp} (% of load range)")
            ax.grid(True, which="both", alpha=0.3)
        handles, labels = axes[r, 0].get_legend_handles_labels()
        uniq = dict(zip(labels, handles))
        axes[r, 0].legend(uniq.values(), uniq.keys(), fontsize=6.5)
    C.save_figure(fig, fig_dir / f"{NAME}_error_vs_noise.png", dpi=120)

    fig, axes = plt.subplots(1, 2, figsize=(13, 5), constrained_layout=True)
    for ax, (member, data) in zip(axes, plot_data.items()):
        fams = {}
        for method, label, count, sigma, err, _, t in data:
            if sigma not in (0.02, 1e-4):
                continue
            fams.setdefault(_family(method, label), []).append((t * 1e3, err[1], count if method != "tip" else None))
        for k, (fam, pts) in enumerate(fams.items()):
            pts.sort(key=lambda p: p[2] or 0)
            ax.loglog([p[0] for p in pts], [p[1] for p in pts], "-o" if len(pts) > 1 else "D", color=f"C{k}",
                      label=fam + (" (count annotated)" if len(pts) > 1 else ""))
            for tx, ey, c in pts:
                if c is not None and len(pts) > 1:
                    ax.annotate(str(c), (tx, ey), textcoords="offset points", xytext=(4, 3), fontsize=7, color=f"C{k}")
        ax.set_xlabel("time per estimate (ms, Python, median)")
        ax.set_ylabel("RMS error of fy (% of load range)")
        ax.set_title(f"{member}: σ = 0.02 mm (points, tip) / 1e-4 1/mm (curvatures)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    C.save_figure(fig, fig_dir / f"{NAME}_error_vs_time.png", dpi=120)


if __name__ == "__main__":
    sys.exit(C.run(main))
