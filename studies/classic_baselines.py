"""Classic fixed-parameter PRB models (Howell 1R, Su 3R, Chen 3R) against Algorithm 2 (issue 9).

A straight uniform cantilever (the catheter of Section V-A, S = 50 mm, EI = 17.185 N·mm²; every
result below is dimensionless, so the member only sets the units) is loaded at its tip by

* end forces P at angles ψ = 45°, 90°, 120°, 150° from the x axis (the paper's ψ of Eq. 1), with
  α² = P·S²/EI from 0.25 to 10, and
* end moments M with β = M·S/EI from π/40 to π (tip rotation up to 180°).

ψ = 90° is the design load of all three classic models; 45° is tension-dominated, 120° and 150°
are compression-dominated with a transverse component, where the tip rotates past 90°. ψ = 180°
(pure axial compression) is left out: a straight member stays straight below the buckling load
α² = π²/4 and then has two mirror-image branches, so the answer of any model depends on the branch
its solver picks, not on its accuracy. ψ in (180°, 360°) mirrors 360° − ψ for a straight member.

Errors per load q (percent): |Δx|/S, |Δy|/S (the summands of Eq. 16 e_x, e_y) and |Δp|/S, the
distance between the continuum tip and the PRB chain's equilibrium tip. The chain equilibria come
from :func:`prbcas.evaluate` (Newton from the continuum IK, residual-checked); every one is also
checked for stability (positive-definite Hessian of the chain's potential). The continuum ground
truth is itself checked against Bisshopp–Drucker (ψ = 90°), the circular arc (moments) and solve_ivp
shooting along the load path (the other angles).

Algorithm 2 (:func:`prbcas.fit_prb`, n = 1, 3, 5, 10, equal segments) is fitted once on the whole
load set of this study (all five load cases, all magnitudes) and evaluated on the same loads, as
the paper does for its tables. The classic models use their published coefficients
(:mod:`prbcas.planar.fit.classic`).

Writes ``studies/results/classic_baselines.{csv,md}`` and ``figures/classic_baselines.png``
(``--quick``: fewer loads, ``classic_baselines_quick.*`` in ``studies/results/quick/``).
Run ``python -m studies.classic_baselines [--quick] [--out DIR]`` (≈ 15 s).
"""

from __future__ import annotations

import csv
import io
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, root_scalar
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

import prbcas
from prbcas.planar.chain import chain_functions
from prbcas.planar.fit.classic import chen_3r, howell_1r, su_3r
from studies import _common as C

FORCE_ANGLES_DEG = (45.0, 90.0, 120.0, 150.0)
ALPHA2_MAX = 10.0
BETA_MAX = np.pi
DOFS = (1, 3, 5, 10)
#: Error thresholds (percent of S) for the "load range within" tables.
THRESHOLDS = (1.0, 2.0)


def load_cases(beam: prbcas.Beam, count: int) -> tuple[prbcas.LoadSet, np.ndarray, np.ndarray, list[str]]:
    """The study's loads: ``count`` magnitudes per force angle and for the end moment.

    Returns the LoadSet, the case index of each load, its dimensionless magnitude (α² or β) and
    the case labels.
    """
    S, EI = beam.length, float(beam.EI(0.0))
    labels, rows, case, mag = [], [], [], []
    alpha2 = np.linspace(ALPHA2_MAX / 40, ALPHA2_MAX, count)
    for c, psi in enumerate(FORCE_ANGLES_DEG):
        labels.append(f"force psi={psi:g} deg")
        P = alpha2 * EI / S**2
        t = np.radians(psi)
        rows.append(np.column_stack([P * np.cos(t), P * np.sin(t), np.zeros(count)]))
        case += [c] * count
        mag.append(alpha2)
    beta = np.linspace(BETA_MAX / 40, BETA_MAX, count)
    labels.append("moment")
    rows.append(np.column_stack([np.zeros(count), np.zeros(count), beta * EI / S]))
    case += [len(FORCE_ANGLES_DEG)] * count
    mag.append(beta)
    return prbcas.LoadSet(np.vstack(rows)), np.array(case), np.concatenate(mag), labels


