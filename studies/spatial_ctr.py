"""Spatial study: the CTR inner tube loaded from every direction, PRB models of 3, 4, 10, 20 joints.

The pre-curved nitinol inner tube of Table III as a Kirchhoff rod (GJ = EI/(1 + ν), ν = 0.33,
:meth:`prbcas.spatial.Rod.ctr_inner_tube`) under a spherical load set: force magnitudes 0, 2.5, 5
and 7.5 mN along 26 directions spread over the sphere, combined with no moment or a moment of 0.1
or 0.2 N·mm about ±x, ±y, ±z: (1 + 3·26)·(1 + 2·6) = 1027 loads (the quick run: 2 force levels along 6
directions, moments 0/0.2 N·mm, 49 loads). The count is set so that the full run takes about a
minute on one core (the chains of 20 joints dominate). The rod is solved once (Newton sweep,
:func:`prbcas.spatial.solve_rods`); spatial PRB models of n = 3, 4, 10, 20 spherical joints are fitted
by Algorithm 2 in 3D (:func:`prbcas.spatial.fit_prb`) and evaluated (:func:`prbcas.spatial.evaluate`).

Writes ``spatial_ctr_stiffness`` (k per joint and axis), ``spatial_ctr_errors`` (errors against n),
``spatial_ctr.json`` and the figures ``spatial_ctr_shapes.png`` (3D shapes, continuum vs PRB) and
``spatial_ctr_errors.png``.

Run ``python -m studies.spatial_ctr [--quick] [--out DIR]``.
"""

from __future__ import annotations

import sys

import numpy as np

from prbcas import plotting
from prbcas.spatial import Rod, SpatialLoadSet, evaluate, fit_prb, solve_rod, solve_rods
from studies import _common as C
from studies import _tables as T

NAME = "spatial_ctr"
DOFS = (3, 4, 10, 20)
#: Loads drawn in the shape figure: [F (N); M (N·mm)] in the base frame.
SHOWN = {
    "7.5 mN along +z": [0, 0, 7.5e-3, 0, 0, 0],
    "7.5 mN along −y, 0.2 N·mm about +x": [0, -7.5e-3, 0, 0.2, 0, 0],
    "7.5 mN along (−1, 1, −1)/√3, 0.2 N·mm about −y": [*(-7.5e-3 * np.array([1, -1, 1]) / np.sqrt(3)), 0, -0.2, 0],
}


def loads(quick: bool) -> SpatialLoadSet:
    """The spherical load set (module notes)."""
    if quick:
        return SpatialLoadSet.spherical(f=(0, 7.5e-3, 2), directions=6, m=(0, 0.2, 2))
    return SpatialLoadSet.spherical(f=(0, 7.5e-3, 4), directions=26, m=(0, 0.2, 3))


def fig_shapes(rod, models, out_path):
    """Left: 3D shapes of the continuum and the PRB equilibria; right: deflection from the unloaded
    shape along s for the first load (components; continuum lines; PRB joints as markers, each
    displaced from the chain's own no-load pose, whose chords are shorter than the arc)."""
    fig, (first, ax2) = plotting.figure(1, 2, aspect=0.62)
    first.remove()
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    s = np.linspace(0, rod.length, 200)
    unloaded = solve_rod(rod, np.zeros(6))
    n_show = max(models)
    tip_err = {}
    for i, (label, w) in enumerate(SHOWN.items()):
        cs = solve_rod(rod, w)
        if not cs.success:
            raise RuntimeError(f"continuum solve failed for {label}: {cs.status}")
        col = plotting.series_color(i)
        xyz = cs.shape(s)
        ax.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], color=col, lw=2.2, label=f"continuum: {label}")
        for n, ls in ((min(models), "--"), (n_show, ":")):
            m = models[n]
            eq = m.equilibrium(w)
            pts = m.points(eq.phi)
            tip_err[f"{label}, n={n}"] = float(np.linalg.norm(pts[-1] - cs.tip_position))
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=col, lw=1.0, ls=ls, marker="o", ms=2.5,
                    label=f"PRB n = {n}" if i == 0 else None)
        if i == 0:
            d = xyz - unloaded.shape(s)
            for j, name in enumerate("xyz"):
                ax2.plot(s, d[:, j], color=plotting.series_color(j), lw=2, label=f"continuum Δ{name}")
            m = models[min(models)]
            eq = m.equilibrium(w)
            sj = np.concatenate([[0], np.cumsum(m.lengths)])
            dj = m.points(eq.phi) - m.points(m.phi0)  # the chain's own deflection from its no-load pose
            for j, name in enumerate("xyz"):
                ax2.plot(sj, dj[:, j], ls="none", marker="o", color=plotting.series_color(j),
                         label=f"PRB n = {min(models)} joints Δ{name}")
            ax2.set_title(f"deflection under {label}", fontsize=8)
    ax.plot(*unloaded.shape(s).T, color="0.6", lw=1, label="unloaded")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.set_title("CTR inner tube: continuum vs spatial PRB\n(axes not to scale)", fontsize=8)
    ax.legend(fontsize=5, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2)
    plotting.label(ax2, "arc length s", "mm", "displacement from unloaded", "mm")
    ax2.legend(fontsize=6)
    C.save_figure(fig, out_path)
    return tip_err


