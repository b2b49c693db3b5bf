"""The CTR inner tube's PRB model in MuJoCo: fit, export MJCF, simulate under a tip force, compare.

The paper's case for PRB models is that rigid-robot tools then apply to flexible members. This study
takes the CTR inner tube of Section V-B, fits PRB models by Algorithm 2 (:func:`prbcas.fit_prb`, the
paper's 6820 loads; ``--quick``: 45), exports each with :func:`prbcas.to_mjcf` (mm, N, N·mm/rad; the
massless chain with MuJoCo joint damping d_i = k_i·τ_d) and lets MuJoCo's damped dynamics settle from
the unloaded shape under a tip force applied at the ``tip`` site (``mj_applyFT``, re-applied every
step because the site moves). The settled MuJoCo tip is compared with

* prbcas's own equilibrium of the same chain (:meth:`PRBModel.equilibrium`): the export and the
  engine must reproduce it (differences at rounding level), and
* the continuum model (:func:`prbcas.solve_beam`): the PRB model's own error, the same as in Fig. 3.

The loads are the two forces of the paper's Fig. 3 (10 mN and 100 mN at ψ = 156°; 100 mN is far beyond
the 7.5 mN of the fitting loads). A simulation that has not settled (‖q̇‖∞ above the tolerance at
the time limit) is reported as such in the table, not dropped.

It also checks the exported files in both engines over many loads and configurations (the checks of
tests/io/test_robotics.py at scale): ``studies/results/mujoco_ctr_agreement.{csv,md}``.

Writes ``studies/results/mujoco_ctr.{csv,md}``, the exported model ``studies/results/mujoco_ctr_prb_n{N}.xml``
(open it with ``python -m mujoco.viewer --mjcf=...``) and ``figures/mujoco_ctr.png``.
Run ``python -m studies.mujoco_example [--quick] [--out DIR]`` (needs the ``robotics`` extra).
"""

from __future__ import annotations

import sys
import time

import numpy as np

import prbcas
from prbcas import plotting
from studies import _common as C
from studies import _tables as T
from studies import paper_values as P

NAME = "mujoco_ctr"
#: Relaxation time of the joint damping, d_i = k_i·TAU_D (s), and the MuJoCo time step (s).
TAU_D, TIMESTEP = 0.01, 5e-4
#: Settled when ‖q̇‖∞ < VEL_TOL (rad/s), i.e. ‖K(φ−φ0) − Jᵀw‖ ≲ VEL_TOL·d; give up after T_MAX (s).
VEL_TOL, T_MAX = 1e-10, 10.0


