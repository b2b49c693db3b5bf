"""The CTR inner tube's *spatial* PRB model in MuJoCo and Pinocchio: fit, export, simulate, compare.

The spatial sibling of ``studies/mujoco_example.py``. It fits spatial PRB models of the CTR inner
tube (Table III) by the 3D Algorithm 2 (:func:`prbcas.spatial.fit_prb`, a spherical load set up to
7.5 mN and 0.2 N·mm; ``--quick``: 49 loads), exports each with :func:`prbcas.to_mjcf` (one ball joint
per spherical joint, mm, N, N·mm/rad; the massless chain with isotropic ball damping
d_i = τ_d·max_j k_ij) and lets MuJoCo's damped dynamics settle from the unloaded key under two
out-of-plane tip wrenches, applied each step at the ``tip`` site by ``mj_applyFT``, the anisotropic
springs supplied by :class:`prbcas.spatial.mjcf.SpatialSprings` through ``qfrc_applied``. The
settled MuJoCo tip is compared with

* prbcas's own equilibrium of the same chain (:meth:`SpatialPRBModel.equilibrium`): the export and
  the engine must reproduce it (rounding level, up to the settling tolerance), and
* the continuum Kirchhoff rod (:func:`prbcas.spatial.solve_rod`): the PRB model's own error.

A simulation that has not settled by the time limit is reported as such, not dropped.

It also checks both files in the engines over every fitting load and many configurations:
MuJoCo's tip site and site Jacobian (times the right Jacobians J_r(φ_i)), MuJoCo's force balance at
prbcas's equilibria, and Pinocchio's tip frame and frame Jacobian of the URDF (times dq/dφ).
Writes ``studies/results/mujoco_spatial.{csv,md,json}``, ``studies/results/mujoco_spatial_agreement.{csv,md}``
``studies/results/mujoco_spatial_hinge_native.{csv,md}`` (the first-order-only native springs of the
hinge-triplet layout) and ``figures/mujoco_spatial.png``. Run
``python -m studies.mujoco_spatial [--quick] [--out DIR]`` (needs the ``robotics`` extra).
"""

from __future__ import annotations

import sys
import time

import numpy as np

import prbcas
from prbcas import plotting
from prbcas.spatial import Rod, SpatialLoadSet, fit_prb, solve_rod, solve_rods
from prbcas.spatial.mjcf import SpatialSprings, phi_of, qpos_of
from prbcas.spatial.robot_layout import matrix_quaternion, right_jacobian, rotation_vector
from prbcas.spatial.urdf import phi_rate_map, urdf_configuration
from studies import _common as C
from studies import _tables as T

NAME = "mujoco_spatial"
#: Relaxation time of the ball damping, d_i = τ_d·max_j k_ij (s), and the MuJoCo time step (s).
TAU_D, TIMESTEP = 0.01, 1e-3
#: Settled when ‖q̇‖∞ < VEL_TOL (rad/s); give up after T_MAX (s).
VEL_TOL, T_MAX = 1e-10, 10.0
_PSI = np.deg2rad(156.0)
#: The compared wrenches [fx, fy, fz, mx, my, mz] (N, N·mm): out of the plane of precurvature.
SHOWN = {
    "10 mN, 30° out of plane": 0.01 * np.array([np.cos(_PSI) * np.cos(np.pi / 6), np.sin(_PSI) * np.cos(np.pi / 6),
                                               np.sin(np.pi / 6), 0, 0, 0]),
    "5 mN along z + 0.2 N·mm twist": np.array([0.0, 0.0, 0.005, 0.2, 0.0, 0.0]),
}


def rotation_angle(R1, R2) -> float:
    """The angle (rad) of R1ᵀR2, through its quaternion (well conditioned near zero)."""
    return float(np.linalg.norm(rotation_vector(matrix_quaternion(R1.T @ R2))))


