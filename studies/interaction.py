"""Interaction forces: where the catheter is touched, and how hard, from what a sensor sees.

The paper's stated future work ("interaction force estimation of the HFMs with the environment";
its references [8], [23], [24]). The catheter of V-A (S = 50 mm, EI = 17.185 N·mm²) with its tip
free of load, touched

* once: f = (−5, 20) mN at s = 30 mm;
* twice: f₁ = (0, 15) mN at s = 20 mm and f₂ = (−3, −10) mN at s = 42 mm;

observed by 25 camera points at known arcs (σ = 0.005, 0.02, 0.05 mm) or by 25 curvature sensors
(a fibre-Bragg array, σ_κ = 1e-5, 4e-5, 1e-4 1/mm). Every observation comes from
:func:`prbcas.solve_beam` with the point loads (a knot at each contact), and every estimate from
:func:`prbcas.estimate_contact_forces` starting from nothing (its own starts along the member).
Per case and noise level, seeded Monte-Carlo trials give the RMS error of the arcs and of the
forces and the mean standard deviation the estimator reports (their ratio should be near 1).

Observability along the member: one contact f = (0, 10) mN moved along the member; the standard
deviation of its arc and of its force from the estimator's covariance at noise-free data (the
Cramér-Rao bound), for each sensor at its middle noise level.

Outputs: ``interaction`` (Monte-Carlo table), ``interaction_observability`` (the bound along the
member), figure ``interaction.png``. Run ``python -m studies.interaction [--quick] [--out DIR]``.
"""

from __future__ import annotations

import sys

import numpy as np

import prbcas
from studies import _common as C
from studies._tables import write_table

NAME = "interaction"
CASES = {
    "touched once": ([30.0], [[-0.005, 0.020]]),
    "touched twice": ([20.0, 42.0], [[0.0, 0.015], [-0.003, -0.010]]),
}
SENSORS = {"camera points": (0.005, 0.02, 0.05), "curvatures": (1e-5, 4e-5, 1e-4)}
COUNT = 25


def observe(beam, arcs, forces, sensor, sigma, rng):
    """Noisy observations of the equilibrium under the contacts, as keyword arguments of the estimator."""
    sol = prbcas.solve_beam(beam, [0.0, 0.0, 0.0], point_loads=[(a, *f, 0.0) for a, f in zip(arcs, forces)])
    s = np.arange(1, COUNT + 1) * beam.length / COUNT
    if sensor == "camera points":
        pts = sol.shape(s)[:, :2]
        return {"points": pts + (rng.normal(0.0, sigma, pts.shape) if rng is not None else 0.0), "s": s,
                "sigma": sigma}
    s = (np.arange(COUNT) + 0.5) * beam.length / COUNT
    kappa = sol.moment(s) / beam.EI(s)
    return {"curvatures": kappa + (rng.normal(0.0, sigma, kappa.shape) if rng is not None else 0.0),
            "curvature_s": s, "sigma_curvature": sigma}


def monte_carlo(beam, trials, progress):
    rows = []
    jobs = [(c, sn, sg) for c in CASES for sn in SENSORS for sg in SENSORS[sn]]
    for case, sensor, sigma in C.progress_iter(jobs, progress, "interaction Monte-Carlo"):
        arcs, forces = np.array(CASES[case][0]), np.array(CASES[case][1])
        rng = np.random.default_rng(20261221)
        err_s, err_f, std_s, std_f, failed, resolved = [], [], [], [], 0, 0
        for _ in range(trials):
            est = prbcas.estimate_contact_forces(beam, **observe(beam, arcs, forces, sensor, sigma, rng),
                                                 contacts=len(arcs))
            if not est.success:
                failed += 1
                continue
            k = len(arcs)
            err_s.append(est.arc - arcs)
            err_f.append((est.forces - forces).ravel())
            per = est.std[:3 * k].reshape(k, 3)  # (s, fx, fy) per contact
            std_s.append(per[:, 0])
            std_f.append(per[:, 1:].ravel())
            resolved += bool(est.observable.all() and est.prior is None)
        e_s, e_f = np.array(err_s), np.array(err_f)
        rows.append({
            "case": case, "sensor": sensor, "sigma": sigma, "trials": trials, "failed": failed,
            "resolved (ML)": resolved,
            "rms arc error (mm)": float(np.sqrt(np.mean(e_s**2))) if e_s.size else np.nan,
            "mean reported std arc (mm)": float(np.mean(std_s)) if std_s else np.nan,
            "rms force error (mN)": 1e3 * float(np.sqrt(np.mean(e_f**2))) if e_f.size else np.nan,
            "mean reported std force (mN)": 1e3 * float(np.mean(std_f)) if std_f else np.nan,
        })
    return rows