def simulate(mujoco, model: prbcas.PRBModel, wrench) -> dict:
    """Damped MuJoCo dynamics of the exported chain from its unloaded shape under a tip wrench.

    Returns
    -------
    dict
        ``qpos``, ``tip`` (x, y, angle), ``points`` (base, joints, tip: (n+2)×2 mm), ``time`` (s
        simulated), ``steps``, ``settled`` (bool), ``max_qvel`` (rad/s), ``wall`` (s).
    """
    m = mujoco.MjModel.from_xml_string(prbcas.to_mjcf(model, damping=TAU_D * model.stiffness, timestep=TIMESTEP))
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)  # qpos0 = φ0, the unloaded shape
    tip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
    force, torque = np.array([wrench[0], wrench[1], 0.0]), np.array([0.0, 0.0, wrench[2]])
    t0, steps, settled = time.perf_counter(), 0, False
    while d.time < T_MAX:
        mujoco.mj_step1(m, d)  # kinematics of the current state: where the tip site is now
        d.qfrc_applied[:] = 0.0
        mujoco.mj_applyFT(m, d, force, torque, d.site_xpos[tip].copy(), int(m.site_bodyid[tip]), d.qfrc_applied)
        mujoco.mj_step2(m, d)
        steps += 1
        if steps > 10 and np.abs(d.qvel).max() < VEL_TOL:
            settled = True
            break
    mujoco.mj_forward(m, d)
    R = d.site_xmat[tip].reshape(3, 3)
    bodies = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"link_{i + 1}") for i in range(model.dof)]
    points = np.vstack([[0.0, 0.0], d.xpos[bodies, :2], d.site_xpos[tip, :2]])
    return {"qpos": d.qpos.copy(), "tip": np.array([*d.site_xpos[tip, :2], np.arctan2(R[1, 0], R[0, 0])]),
            "points": points, "time": float(d.time), "steps": steps, "settled": settled,
            "max_qvel": float(np.abs(d.qvel).max()), "wall": time.perf_counter() - t0}


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def agreement(mujoco, pin, model: prbcas.PRBModel, loads: prbcas.LoadSet, n_random: int, seed: int = 0) -> dict:
    """The engines against prbcas's chain, as in tests/io/test_robotics.py but over many loads/configurations.

    * MuJoCo tip site at qpos = φ0 vs :meth:`PRBModel.tip` (mm, rad);
    * at prbcas's equilibrium of every load, ‖qfrc_spring + Jᵀw (mj_applyFT at the tip site)‖∞ relative
      to ‖qfrc_spring‖∞ + ‖Jᵀw‖∞ (loads whose prbcas equilibrium failed are counted and left out);
    * Pinocchio tip-frame Jacobian (rows x, y, rot z) and forward kinematics vs :meth:`PRBModel.jacobian`
      and :meth:`PRBModel.tip` at ``n_random`` configurations φ0 + U(−1.5, 1.5).
    """
    m = mujoco.MjModel.from_xml_string(prbcas.to_mjcf(model))
    d = mujoco.MjData(m)
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
    mujoco.mj_resetData(m, d)
    mujoco.mj_forward(m, d)
    R = d.site_xmat[sid].reshape(3, 3)
    ref = model.tip(model.phi0)
    tip_pos = float(np.abs(d.site_xpos[sid, :2] - ref[:2]).max())
    tip_ang = float(abs(wrap(np.arctan2(R[1, 0], R[0, 0]) - ref[2])))
    eq = model.equilibrium(loads)
    balance, qfrc = [], np.zeros(m.nv)
    for phi, w in zip(eq.phi[eq.success], loads.wrenches[eq.success]):
        d.qpos[:], d.qvel[:] = phi, 0.0
        mujoco.mj_forward(m, d)
        qfrc[:] = 0.0
        mujoco.mj_applyFT(m, d, np.array([w[0], w[1], 0.0]), np.array([0.0, 0.0, w[2]]), d.site_xpos[sid].copy(),
                          int(m.site_bodyid[sid]), qfrc)
        spring = d.qfrc_spring
        scale = np.abs(spring).max() + np.abs(qfrc).max()
        balance.append(np.abs(spring + qfrc).max() / scale if scale > 0 else 0.0)
    pm = pin.buildModelFromXML(prbcas.to_urdf(model))
    pd = pm.createData()
    fid = pm.getFrameId("tip")
    rng = np.random.default_rng(seed)
    jac_err, fk_pos, fk_ang = 0.0, 0.0, 0.0
    for phi in model.phi0 + rng.uniform(-1.5, 1.5, (n_random, model.dof)):
        J6 = np.asarray(pin.computeFrameJacobian(pm, pd, phi, fid, pin.LOCAL_WORLD_ALIGNED)).reshape(6, pm.nv)
        pin.updateFramePlacements(pm, pd)
        jac_err = max(jac_err, float(np.abs(J6[[0, 1, 5]] - model.jacobian(phi)).max()))
        ref = model.tip(phi)
        M = pd.oMf[fid]
        fk_pos = max(fk_pos, float(np.abs(M.translation[:2] - ref[:2]).max()))
        fk_ang = max(fk_ang, float(abs(wrap(np.arctan2(M.rotation[1, 0], M.rotation[0, 0]) - ref[2]))))
    return {"tip_phi0_mm": tip_pos, "tip_phi0_rad": tip_ang, "n_loads": len(loads),
            "n_equilibrium_failed": int((~eq.success).sum()), "balance_max_rel": float(max(balance)),
            "n_random": n_random, "jacobian_max_abs": jac_err, "fk_max_mm": fk_pos, "fk_max_rad": fk_ang}


def figure(beam, cases, dofs, out_path):
    """Shapes per load: continuum (line), prbcas PRB equilibrium (dashed), MuJoCo settled chain (×)."""
    fig, axes = plotting.figure(2, len(P.FIG3_FORCES_N), aspect=0.95, height_ratios=[1.25, 1])
    s = np.linspace(0, beam.length, 400)
    for col, f in enumerate(P.FIG3_FORCES_N):
        ax, axz = axes[0, col], axes[1, col]
        cs = cases[(f, dofs[0])]["continuum"]
        ax.plot(*cs.shape(s)[:, :2].T, color=plotting.CONTINUUM_COLOR, lw=2.4, label="continuum", zorder=1)
        errs = []
        for n in dofs:
            c = cases[(f, n)]
            color = plotting.dof_color(n)
            ax.plot(*c["prb_points"].T, color=color, lw=1.1, ls="--", marker="o", markersize=3,
                    label=f"prbcas PRB {n} DoF", zorder=2)
            ax.plot(*c["mujoco"]["points"].T, color=color, ls="none", marker="x", markersize=7, mew=1.3,
                    label=f"MuJoCo {n} DoF", zorder=3)
            errs.append(float(np.hypot(*(c["mujoco"]["tip"][:2] - cs.tip[:2]))))
        ax.set_aspect("equal", adjustable="datalim")
        plotting.label(ax, "x", "mm", "y", "mm", title=f"f = {1000 * f:g} mN at ψ = {P.FIG3_ANGLE_DEG:g}°")
        half = max(1.8 * max(errs), 5e-3)
        plotting.zoom_panel(ax, axz, cs.tip[:2], half, connect=False)
        plotting.label(axz, "x", "mm", "y", "mm", title=f"tip region magnified (±{half:.2g} mm)")
        axz.tick_params(labelsize=7.5)
        axz.text(0.97, 0.03, "MuJoCo tip − continuum tip\n" + "\n".join(
            f"{n} DoF: {e:.2g} mm" for n, e in zip(dofs, errs)), transform=axz.transAxes, fontsize=7,
            va="bottom", ha="right", bbox=dict(boxstyle="round", fc="white", ec="0.7", alpha=0.9))
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=8.5)
    fig.suptitle("CTR inner tube under a tip force: continuum, prbcas PRB equilibrium and the exported\n"
                 "MJCF settled in MuJoCo (damped dynamics from the unloaded shape)", fontsize=10)
    C.save_figure(fig, out_path)