def simulate(mujoco, model, wrench) -> dict:
    """Damped MuJoCo dynamics of the exported chain from its unloaded key under a tip wrench."""
    m = mujoco.MjModel.from_xml_string(prbcas.to_mjcf(model, damping=TAU_D * model.stiffness.max(axis=1),
                                                      timestep=TIMESTEP))
    d = mujoco.MjData(m)
    springs = SpatialSprings(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("unloaded").id)
    sid = m.site("tip").id
    force, torque = np.array(wrench[:3], float), np.array(wrench[3:], float)
    t0, steps, settled = time.perf_counter(), 0, False
    while d.time < T_MAX:
        mujoco.mj_step1(m, d)  # kinematics of the current state: where the tip site is now
        d.qfrc_applied[:] = springs.correction(d.qpos)
        mujoco.mj_applyFT(m, d, force, torque, d.site_xpos[sid].copy(), int(m.site_bodyid[sid]), d.qfrc_applied)
        mujoco.mj_step2(m, d)
        steps += 1
        if steps > 10 and np.abs(d.qvel).max() < VEL_TOL:
            settled = True
            break
    mujoco.mj_forward(m, d)
    bodies = [m.body(f"link_{i + 1}").id for i in range(model.dof)]
    points = np.vstack([d.xpos[bodies], d.site_xpos[sid]])
    return {"phi": phi_of(d.qpos), "tip": d.site_xpos[sid].copy(), "R": d.site_xmat[sid].reshape(3, 3).copy(),
            "points": points, "time": float(d.time), "steps": steps, "settled": settled,
            "max_qvel": float(np.abs(d.qvel).max()), "wall": time.perf_counter() - t0,
            "bad_qacc": int(d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number)}


def agreement(mujoco, pin, model, loads, n_random: int, seed: int = 0) -> dict:
    """Both files in the engines against prbcas's chain (as tests/test_robotics_spatial.py, at scale).

    Random configurations are φ0 + N(0, 0.5²) per component. Positions in mm, angles in rad;
    Jacobian errors relative to max|J|; the force balance relative to max|mj_applyFT's force|.
    """
    m = mujoco.MjModel.from_xml_string(prbcas.to_mjcf(model))
    d = mujoco.MjData(m)
    sid = m.site("tip").id
    springs = SpatialSprings(m)
    pm = pin.buildModelFromXML(prbcas.to_urdf(model))
    pd = pm.createData()
    fid = pm.getFrameId("tip")
    rng = np.random.default_rng(seed)
    out = dict.fromkeys(["mj_fk_mm", "mj_fk_rad", "mj_jac_rel", "pin_fk_mm", "pin_fk_rad", "pin_jac_rel"], 0.0)
    for phi in [model.phi0, *(model.phi0 + rng.normal(0, 0.5, (n_random, *model.phi0.shape)))]:
        p, R = model.tip(phi)
        J = model.jacobian(phi)
        d.qpos[:] = qpos_of(phi)
        mujoco.mj_forward(m, d)
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jp, jr, sid)
        Jr = np.zeros((m.nv, m.nv))
        for i, f in enumerate(phi):
            Jr[3 * i:3 * i + 3, 3 * i:3 * i + 3] = right_jacobian(f)
        out["mj_fk_mm"] = max(out["mj_fk_mm"], float(np.abs(d.site_xpos[sid] - p).max()))
        out["mj_fk_rad"] = max(out["mj_fk_rad"], rotation_angle(d.site_xmat[sid].reshape(3, 3), R))
        out["mj_jac_rel"] = max(out["mj_jac_rel"], float(np.abs(np.vstack([jp, jr]) @ Jr - J).max() / np.abs(J).max()))
        try:
            q = urdf_configuration(phi)
        except ValueError:  # a Cardan gimbal lock (|b| = 90°) would be refused; counted below
            out["pin_skipped"] = out.get("pin_skipped", 0) + 1
            continue
        Jp = np.asarray(pin.computeFrameJacobian(pm, pd, q, fid, pin.LOCAL_WORLD_ALIGNED)).reshape(6, pm.nv)
        pin.updateFramePlacements(pm, pd)
        out["pin_fk_mm"] = max(out["pin_fk_mm"], float(np.abs(pd.oMf[fid].translation - p).max()))
        out["pin_fk_rad"] = max(out["pin_fk_rad"], rotation_angle(pd.oMf[fid].rotation, R))
        out["pin_jac_rel"] = max(out["pin_jac_rel"], float(np.abs(Jp @ phi_rate_map(phi) - J).max() / np.abs(J).max()))
    eq = model.equilibrium(loads)
    ok = eq.success & eq.stable
    balance = 0.0
    for phi, w in zip(eq.phi[ok], loads.wrenches[ok]):
        d.qpos[:], d.qvel[:], d.qfrc_applied[:] = qpos_of(phi), 0.0, 0.0
        mujoco.mj_forward(m, d)
        mujoco.mj_applyFT(m, d, w[:3].copy(), w[3:].copy(), d.site_xpos[sid].copy(), int(m.site_bodyid[sid]),
                          d.qfrc_applied)
        scale = np.abs(d.qfrc_applied).max()
        if scale > 0:
            total = d.qfrc_passive + springs.correction(d.qpos) + d.qfrc_applied - d.qfrc_bias
            balance = max(balance, float(np.abs(total).max() / scale))
    out.update({"n_random": n_random, "n_loads": len(loads), "n_equilibrium_failed": int((~ok).sum()),
                "balance_rel": balance, "pin_skipped": out.get("pin_skipped", 0)})
    return out