def bisshopp_drucker(alpha2: float) -> tuple[float, float]:
    """(x/S, y/S) of the tip of a uniform cantilever under a vertical end force (DESIGN.md)."""
    a = np.sqrt(alpha2)

    def res(t0):
        m = (1 + np.sin(t0)) / 2
        return ellipk(m) - ellipkinc(np.arcsin(1 / np.sqrt(2 * m)), m) - a

    t0 = brentq(res, 1e-14, np.pi / 2 - 1e-14, xtol=1e-15)
    m = (1 + np.sin(t0)) / 2
    phi1 = np.arcsin(1 / np.sqrt(2 * m))
    return np.sqrt(2 * np.sin(t0)) / a, 1 - (2 / a) * (ellipe(m) - ellipeinc(phi1, m))


def shooting_tips(S: float, EI: float, wrenches: np.ndarray) -> np.ndarray:
    """(x, y) tips of a straight uniform cantilever along a load path, by shooting (solve_ivp).

    θ′ = m/EI, m′ = fx sin θ − fy cos θ, x′ = cos θ, y′ = sin θ; θ = x = y = 0 at s = 0, m(S) = m_t.
    The unknown base moment m(0) is found by the secant method from the previous load's value,
    scaled by the load ratio (``wrenches`` ordered by increasing magnitude along one direction),
    so that the loaded branch is followed rather than any other root.
    """
    out, m_prev, mag_prev = [], None, None
    for w in wrenches:
        fx, fy, mt = w

        def run(m0, fx=fx, fy=fy):
            rhs = lambda s, u: [u[1] / EI, fx * np.sin(u[0]) - fy * np.cos(u[0]), np.cos(u[0]), np.sin(u[0])]  # noqa: E731
            return solve_ivp(rhs, (0, S), [0, m0, 0, 0], method="DOP853", rtol=1e-12, atol=1e-13)

        mag_w = np.linalg.norm(w)
        guess = (mt + fy * S) if m_prev is None else m_prev * mag_w / mag_prev
        r = root_scalar(lambda m0, mt=mt: run(m0).y[1, -1] - mt, x0=guess, x1=guess * 1.001, method="secant",
                        xtol=1e-14 * max(abs(guess), 1e-12))
        if not r.converged:
            raise RuntimeError(f"shooting did not converge for w = {w}")
        m_prev, mag_prev = r.root, mag_w
        out.append(run(r.root).y[2:, -1])
    return np.array(out)


def check_ground_truth(beam, sol, case, mag) -> dict:
    """Largest deviation (percent of S) of the continuum tips from independent references.

    Bisshopp–Drucker at ψ = 90°, the circular arc under moments, solve_ivp shooting along the
    load path at the other force angles.
    """
    S, EI = beam.length, float(beam.EI(0.0))
    vert = np.flatnonzero(case == FORCE_ANGLES_DEG.index(90.0))
    ref = np.array([bisshopp_drucker(mag[q]) for q in vert]) * S
    dev_force = np.hypot(*(sol.tips[vert, :2] - ref).T).max() / S * 100
    mom = np.flatnonzero(case == len(FORCE_ANGLES_DEG))
    b = mag[mom]
    arc = np.column_stack([np.sin(b) / b, (1 - np.cos(b)) / b]) * S
    dev_moment = np.hypot(*(sol.tips[mom, :2] - arc).T).max() / S * 100
    dev_shoot, n_shoot = 0.0, 0
    for c, psi in enumerate(FORCE_ANGLES_DEG):
        if psi == 90.0:
            continue
        idx = np.flatnonzero(case == c)
        idx = idx[np.argsort(mag[idx])]
        tips = shooting_tips(S, EI, sol.loads.wrenches[idx])
        dev_shoot = max(dev_shoot, np.hypot(*(sol.tips[idx, :2] - tips).T).max() / S * 100)
        n_shoot += idx.size
    return {"vertical_force": float(dev_force), "moment": float(dev_moment), "inclined": float(dev_shoot),
            "n_inclined": n_shoot}