def simulate_cases(mujoco, beam, models: dict, dofs, progress: bool) -> tuple[dict, list]:
    """Every model under each force of Fig. 3: continuum, prbcas equilibrium and settled MuJoCo chain.

    Returns
    -------
    (dict (f, n) → {"continuum", "prb_points", "mujoco"}, list of the table's rows)
    """
    psi = np.deg2rad(P.FIG3_ANGLE_DEG)
    cases, rows = {}, []
    for f in P.FIG3_FORCES_N:
        w = np.array([f * np.cos(psi), f * np.sin(psi), 0.0])
        cs = prbcas.solve_beam(beam, w)
        if not cs.success:
            raise RuntimeError(f"continuum solve failed for {w}: {cs.status}")
        for n in dofs:
            model = models[n]
            eq = model.equilibrium(w)
            sim = simulate(mujoco, model, w)
            cases[(f, n)] = {"continuum": cs, "prb_points": model.joints(eq.phi) if eq.success else None,
                             "mujoco": sim}
            rows.append([n, 1000 * f, P.FIG3_ANGLE_DEG, *cs.tip, *eq.tip, *sim["tip"],
                         bool(eq.success), bool(sim["settled"]),
                         float(np.hypot(*(sim["tip"][:2] - eq.tip[:2]))),
                         float(abs(wrap(sim["tip"][2] - eq.tip[2]))),
                         float(np.abs(sim["qpos"] - eq.phi).max()),
                         float(np.hypot(*(sim["tip"][:2] - cs.tip[:2]))),
                         float(abs(wrap(sim["tip"][2] - cs.tip[2]))),
                         sim["time"], sim["steps"], sim["max_qvel"]])
            C.say(progress, f"  {1000 * f:g} mN, {n} DoF: |MuJoCo - PRB| = {rows[-1][14]:.2e} mm, "
                            f"|MuJoCo - continuum| = {rows[-1][17]:.3g} mm, settled {sim['settled']} "
                            f"after {sim['time']:.3f} s ({sim['wall']:.2f} s wall)")
    return cases, rows


def simulation_table(res_dir, rows, n_loads: int, quick: bool, versions: str) -> None:
    """``mujoco_ctr``: the settled MuJoCo tips against prbcas's equilibria and the continuum."""
    columns = ["dof", "f (mN)", "psi (deg)", "continuum x (mm)", "continuum y (mm)", "continuum theta (rad)",
               "PRB x (mm)", "PRB y (mm)", "PRB theta (rad)", "MuJoCo x (mm)", "MuJoCo y (mm)",
               "MuJoCo theta (rad)", "PRB equilibrium ok", "MuJoCo settled", "|p_MuJoCo - p_PRB| (mm)",
               "|theta_MuJoCo - theta_PRB| (rad)", "max|q_MuJoCo - phi_PRB| (rad)",
               "|p_MuJoCo - p_continuum| (mm)", "|theta_MuJoCo - theta_continuum| (rad)",
               "simulated time (s)", "steps", "final max|qdot| (rad/s)"]
    md_columns = ["DoF", "f (mN)", "MuJoCo tip x, y (mm)", "MuJoCo − PRB (mm)", "MuJoCo − PRB θ (rad)",
                  "MuJoCo − continuum (mm)", "MuJoCo − continuum θ (rad)", "settled after (s)"]
    md_rows = [[r[0], r[1], f"{r[9]:.4f}, {r[10]:.4f}", r[14], r[15], r[17], r[18],
                f"{r[19]:.3f}" if r[13] else f"not settled ({r[19]:.1f})"] for r in rows]
    T.write_table(res_dir, NAME, columns, rows,
                  "CTR inner tube: the exported MJCF in MuJoCo vs prbcas's PRB equilibrium and the continuum model",
                  f"Models fitted by Algorithm 2 on {n_loads} loads ({'quick ' if quick else ''}polar grid up to "
                  f"7.5 mN, 200 mN·mm); loads of Fig. 3 (ψ = {P.FIG3_ANGLE_DEG:g}°). MuJoCo: massless chain "
                  f"(regularising inertia), damping d = k·{TAU_D:g} s, implicitfast, time step {TIMESTEP:g} s, "
                  f"from the unloaded shape until max|q̇| < {VEL_TOL:g} rad/s (limit {T_MAX:g} s); force at "
                  f"the tip site by mj_applyFT each step. {versions}.",
                  md_columns=md_columns, md_rows=md_rows)