def native_hinge_error(mujoco, model, wrench, scales=(1.0, 0.1, 0.01)) -> list:
    """The MJCF's hinge-triplet layout with MuJoCo's native per-axis springs only (no SpatialSprings):
    its equilibrium (root of qfrc_spring + mj_applyFT's force, SciPy) against prbcas's under ε·w.

    Returns rows [ε, |tip error| (mm), |tip deflection| (mm), error/deflection, residual (rel.)].
    """
    from scipy.optimize import root

    m = mujoco.MjModel.from_xml_string(prbcas.to_mjcf(model, spatial_joints="hinge"))
    d = mujoco.MjData(m)
    sid = m.site("tip").id
    unloaded = model.tip(model.phi0)[0]
    rows = []
    for eps in scales:
        w = eps * np.asarray(wrench, float)

        def residual(q, w=w):
            d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q, 0.0, 0.0
            mujoco.mj_forward(m, d)
            mujoco.mj_applyFT(m, d, w[:3].copy(), w[3:].copy(), d.site_xpos[sid].copy(), int(m.site_bodyid[sid]),
                              d.qfrc_applied)
            return d.qfrc_spring + d.qfrc_applied

        x0 = m.key("unloaded").qpos.copy()
        x0[np.abs(x0) < 1e-9] = 0.0  # MINPACK's difference step scales with |x|: no 1e-16 entries
        sol = root(residual, x0, options={"xtol": 1e-13})
        r = float(np.abs(residual(sol.x)).max() / np.abs(d.qfrc_applied).max())
        eq = model.equilibrium(w)
        err = float(np.linalg.norm(d.site_xpos[sid] - eq.tip_position))
        defl = float(np.linalg.norm(eq.tip_position - unloaded))
        rows.append([eps, err, defl, err / defl, r])
    return rows