def unstable(model: prbcas.PRBModel, phi: np.ndarray, W: np.ndarray) -> np.ndarray:
    """True where the chain equilibrium is not a minimum of its potential (Hessian not PD)."""
    H = chain_functions(model.dof)["residual_jacobian"]
    out = np.zeros(len(W), dtype=bool)
    for q in range(len(W)):
        h = np.asarray(H(phi[q], W[q], model.parameters))
        out[q] = np.linalg.eigvalsh(0.5 * (h + h.T)).min() <= 0
    return out


def models_for(beam, sol, loads, case) -> dict[str, prbcas.PRBModel]:
    """The compared models, in table order."""
    models = {
        "Howell 1R": howell_1r(beam),
        "Howell 1R (0.85/2.65)": howell_1r(beam, rounded=True),
        "Su 3R": su_3r(beam),
        "Chen 3R": chen_3r(beam),
    }
    fitted = prbcas.fit_prb(beam, dof=list(DOFS), solution=sol)
    for n, m in zip(DOFS, fitted):
        models[f"Algorithm 2, n={n}"] = m
    # The classic models were designed for (mostly) vertical forces: Algorithm 2 fitted on those only.
    vertical = loads.subset(case == FORCE_ANGLES_DEG.index(90.0))
    models["Algorithm 2, n=3, fit on ψ=90° only"] = prbcas.fit_prb(beam, vertical, dof=3)
    return models


def per_load_errors(model, beam, sol) -> dict:
    """Per-load |Δx|/S, |Δy|/S, |Δp|/S (percent), NaN where the chain equilibrium failed."""
    ev = prbcas.evaluate(model, beam, solution=sol, details=True)
    pl = ev["per_load"]
    S = beam.length
    d = pl["tip"][:, :2] - pl["prb_tip"][:, :2]
    ok = pl["equilibrium_ok"].copy()
    bad = unstable(model, pl["phi_eq"], pl["wrench"]) & ok
    ok &= ~bad
    out = {
        "dx": np.where(ok, 100 * np.abs(d[:, 0]) / S, np.nan),
        "dy": np.where(ok, 100 * np.abs(d[:, 1]) / S, np.nan),
        "dp": np.where(ok, 100 * np.hypot(d[:, 0], d[:, 1]) / S, np.nan),
        "n_failed": int((~pl["equilibrium_ok"]).sum()),
        "n_unstable": int(bad.sum()),
    }
    return out


def range_within(mag, err, threshold):
    """Largest magnitude m such that every load of magnitude <= m has err <= threshold (0 if none)."""
    order = np.argsort(mag)
    m, e = mag[order], err[order]
    above = np.flatnonzero(~(e <= threshold))
    if above.size == 0:
        return float(m[-1])
    return float(m[above[0] - 1]) if above[0] > 0 else 0.0


def summarise(models, errors, case, mag, labels) -> list[dict]:
    rows = []
    for name in models:
        e = errors[name]
        for c, label in enumerate(labels):
            sel = case == c
            rows.append({
                "model": name,
                "load_case": label,
                "magnitude": "beta=ML/EI" if label == "moment" else "alpha2=PL^2/EI",
                "max_magnitude": float(mag[sel].max()),
                "n_loads": int(sel.sum()),
                "e_x_percent": float(np.nanmean(e["dx"][sel])),
                "e_y_percent": float(np.nanmean(e["dy"][sel])),
                "mean_dp_percent": float(np.nanmean(e["dp"][sel])),
                "max_dp_percent": float(np.nanmax(e["dp"][sel])),
                **{f"range_within_{t:g}_percent": range_within(mag[sel], e["dp"][sel], t) for t in THRESHOLDS},
                "n_failed_or_unstable": int(np.isnan(e["dp"][sel]).sum()),
            })
    return rows