def fig_errors(errors, models, rod, out_path):
    """Left: errors against n; right: k·l/EI per joint and axis for the largest n."""
    fig, (a, b) = plotting.figure(1, 2, aspect=0.42)
    dofs = sorted(errors)
    for i, (key, name) in enumerate((("e_x", "e_x"), ("e_y", "e_y"), ("e_z", "e_z"), ("e_dir", "e_dir"),
                                     ("e_f", "e_f"), ("e_m", "e_m"))):
        a.plot(dofs, [errors[n][key] for n in dofs], marker="o", color=plotting.series_color(i), label=name)
    a.set_xscale("log")
    a.set_yscale("log")
    a.set_xticks(dofs, [str(n) for n in dofs])
    a.set_xticks([], minor=True)
    plotting.label(a, "joints n", None, "error", "%", title="errors against n")
    a.legend(fontsize=6, ncol=2)
    n = max(models)
    m = models[n]
    EI = float(rod.stiffness(0.0)[0, 0])
    idx = np.arange(1, n + 1)
    for j, name in enumerate(("bending about d1", "bending about d2", "twist")):
        b.plot(idx, m.stiffness[:, j] * m.lengths / EI, marker="o", ms=3, color=plotting.series_color(j), label=name)
    plotting.label(b, "joint i", None, r"$k_i\,l_i\,/\,EI$", None, title=f"joint stiffness, n = {n}")
    b.legend(fontsize=6)
    C.save_figure(fig, out_path)


def main(quick: bool = False, progress: bool = True) -> dict:
    """Run the spatial CTR study; write tables and figures; return a summary dict."""
    res_dir, fig_dir = C.output_dirs(quick)
    timing: dict = {}
    rod = Rod.ctr_inner_tube()
    L = loads(quick)
    dofs = [3, 4] if quick else list(DOFS)
    C.say(progress, f"[spatial] {rod!r}: {len(L)} loads, n = {dofs}")
    with C.timed(timing, "continuum"):
        sol = solve_rods(rod, L)
    with C.timed(timing, "fit"):
        models = dict(zip(dofs, fit_prb(rod, dof=dofs, solution=sol)))
    with C.timed(timing, "evaluate"):
        errors = {n: evaluate(models[n], rod, solution=sol) for n in C.progress_iter(dofs, progress, "evaluate")}
    note = (f"Loads: {len(L)} (spherical set, |F| <= 7.5 mN in {'6' if quick else '26'} directions x moments "
            f"<= 0.2 N·mm about ±x, ±y, ±z); continuum failures: {sol.n_failed} "
            f"(solvers used: {sorted(set(sol.solver))}).")
    rows = [[n, i + 1, *models[n].stiffness[i]] for n in dofs for i in range(n)]
    T.write_table(res_dir, f"{NAME}_stiffness", ["n", "joint", "k_bend_d1 (N·mm/rad)", "k_bend_d2 (N·mm/rad)",
                                                  "k_twist (N·mm/rad)"], rows,
                  "Spatial CTR inner tube: joint stiffness per axis (Algorithm 2 in 3D, Eq. 14 per axis)", note)
    keys = ["e_x", "e_y", "e_z", "e_dir", "e_dir_deg", "e_rot_deg", "e_f", "e_m"]
    rows = [[n, *[errors[n][k] for k in keys], errors[n]["n_used"], errors[n]["n_failed_equilibrium"],
             errors[n]["n_unstable"]] for n in dofs]
    T.write_table(res_dir, f"{NAME}_errors", ["n", "e_x (%)", "e_y (%)", "e_z (%)", "e_dir (%)", "e_dir (deg)",
                                              "e_rot (deg)", "e_f (%)", "e_m (%)", "loads used",
                                              "equilibrium failures", "unstable"], rows,
                  "Spatial CTR inner tube: errors of the spatial PRB models against the Kirchhoff rod",
                  note + " Definitions in prbcas/spatial/metrics.py (e_dir normalised by the largest "
                  f"tip-direction change, {np.degrees(errors[dofs[0]]['normalisers']['psi_ref_rad']):.3g}°).")
    with C.timed(timing, "figures"):
        tip_err = fig_shapes(rod, models, fig_dir / f"{NAME}_shapes.png")
        fig_errors(errors, models, rod, fig_dir / f"{NAME}_errors.png")
    summary = {"study": "spatial CTR", "quick": quick, "n_loads": len(L), "n_failed": sol.n_failed,
               "stiffness_N_mm_per_rad": {n: models[n].stiffness.tolist() for n in dofs},
               "errors": {n: {k: errors[n][k] for k in keys + ["n_used", "n_failed_equilibrium", "n_unstable"]}
                          for n in dofs},
               "figure_tip_errors_mm": tip_err, "timing_s": timing}
    return C.finish(res_dir, NAME, summary, progress, f"[spatial] done in {sum(timing.values()):.1f} s")


if __name__ == "__main__":
    sys.exit(C.run(main))