def figure(rod, cases, dofs, out_path):
    """Per wrench (columns): x–y and x–z projections of continuum, prbcas PRB and settled MuJoCo chains."""
    fig, axes = plotting.figure(2, len(SHOWN), aspect=0.85)
    s = np.linspace(0, rod.length, 300)
    unloaded = solve_rod(rod, np.zeros(6)).shape(s)
    for col, label in enumerate(SHOWN):
        cs = cases[(label, dofs[0])]["continuum"]
        xyz = cs.shape(s)
        for row, (j, name) in enumerate(((1, "y"), (2, "z"))):
            ax = axes[row, col]
            ax.plot(unloaded[:, 0], unloaded[:, j], color="0.65", lw=1.0, label="continuum, unloaded", zorder=0)
            ax.plot(xyz[:, 0], xyz[:, j], color=plotting.CONTINUUM_COLOR, lw=2.4, label="continuum", zorder=1)
            for n in dofs:
                c, color = cases[(label, n)], plotting.dof_color(n)
                ax.plot(c["prb_points"][:, 0], c["prb_points"][:, j], color=color, lw=1.1, ls="--", marker="o",
                        markersize=3, label=f"prbcas PRB {n} DoF", zorder=2)
                pts = np.vstack([[0, 0, 0], c["mujoco"]["points"]])
                ax.plot(pts[:, 0], pts[:, j], color=color, ls="none", marker="x", markersize=7, mew=1.3,
                        label=f"MuJoCo {n} DoF", zorder=3)
            plotting.label(ax, "x", "mm", name, "mm", title=f"{label}: x–{name} view" if row == 0 else f"x–{name} view")
            errs = [float(np.linalg.norm(cases[(label, n)]["mujoco"]["tip"] - cs.tip_position)) for n in dofs]
            if row == 1:
                ax.text(0.03, 0.97, "|MuJoCo tip − continuum tip|\n" + "\n".join(
                    f"{n} DoF: {e:.2g} mm" for n, e in zip(dofs, errs)), transform=ax.transAxes, fontsize=7,
                    va="top", ha="left", bbox=dict(boxstyle="round", fc="white", ec="0.7", alpha=0.9))
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=8)
    fig.suptitle("CTR inner tube, spatial loads: continuum rod, prbcas spatial PRB equilibrium and the\n"
                 "exported MJCF (ball joints) settled in MuJoCo", fontsize=10)
    C.save_figure(fig, out_path)


def simulate_cases(mujoco, rod, models: dict, dofs, progress: bool) -> tuple[dict, list]:
    """Every model under each wrench of :data:`SHOWN`: continuum rod, prbcas equilibrium, settled MuJoCo chain.

    Returns
    -------
    (dict (label, n) → {"continuum", "prb_points", "mujoco"}, list of the table's rows)
    """
    cases, rows = {}, []
    for label, w in SHOWN.items():
        cs = solve_rod(rod, w)
        if not cs.success:
            raise RuntimeError(f"continuum solve failed for {label}: {cs.status}")
        for n in dofs:
            model = models[n]
            eq = model.equilibrium(w)
            sim = simulate(mujoco, model, w)
            cases[(label, n)] = {"continuum": cs, "prb_points": model.points(eq.phi), "mujoco": sim}
            rows.append([n, label, *w, *sim["tip"], bool(eq.success and eq.stable), bool(sim["settled"]),
                         float(np.abs(sim["tip"] - eq.tip_position).max()),
                         rotation_angle(sim["R"], eq.tip_rotation), float(np.abs(sim["phi"] - eq.phi).max()),
                         float(np.linalg.norm(sim["tip"] - cs.tip_position)),
                         rotation_angle(sim["R"], cs.tip_rotation), sim["time"], sim["steps"], sim["max_qvel"],
                         sim["bad_qacc"]])
            C.say(progress, f"  {label}, {n} DoF: |MuJoCo - PRB| = {rows[-1][13]:.2e} mm, |MuJoCo - continuum| "
                            f"= {rows[-1][16]:.3g} mm, settled {sim['settled']} after {sim['time']:.3f} s "
                            f"({sim['wall']:.2f} s wall)")
    return cases, rows