def write_csv(rows, path: Path):
    """The summary rows as CSV (floats to 6 significant figures, the csv module's CRLF line ends)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    C.atomic_write_text(path, buf.getvalue())


def _pivot(rows, models, labels, key, fmt):
    head = "| model | " + " | ".join(labels) + " |"
    sep = "|---|" + "---:|" * len(labels)
    lines = [head, sep]
    for name in models:
        cells = [fmt(next(r[key] for r in rows if r["model"] == name and r["load_case"] == lab)) for lab in labels]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


def write_markdown(rows, models, labels, meta, path: Path):
    short = [lab.replace("force psi=", "ψ = ").replace(" deg", "°") for lab in labels]
    short[-1] = "end moment"
    rows_s = [dict(r, load_case=short[labels.index(r["load_case"])]) for r in rows]
    f2 = lambda v: f"{v:.2f}"  # noqa: E731
    out = [
        "# Classic PRB models vs Algorithm 2 on a straight uniform cantilever",
        "",
        "Generated by `python -m studies.classic_baselines`"
        + (" (quick mode: fewer loads)" if meta["quick"] else "") + ".",
        "",
        f"Member: {meta['beam']}. Loads: end forces at ψ = {', '.join(f'{a:g}°' for a in FORCE_ANGLES_DEG)} "
        f"with α² = PS²/EI in [{ALPHA2_MAX / 40:g}, {ALPHA2_MAX:g}], and end moments with β = MS/EI in "
        f"[π/40, π]; {meta['per_case']} magnitudes per case, {meta['n_loads']} loads in all. "
        "Ground truth: prbcas's continuum solution (Newton on the collocated elastica); it deviates "
        f"from the Bisshopp–Drucker tip by at most {meta['gt']['vertical_force']:.1e} % of S at ψ = 90°, "
        f"from the circular arc by at most {meta['gt']['moment']:.1e} % of S under the moments, and from "
        f"solve_ivp shooting by at most {meta['gt']['inclined']:.1e} % of S on {meta['gt']['n_inclined']} "
        "loads at the other angles.",
        "",
        "Algorithm 2 is fitted (Eq. 14) once per n on all loads of this table and evaluated on the same "
        "loads. The classic models use their published coefficients (`prbcas.planar.fit.classic`). Howell's 1R "
        "values are those for a vertical force (n = 0); Howell publishes other γ, K_Θ for inclined forces "
        "and for an end moment (γ = 0.7346, K_Θ = 1.5164), not used here, so the 1R rows away from "
        "ψ = 90° show the cost of using the vertical-force model outside its design load.",
        "",
        "## Largest tip position error max_q |Δp|/S (%)",
        "",
        *_pivot(rows_s, models, short, "max_dp_percent", f2),
        "",
        "## Mean tip position error mean_q |Δp|/S (%)",
        "",
        *_pivot(rows_s, models, short, "mean_dp_percent", f2),
        "",
        "## Eq. (16) e_x / e_y (%), mean over the loads of each case",
        "",
    ]
    out += ["| model | " + " | ".join(short) + " |", "|---|" + "---:|" * len(short)]
    for name in models:
        cells = []
        for lab in short:
            r = next(r for r in rows_s if r["model"] == name and r["load_case"] == lab)
            cells.append(f"{r['e_x_percent']:.2f} / {r['e_y_percent']:.2f}")
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    for t in THRESHOLDS:
        out += [
            "",
            f"## Load range with |Δp|/S <= {t:g} % of S",
            "",
            "Largest α² (β for the moment) up to which every load of the case is within; "
            f"{ALPHA2_MAX / 40:g} (π/40) means only the smallest load, 0 none.",
            "",
            *_pivot(rows_s, models, short, f"range_within_{t:g}_percent", f2),
        ]
    out += [
        "",
        "Chain equilibria that failed or were unstable (left out of the statistics): "
        + (", ".join(f"{k}: {v}" for k, v in meta["n_bad"].items() if v) or "none") + ".",
        "Algorithm 2 stiffness k_i (N·mm/rad; EI/S = "
        f"{meta['EI_over_S']:.4f} N·mm/rad): "
        + "; ".join(f"{k}: {v}" for k, v in meta["alg2_k"].items()) + ".",
        "",
    ]
    C.atomic_write_text(path, "\n".join(out))


def plot(models, errors, case, mag, labels, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    style = {
        "Howell 1R": dict(color="tab:red", ls="-"),
        "Su 3R": dict(color="tab:blue", ls="-"),
        "Chen 3R": dict(color="tab:green", ls="-"),
        "Algorithm 2, n=1": dict(color="0.55", ls=":"),
        "Algorithm 2, n=3": dict(color="black", ls="--"),
        "Algorithm 2, n=5": dict(color="tab:purple", ls="-."),
        "Algorithm 2, n=10": dict(color="tab:orange", ls="--"),
    }
    fig, axes = plt.subplots(2, 3, figsize=(13, 8), sharey=True)
    axes = axes.ravel()
    for c, label in enumerate(labels):
        ax = axes[c]
        sel = case == c
        order = np.argsort(mag[sel])
        for name, st in style.items():
            y = errors[name]["dp"][sel][order]
            ax.plot(mag[sel][order], np.maximum(y, 1e-4), lw=1.6, label=name, **st)
        for t in THRESHOLDS:
            ax.axhline(t, color="0.6", lw=0.8, ls=(0, (1, 3)), zorder=0)
        if label == "moment":
            ax.set_title("end moment")
            ax.set_xlabel("β = M·S/EI (–)")
        else:
            ax.set_title(label.replace("force psi=", "end force at ψ = ").replace(" deg", "°"))
            ax.set_xlabel("α² = P·S²/EI (–)")
        ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
        ax.set_ylim(1e-3, 1e2)
        if c % 3 == 0:
            ax.set_ylabel("tip position error |Δp|/S (%)")
    handles, names = axes[0].get_legend_handles_labels()
    axes[-1].axis("off")
    axes[-1].legend(handles, names, loc="center", fontsize=11, frameon=False,
                    title="Algorithm 2: fitted on all loads shown\ndotted lines: 1 % and 2 % of S")
    fig.suptitle("Straight uniform cantilever: tip position error of classic PRB models and Algorithm 2")
    fig.tight_layout()
    C.save_figure(fig, path, dpi=110)


def main(quick: bool = False, progress: bool = True) -> list[dict]:
    """Run the study and write its table and figure; returns the summary rows."""
    t0 = time.perf_counter()
    beam = prbcas.Beam.catheter()
    per_case = 10 if quick else 40
    loads, case, mag, labels = load_cases(beam, per_case)
    sol = prbcas.solve_beams(beam, loads)
    if sol.n_failed:
        raise RuntimeError(f"{sol.n_failed} continuum solves failed; the comparison needs all of them")
    gt = check_ground_truth(beam, sol, case, mag)
    models = models_for(beam, sol, loads, case)
    errors = {name: per_load_errors(m, beam, sol) for name, m in models.items()}
    rows = summarise(models, errors, case, mag, labels)
    res_dir, fig_dir = C.output_dirs(quick)
    suffix = "_quick" if quick else ""
    write_csv(rows, res_dir / f"classic_baselines{suffix}.csv")
    meta = {
        "quick": quick, "beam": repr(beam), "per_case": per_case, "n_loads": len(loads), "gt": gt,
        "n_bad": {k: v["n_failed"] + v["n_unstable"] for k, v in errors.items()},
        "alg2_k": {k: np.round(m.stiffness, 4).tolist() for k, m in models.items() if k.startswith("Alg")},
        "EI_over_S": float(beam.EI(0.0)) / beam.length, "time": time.perf_counter() - t0,
    }
    write_markdown(rows, models, labels, meta, res_dir / f"classic_baselines{suffix}.md")
    plot(models, errors, case, mag, labels, fig_dir / f"classic_baselines{suffix}.png")
    if progress:  # a wall time is not a result: printed, not stored
        print(f"classic baselines: {meta['time']:.1f} s (machine-dependent, not stored)")
    return rows


if __name__ == "__main__":
    sys.exit(C.run(main))