def main(quick: bool = False, progress: bool = True) -> int:
    """Fit, export, simulate and compare; write the table, the MJCF and the figure; 0 when all settled."""
    import mujoco

    res_dir, fig_dir = C.output_dirs(quick)
    timing: dict = {}
    beam = prbcas.Beam.ctr_inner_tube()
    if quick:
        loads = prbcas.LoadSet.polar(f=(0, 0.0075, 3), psi=(0, 2 * np.pi, 5), m=(0, 0.2, 3))
    else:
        loads = prbcas.LoadSet.polar(f=(0, 0.0075, 11), psi=(0, 2 * np.pi, 31), m=(0, 0.2, 20))
    dofs = [3, 10]
    C.say(progress, f"[mujoco] {beam!r}: fit DoF {dofs} on {len(loads)} loads; MuJoCo {mujoco.__version__}")
    with C.timed(timing, "fit"):
        models = dict(zip(dofs, prbcas.fit_prb(beam, loads, dof=dofs)))
    C.atomic_write_text(res_dir / f"{NAME}_prb_n{dofs[-1]}.xml", prbcas.to_mjcf(models[dofs[-1]]))
    with C.timed(timing, "solve_and_simulate"):
        cases, rows = simulate_cases(mujoco, beam, models, dofs, progress)
    versions = f"mujoco {mujoco.__version__}, prbcas {prbcas.__version__}, casadi {__import__('casadi').__version__}"
    simulation_table(res_dir, rows, len(loads), quick, versions)
    import pinocchio as pin

    with C.timed(timing, "agreement"):
        agree = {n: agreement(mujoco, pin, models[n], loads, 100 if quick else 1000) for n in dofs}
    keys = ["tip_phi0_mm", "tip_phi0_rad", "n_loads", "n_equilibrium_failed", "balance_max_rel", "n_random",
            "jacobian_max_abs", "fk_max_mm", "fk_max_rad"]
    T.write_table(res_dir, f"{NAME}_agreement",
                  ["dof", "MuJoCo tip at phi0 (mm)", "MuJoCo tip angle at phi0 (rad)", "loads",
                   "prbcas equilibrium failed", "max rel. |spring + J^T w| (MuJoCo)", "random configurations",
                   "max |J_Pinocchio - J_prbcas| (mm, rad)", "max FK position (mm)", "max FK angle (rad)"],
                  [[n, *(agree[n][k] for k in keys)] for n in dofs],
                  "The exported files in the engines against prbcas's chain (CTR models)",
                  "MuJoCo: the MJCF's tip site at qpos = φ0; at prbcas's equilibrium of each fitting load, "
                  "MuJoCo's spring force plus the tip force/moment applied at the tip site (mj_applyFT), "
                  "relative to their size (loads whose prbcas equilibrium failed are counted and left out). "
                  "Pinocchio: the URDF's tip-frame Jacobian (LOCAL_WORLD_ALIGNED rows x, y, rot z) and "
                  f"placement at random φ0 + U(−1.5, 1.5) rad. {versions}, pin {pin.__version__}.")
    with C.timed(timing, "figure"):
        figure(beam, cases, dofs, fig_dir / f"{NAME}.png")
    summary = {"study": NAME, "quick": quick, "n_loads": len(loads), "versions": versions, "timing_s": timing,
               "agreement": agree,
               "max_mujoco_minus_prb_mm": max(r[14] for r in rows),
               "max_mujoco_minus_prb_rad": max(r[15] for r in rows),
               "all_settled": all(r[13] for r in rows), "all_prb_ok": all(r[12] for r in rows)}
    C.finish(res_dir, NAME, summary, progress, f"[mujoco] done in {sum(timing.values()):.1f} s")
    return 0 if summary["all_settled"] and summary["all_prb_ok"] else 1


if __name__ == "__main__":
    sys.exit(C.run(main))