def hinge_native_table(res_dir, mujoco, models: dict, dofs, versions: str) -> None:
    """``mujoco_spatial_hinge_native``: the hinge-triplet layout with MuJoCo's native springs only."""
    straight = prbcas.spatial.SpatialPRBModel([5.0, 6.0, 7.0], [[12.0, 11.0, 8.0], [10.0, 9.0, 7.0],
                                                                [9.0, 9.5, 6.0]], np.zeros((3, 3)))
    k, S = straight.stiffness.mean(), straight.lengths.sum()
    w_straight = np.array([0.3, -0.2, 0.25, 0.1, -0.2, 0.15]) * np.array([k / S] * 3 + [k] * 3)
    hinge_rows = [["straight 3-joint (φ0 = 0)", *r] for r in native_hinge_error(mujoco, straight, w_straight)]
    hinge_rows += [[f"CTR {n} DoF (precurved)", *r]
                   for n in dofs for r in native_hinge_error(mujoco, models[n], SHOWN[next(iter(SHOWN))])]
    T.write_table(res_dir, f"{NAME}_hinge_native",
                  ["model", "load scale eps", "|tip_hinge - tip_PRB| (mm)", "|tip deflection| (mm)",
                   "error / deflection", "root residual (rel.)"], hinge_rows,
                  "Hinge triplets with MuJoCo's native per-axis springs only (no SpatialSprings) vs the PRB",
                  "spatial_joints='hinge' without the correction: equilibria in MuJoCo under eps·w (SciPy root of "
                  "qfrc_spring + mj_applyFT's force) against prbcas's. Straight member: error O(eps²) (first-order "
                  "agreement). Precurved CTR models: error/deflection constant (the per-axis springs miss the "
                  "off-diagonal stiffness of the Cardan angles at φ0 ≠ 0). CTR load: the first compared wrench. "
                  f"{versions}.")