def observability_along(beam, arcs, progress):
    rows = []
    jobs = [(sn, a) for sn in SENSORS for a in arcs]
    for sensor, a in C.progress_iter(jobs, progress, "interaction observability"):
        sigma = SENSORS[sensor][1]
        est = prbcas.estimate_contact_forces(beam, **observe(beam, [a], [[0.0, 0.010]], sensor, sigma, None))
        rows.append({"sensor": sensor, "sigma": sigma, "arc (mm)": a, "estimated arc (mm)": float(est.arc[0]),
                     "std arc (mm)": float(est.std[0]), "std fx (mN)": 1e3 * float(est.std[1]),
                     "std fy (mN)": 1e3 * float(est.std[2]), "arc resolved": bool(est.observable[0]),
                     "MAP": est.prior is not None})
    return rows


def figure(rows_mc, rows_obs, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.4))
    for sensor, mark, col in zip(SENSORS, ("o", "s"), ("C0", "C1")):
        r = [x for x in rows_obs if x["sensor"] == sensor]
        a = [x["arc (mm)"] for x in r]
        ax[0].semilogy(a, [x["std arc (mm)"] for x in r], mark + "-", color=col,
                       label=f"{sensor}, σ = {r[0]['sigma']:g}")
        ax[1].semilogy(a, [x["std fy (mN)"] for x in r], mark + "-", color=col, label=f"{sensor}: std fy")
        ax[1].semilogy(a, [x["std fx (mN)"] for x in r], mark + ":", color=col, label=f"{sensor}: std fx (axial)")
    ax[0].set(xlabel="contact arc s_c (mm)", ylabel="std of the arc (mm)",
              title="Where a 10 mN contact can be located")
    ax[1].set(xlabel="contact arc s_c (mm)", ylabel="std of the force (mN)", title="How well its force is known")
    for case, col in zip(CASES, ("C0", "C3")):
        for sensor, mark in zip(SENSORS, ("o", "s")):
            r = [x for x in rows_mc if x["case"] == case and x["sensor"] == sensor]
            rel = [x["sigma"] / SENSORS[sensor][1] for x in r]
            ax[2].loglog(rel, [x["rms force error (mN)"] for x in r], mark + "-", color=col,
                         label=f"{case}, {sensor}: RMS error")
            ax[2].loglog(rel, [x["mean reported std force (mN)"] for x in r], mark + "--", color=col, alpha=0.6,
                         label=f"{case}, {sensor}: reported std")
    ax[2].set(xlabel="noise / middle noise level", ylabel="force (mN)", title="Error and reported spread")
    ax[2].set_xticks([0.25, 1.0, 2.5], ["0.25", "1", "2.5"])
    ax[2].minorticks_off()
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=6.5)
    fig.tight_layout()
    C.save_figure(fig, path, dpi=120)


def _table(res_dir, stem, rows, title, notes):
    columns = list(rows[0])
    write_table(res_dir, stem, columns, [[r[c] for c in columns] for r in rows], title, notes)


def main(quick: bool = False, progress: bool = True) -> dict:
    """The study of the module notes; returns its summary (also written as JSON)."""
    res_dir, fig_dir = C.output_dirs(quick)
    beam = prbcas.Beam.catheter()
    trials = 3 if quick else 20
    arcs = (10.0, 25.0, 40.0) if quick else tuple(np.arange(5.0, 50.0, 5.0))
    rows_mc = monte_carlo(beam, trials, progress)
    rows_obs = observability_along(beam, arcs, progress)
    _table(res_dir, NAME, rows_mc, "Interaction forces: Monte-Carlo of the contact estimator (catheter of V-A)",
           f"{trials} seeded trials per row; errors over the converged trials; 'resolved (ML)': trials whose "
           "estimate is the maximum-likelihood one with every unknown resolved.")
    _table(res_dir, f"{NAME}_observability", rows_obs, "Where a contact can be located: the Cramér-Rao bound along "
           "the member", "One contact f = (0, 10) mN; standard deviations from the estimator's covariance at "
           "noise-free data; 'MAP': the data alone leave an unknown unresolved (the estimate uses the prior).")
    figure(rows_mc, rows_obs, fig_dir / f"{NAME}.png")
    summary = {"monte_carlo": rows_mc, "observability": rows_obs, "trials": trials}
    return C.finish(res_dir, NAME, summary, progress, f"interaction: tables in {res_dir}, figure in {fig_dir}")


if __name__ == "__main__":
    sys.exit(C.run(main))