def main(quick: bool = False, progress: bool = True) -> int:
    """Fit, export, simulate and compare; write the tables and the figure; 0 when all settled."""
    import mujoco
    import pinocchio as pin

    res_dir, fig_dir = C.output_dirs(quick)
    timing: dict = {}
    rod = Rod.ctr_inner_tube()
    if quick:
        loads = SpatialLoadSet.spherical(f=(0, 7.5e-3, 2), directions=6, m=(0, 0.2, 2))
    else:
        loads = SpatialLoadSet.spherical(f=(0, 7.5e-3, 3), directions=14, m=(0, 0.2, 3))
    dofs = [4, 10]
    versions = (f"mujoco {mujoco.__version__}, pin {pin.__version__}, prbcas {prbcas.__version__}, "
                f"casadi {__import__('casadi').__version__}")
    C.say(progress, f"[mujoco-spatial] {rod!r}: fit DoF {dofs} on {len(loads)} loads; {versions}")
    with C.timed(timing, "fit"):
        sol = solve_rods(rod, loads)
        if sol.n_failed:
            raise RuntimeError(f"{sol.n_failed} of {len(loads)} continuum solves failed")
        models = dict(zip(dofs, fit_prb(rod, solution=sol, dof=dofs)))
    with C.timed(timing, "solve_and_simulate"):
        cases, rows = simulate_cases(mujoco, rod, models, dofs, progress)
    columns = ["dof", "load", "fx (N)", "fy (N)", "fz (N)", "mx (N*mm)", "my (N*mm)", "mz (N*mm)",
               "MuJoCo x (mm)", "MuJoCo y (mm)", "MuJoCo z (mm)", "PRB equilibrium ok", "MuJoCo settled",
               "max|p_MuJoCo - p_PRB| (mm)", "angle(R_MuJoCo, R_PRB) (rad)", "max|phi_MuJoCo - phi_PRB| (rad)",
               "|p_MuJoCo - p_continuum| (mm)", "angle(R_MuJoCo, R_continuum) (rad)", "simulated time (s)",
               "steps", "final max|qdot| (rad/s)", "bad-qacc warnings"]
    md_columns = ["DoF", "load", "MuJoCo tip x, y, z (mm)", "MuJoCo − PRB (mm)", "MuJoCo − PRB (rad)",
                  "MuJoCo − continuum (mm)", "MuJoCo − continuum (rad)", "settled after (s)"]
    md_rows = [[r[0], r[1], f"{r[8]:.4f}, {r[9]:.4f}, {r[10]:.4f}", r[13], r[14], r[16], r[17],
                f"{r[18]:.3f}" if r[12] else f"not settled ({r[18]:.1f})"] for r in rows]
    T.write_table(res_dir, NAME, columns, rows,
                  "CTR inner tube, spatial PRB: the exported MJCF in MuJoCo vs prbcas's equilibrium and the "
                  "continuum rod",
                  f"Models fitted by the 3D Algorithm 2 on {len(loads)} loads ({'quick ' if quick else ''}spherical "
                  f"set up to 7.5 mN and 0.2 N·mm). MuJoCo: ball joints, massless chain (regularising inertia), ball "
                  f"damping τ_d·max k with τ_d = {TAU_D:g} s, implicitfast, time step {TIMESTEP:g} s, anisotropic "
                  f"springs by SpatialSprings in qfrc_applied, from the unloaded key until max|q̇| < {VEL_TOL:g} "
                  f"rad/s (limit {T_MAX:g} s); wrench at the tip site by mj_applyFT each step. Angles: of R_aᵀR_b. "
                  f"{versions}.",
                  md_columns=md_columns, md_rows=md_rows)
    n_random = 50 if quick else 500
    with C.timed(timing, "agreement"):
        agree = {n: agreement(mujoco, pin, models[n], loads, n_random) for n in dofs}
    keys = ["mj_fk_mm", "mj_fk_rad", "mj_jac_rel", "n_loads", "n_equilibrium_failed", "balance_rel", "n_random",
            "pin_fk_mm", "pin_fk_rad", "pin_jac_rel", "pin_skipped"]
    T.write_table(res_dir, f"{NAME}_agreement",
                  ["dof", "MuJoCo FK (mm)", "MuJoCo FK (rad)", "MuJoCo Jacobian (rel.)", "loads",
                   "prbcas equilibrium failed/unstable", "MuJoCo force balance (rel.)", "random configurations",
                   "Pinocchio FK (mm)", "Pinocchio FK (rad)", "Pinocchio Jacobian (rel.)",
                   "Pinocchio configurations refused (gimbal lock)"],
                  [[n, *(agree[n][k] for k in keys)] for n in dofs],
                  "The exported spatial files in the engines against prbcas's chain (CTR models): maximum errors",
                  "MuJoCo: tip site vs model.tip and mj_jacSite·blockdiag(J_r(φ_i)) vs model.jacobian at φ0 and at "
                  "random φ0 + N(0, 0.5²); at prbcas's equilibrium of every fitting load, qfrc_passive + "
                  "SpatialSprings correction + mj_applyFT's tip wrench, relative to the latter. Pinocchio: the "
                  "URDF's tip frame and LOCAL_WORLD_ALIGNED frame Jacobian times dq/dφ at the same "
                  f"configurations (q = Cardan angles of exp(φ̂_i)). {versions}.")
    with C.timed(timing, "hinge_native"):
        hinge_native_table(res_dir, mujoco, models, dofs, versions)
    with C.timed(timing, "figure"):
        figure(rod, cases, dofs, fig_dir / f"{NAME}.png")
    summary = {"study": NAME, "quick": quick, "n_loads": len(loads), "versions": versions, "timing_s": timing,
               "agreement": agree, "max_mujoco_minus_prb_mm": max(r[13] for r in rows),
               "max_mujoco_minus_prb_rad": max(r[14] for r in rows),
               "all_settled": all(r[12] for r in rows), "all_prb_ok": all(r[11] for r in rows)}
    C.finish(res_dir, NAME, summary, progress, f"[mujoco-spatial] done in {sum(timing.values()):.1f} s")
    return 0 if summary["all_settled"] and summary["all_prb_ok"] else 1


if __name__ == "__main__":
    sys.exit(C.run(main))
