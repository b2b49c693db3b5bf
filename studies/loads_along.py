"""Loads along the member (issue 26): is a PRB model fitted under tip loads good enough under gravity?

Members (densities stated, since the paper gives none):

* the straight catheter of Section V-A (E = 350 MPa, I = 4.91e-2 mm⁴, S = 50 mm). A solid round
  section of that I has the outer diameter D = (64 I/π)^(1/4) = 1.000 mm; with the density of a
  Pebax catheter polymer, ρ = 1010 kg/m³ (Arkema's Pebax 7233 SA 01 datasheet: 1.01 g/cm³; medical
  polyurethanes are 1.1-1.2 g/cm³), its linear density is ρπD²/4 = 7.93e-4 kg/m and its weight
  q = 7.78e-6 N/mm (0.39 mN over 50 mm);
* the CTR inner tube of Section V-B (nitinol, E = 71 GPa, d = 0.203/0.406 mm, r = 27 mm, S = 27 mm),
  nitinol density 6450 kg/m³: 6.26e-4 kg/m, q = 6.14e-6 N/mm.

Gravity in three orientations, as directions in the clamp's frame (the clamp's tangent is +x):
"sideways" (0, −1), "pointing up" (−1, 0) (the weight along the axis, compressive) and "hanging"
(1, 0). Also at 10 and 100 times the weight (a body force of that size: a magnetic one on a loaded
lumen, a filled or braided catheter), to see where the answer changes (at 100× the catheter pointing up
carries 0.72 of Greenhill's critical weight).

Load sets. *Tip set* T: a polar grid of tip wrenches (catheter f ≤ 4 mN, |m| ≤ 0.25 N·mm, V-A's range;
CTR f ≤ 7.5 mN, m ≤ 0.2 N·mm, V-B's). *Fit set with the weight* TW: T under the weight in each of the
three orientations. *Evaluation sets*, under the weight in each orientation: catheter, a lateral
contact-like point force f_y ∈ [−4, 4] mN (perpendicular to the clamp's axis) at 60 % of its length
and no tip load; CTR, a tip grid offset from T's (ψ half a step, other magnitudes).

For DoF 1, 2, 3, 5, 10 Algorithm 2 (:func:`prbcas.fit_prb`, Eq. 14 with the torques of all loads) is
fitted once on T ("tip-load fit") and once on TW ("fit with the weight"); both are evaluated on the
evaluation sets by :func:`prbcas.evaluate` (e_x, e_y, e_θ of Eq. 16 and e_q of the distributed
magnitude, docs/loads.md).

MJCF under gravity: the fit with the weight (1× and 100×) at DoF 3 and 5 is exported by :func:`prbcas.to_mjcf` with
the member's linear density and gravity, settled in MuJoCo (joint damping k·τ_d, overdamped, ``implicitfast``)
and compared with ``model.equilibrium(0, distributed=weight)``; skipped without mujoco.

Written: ``loads_along_weight`` (what the weight alone does), ``loads_along`` (the errors against DoF),
``loads_along_mjcf`` (the MuJoCo agreement), ``loads_along.json``; figures ``loads_along_shapes.png``
and ``loads_along_errors.png``. Run ``python -m studies.loads_along [--quick] [--out DIR]``.
"""

from __future__ import annotations

import importlib.util
import math
import sys

import numpy as np

import prbcas
from studies import _common as C
from studies import _tables as T

NAME = "loads_along"
#: Standard gravity (m/s²).
G = 9.80665
#: Pebax 7233 SA 01 density (kg/m³), Arkema datasheet (1.01 g/cm³).
PEBAX_DENSITY = 1010.0
#: Nitinol density (kg/m³).
NITINOL_DENSITY = 6450.0
#: Gravity directions in the clamp's frame (clamp tangent +x).
ORIENTATIONS = {"sideways": (0.0, -1.0), "pointing up": (-1.0, 0.0), "hanging": (1.0, 0.0)}
#: Multiples of the member's own weight studied.
FACTORS = (1.0, 10.0, 100.0)
DOFS = (1, 2, 3, 5, 10)
KEYS = ("e_x", "e_y", "e_theta", "e_q")
#: Arc fraction of the catheter's contact-like point force, and its range (N).
CONTACT_AT, CONTACT_MAX = 0.6, 0.004
#: Settling of the MJCF export: joint damping k·τ_d with τ_d at least TAU_D (s) (:func:`relaxation_time`),
#: time step (s), stop when |q̇|·τ_d is below MJ_SETTLED (rad).
TAU_D, MJ_STEP, MJ_SETTLED = 0.01, 2e-5, 1e-11


def catheter() -> prbcas.Beam:
    """The V-A catheter as a solid Pebax rod of the paper's I (module notes)."""
    D = (64.0 * prbcas.planar.member.CATHETER_I / math.pi) ** 0.25
    return prbcas.Beam.tube(50.0, prbcas.planar.member.CATHETER_E, D, 0.0, density=PEBAX_DENSITY,
                            name="catheter (V-A), Pebax")


def ctr_tube() -> prbcas.Beam:
    """The V-B CTR inner tube with nitinol's density."""
    return prbcas.Beam.tube(27.0, prbcas.planar.member.NITINOL_E, 0.406, 0.203, curvature=1.0 / 27.0,
                            density=NITINOL_DENSITY, name="CTR inner tube (V-B), nitinol")


def tip_set(member: str, quick: bool, offset: bool = False) -> prbcas.LoadSet:
    """The tip set T (``offset``: the CTR evaluation grid, ψ shifted half a step, other magnitudes)."""
    fmax, m = (0.004, (-0.25, 0.25)) if member == "catheter" else (0.0075, (0.0, 0.2))
    nf, npsi, nm = (2, 4, 2) if quick else (4, 8, 3)
    dpsi = 2 * np.pi / npsi
    if offset:
        f = np.linspace(fmax / (2 * nf), fmax * (1 - 1 / (2 * nf)), nf)
        psi = np.arange(npsi) * dpsi + dpsi / 2
        mm = np.linspace(*m, nm + 1)[:-1] + (m[1] - m[0]) / (2 * nm)
    else:
        f, psi, mm = np.linspace(0, fmax, nf + 1)[1:], np.arange(npsi) * dpsi, np.linspace(*m, nm)
    W = np.array([[fi * np.cos(p), fi * np.sin(p), mi] for fi in f for p in psi for mi in mm])
    return prbcas.LoadSet(np.vstack([np.zeros((1, 3)), W]) if not offset else W)


def weight(beam, direction, factor: float = 1.0) -> np.ndarray:
    """The weight per length (qx, qy) in N/mm, ``factor`` times the member's own."""
    return factor * np.asarray(prbcas.gravity_load(beam, direction=direction), dtype=float)


def under_weight(beam, W: np.ndarray, factor: float, point_loads=None) -> tuple[prbcas.LoadSet, list]:
    """The wrenches W repeated under the weight in each orientation; and the orientation of each load."""
    n = len(W)
    q = np.vstack([np.tile(weight(beam, d, factor), (n, 1)) for d in ORIENTATIONS.values()])
    pts = None if point_loads is None else {s: np.tile(v, (len(ORIENTATIONS), 1)) for s, v in point_loads.items()}
    return (prbcas.LoadSet(np.tile(W, (len(ORIENTATIONS), 1)), point_loads=pts, distributed=q),
            [o for o in ORIENTATIONS for _ in range(n)])


def evaluation_set(member: str, beam, factor: float, quick: bool) -> tuple[prbcas.LoadSet, list]:
    """The evaluation set of ``member`` under ``factor`` × its weight in the three orientations."""
    if member == "catheter":
        fy = np.linspace(-CONTACT_MAX, CONTACT_MAX, 5 if quick else 11)
        pts = {CONTACT_AT * beam.length: np.column_stack([np.zeros_like(fy), fy, np.zeros_like(fy)])}
        return under_weight(beam, np.zeros((fy.size, 3)), factor, pts)
    return under_weight(beam, tip_set(member, quick, offset=True).wrenches, factor)


def weight_alone(beam, factor: float) -> list:
    """Rows (orientation, q, total weight, tip deflection, % S, q/q_cr) of the weight alone."""
    rows = []
    q_cr = 7.837 * beam.EI(0.0) / beam.length**3  # Greenhill's column under its own weight
    rest = prbcas.solve_beam(beam, [0.0, 0.0, 0.0]).tip
    for o, d in ORIENTATIONS.items():
        q = weight(beam, d, factor)
        sol = prbcas.solve_beam(beam, [0.0, 0.0, 0.0], distributed=tuple(q))
        dev = float(np.hypot(*(sol.tip[:2] - rest[:2])))
        rows.append([o, factor, float(np.hypot(*q)), float(np.hypot(*q)) * beam.length, dev,
                     100 * dev / beam.length, float(np.degrees(abs(sol.tip[2] - rest[2]))),
                     float(np.hypot(*q)) / q_cr if o == "pointing up" else None])
    return rows


def member_study(member: str, beam, dofs, quick: bool, progress: bool) -> dict:
    """Fit on T and on TW at every factor, evaluate both on the evaluation sets; the study's records."""
    Tset = tip_set(member, quick)
    sol_t = prbcas.solve_beams(beam, Tset, progress=progress)
    out = {"n_tip_loads": len(Tset), "tip_fit": dict(zip(dofs, prbcas.fit_prb(beam, dof=list(dofs), solution=sol_t))),
           "factors": {}}
    for factor in FACTORS:
        TW, _ = under_weight(beam, Tset.wrenches, factor)
        sol_tw = prbcas.solve_beams(beam, TW, progress=progress)
        fits = dict(zip(dofs, prbcas.fit_prb(beam, dof=list(dofs), solution=sol_tw)))
        E, orient = evaluation_set(member, beam, factor, quick)
        sol_e = prbcas.solve_beams(beam, E, progress=progress)
        errs = {which: {n: prbcas.evaluate(models[n], beam, solution=sol_e) for n in dofs}
                for which, models in (("tip", out["tip_fit"]), ("weight", fits))}
        out["factors"][factor] = {"weight_fit": fits, "errors": errs, "E": E, "orient": orient, "sol_e": sol_e,
                                  "n_fit_loads": len(TW), "n_failed_fit": sol_tw.n_failed}
    return out


def error_rows(member: str, rec: dict, dofs) -> tuple[list, list]:
    """CSV rows of the errors (one per factor and DoF) and the evaluate() dicts behind them."""
    rows, used = [], []
    for factor, f in rec["factors"].items():
        for n in dofs:
            a, b = f["errors"]["tip"][n], f["errors"]["weight"][n]
            rows.append([member, factor, n, *(a[k] for k in KEYS), *(b[k] for k in KEYS), a["n_loads"],
                         a["n_failed_continuum"], a["n_failed_equilibrium"], b["n_failed_equilibrium"]])
            used += [a, b]
    return rows, used


def mjcf_agreement(member: str, beam, models: dict, dofs, factor: float = 1.0) -> list:
    """Rows (member, DoF, orientation, max |Δφ| (rad), tip gap (mm), static residual) of the MJCF check."""
    import mujoco

    rows = []
    for n in dofs:
        model = models[n]
        for o, d in ORIENTATIONS.items():
            eq = model.equilibrium([0.0, 0.0, 0.0], distributed=tuple(weight(beam, d, factor)))
            tau = relaxation_time(model, factor * beam.linear_density, beam.length)
            xml = prbcas.to_mjcf(model, linear_density=factor * beam.linear_density, gravity=(G * d[0], G * d[1], 0.0),
                                 damping=tau * model.stiffness, timestep=MJ_STEP)
            m = mujoco.MjModel.from_xml_string(xml)
            data = mujoco.MjData(m)
            settled = settle(mujoco, m, data, tau)
            dphi = float(np.abs(data.qpos - eq.phi).max())
            tip = data.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")][:2]
            gap = float(np.hypot(*(tip - model.tip(eq.phi)[:2])))
            rows.append([member, factor, n, o, dphi, gap, static_residual(mujoco, m, eq.phi), settled])
    return rows


def relaxation_time(model, linear_density: float, length: float) -> float:
    """τ_d (s) of the damping k·τ_d: TAU_D, or twice the whole member's time √(I/k_min) (I = mS²/3 about the
    clamp, m in t) when that is longer, so that the chain is overdamped and settles without ringing."""
    inertia = linear_density * length * 1e-6 * length**2 / 3.0
    return max(TAU_D, 2.0 * math.sqrt(inertia / float(model.stiffness.min())))


def settle(mujoco, m, data, tau: float, chunk: int = 2000, max_chunks: int = 200) -> bool:
    """Step from the unloaded shape until max |q̇|·τ < MJ_SETTLED rad (about the motion left in the
    overdamped flow of relaxation time τ); False if not settled within max_chunks·chunk steps."""
    mujoco.mj_resetData(m, data)
    for _ in range(max_chunks):
        mujoco.mj_step(m, data, nstep=chunk)
        if np.abs(data.qvel).max() * tau < MJ_SETTLED:
            return True
    return False


def static_residual(mujoco, m, phi) -> float:
    """max |spring + gravity torque| (N·mm) of the MJCF model held at the chain's φ, at rest."""
    data = mujoco.MjData(m)
    data.qpos[:] = phi
    mujoco.mj_forward(m, data)
    return float(np.abs(data.qfrc_passive - data.qfrc_bias).max())


def shapes_figure(fig_dir, recs: dict, dof: int) -> None:
    """Continuum and both chains (DoF ``dof``) under the largest evaluation load of each orientation."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    colours = dict(zip(ORIENTATIONS, ("C0", "C1", "C2")))
    for ax, (member, (beam, rec)) in zip(axes, recs.items()):
        f = rec["factors"][FACTORS[-1]]
        E, sol = f["E"], f["sol_e"]
        mag = np.abs(E.wrenches).sum(axis=1) + sum(np.abs(v).sum(axis=1) for v in (E.point_loads or {}).values())
        for o in ORIENTATIONS:
            idx = [i for i, oo in enumerate(f["orient"]) if oo == o]
            i = max(idx, key=lambda j: (mag[j], -j))
            res = sol[i]
            s = np.linspace(0, beam.length, 101)
            xy = res.shape(s)
            ax.plot(xy[:, 0], xy[:, 1], "-", color=colours[o], lw=2.2, label=f"continuum, {o}")
            kw = {"w": E.wrenches[i], "point_loads": [(a, *v[i]) for a, v in (E.point_loads or {}).items()] or None,
                  "distributed": tuple(E.distributed[i])}
            for which, ls, mk in (("tip", "--", "s"), ("weight", ":", "o")):
                model = (rec["tip_fit"] if which == "tip" else f["weight_fit"])[dof]
                eq = model.equilibrium(kw["w"], point_loads=kw["point_loads"], distributed=kw["distributed"])
                pts = model.joints(eq.phi)
                ax.plot(pts[:, 0], pts[:, 1], ls, marker=mk, ms=4, color=colours[o], lw=1.2)
        what = (f"f_y = −{1e3 * CONTACT_MAX:g} mN at {100 * CONTACT_AT:g} % S" if member == "catheter"
                else "largest tip load")
        ax.set_title(f"{member}, {FACTORS[-1]:g}× weight, {what}", fontsize=10)
        ax.set_xlabel("x (mm), clamp tangent +x")
        ax.set_ylabel("y (mm)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    handles = [plt.Line2D([], [], color=c, lw=2.2, label=f"continuum, gravity {o}") for o, c in colours.items()]
    handles += [plt.Line2D([], [], color="k", ls="--", marker="s", ms=4, label=f"{dof}-DoF chain, tip-load fit"),
                plt.Line2D([], [], color="k", ls=":", marker="o", ms=4, label=f"{dof}-DoF chain, fit with the weight")]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=9, frameon=False)
    fig.tight_layout(rect=(0, 0.13, 1, 1))
    C.save_figure(fig, fig_dir / f"{NAME}_shapes.png", dpi=130)


def errors_figure(fig_dir, recs: dict, dofs) -> None:
    """e_y (tip position across the member) against DoF: one panel per member, both fits, every factor."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    colours = dict(zip(FACTORS, ("C0", "C1", "C3")))
    for ax, (member, (_, rec)) in zip(axes, recs.items()):
        for factor, colour in colours.items():
            errs = rec["factors"][factor]["errors"]
            for which, ls, mk in (("tip", "--", "s"), ("weight", "-", "o")):
                ax.plot(dofs, [errs[which][n]["e_y"] for n in dofs], ls, marker=mk, ms=5, color=colour)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(list(dofs), [str(n) for n in dofs])
        ax.set_title(f"{member} under gravity (3 orientations)")
        ax.set_xlabel("DoF n")
        ax.set_ylabel("e_y, tip position error (% of S)")
        ax.grid(alpha=0.3, which="both")
    handles = [plt.Line2D([], [], color=c, lw=2, label=f"{f:g}× own weight") for f, c in colours.items()]
    handles += [plt.Line2D([], [], color="k", ls="--", marker="s", ms=5, label="tip-load fit"),
                plt.Line2D([], [], color="k", ls="-", marker="o", ms=5, label="fit with the weight")]
    fig.legend(handles=handles, loc="lower center", ncol=5, fontsize=9, frameon=False)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    C.save_figure(fig, fig_dir / f"{NAME}_errors.png", dpi=130)


def main(quick: bool = False, progress: bool = True) -> dict:
    """Run the study (module notes); write its tables, figures and summary; return the summary."""
    res_dir, fig_dir = C.output_dirs(quick)
    dofs = (1, 3) if quick else DOFS
    members = {"catheter": catheter(), "CTR tube": ctr_tube()}
    recs, wrows, erows, used = {}, [], [], []
    for member, beam in members.items():
        C.say(progress, f"[loads along] {beam!r}: ρA = {beam.linear_density:.4g} kg/m, DoF {list(dofs)}")
        wrows += [[member, *r] for f in FACTORS for r in weight_alone(beam, f)]
        rec = member_study("catheter" if member == "catheter" else "ctr", beam, dofs, quick, progress)
        recs[member] = (beam, rec)
        rows, u = error_rows(member, rec, dofs)
        erows, used = erows + rows, used + u
    write_tables(res_dir, wrows, erows, used, quick)
    mj = []
    if importlib.util.find_spec("mujoco") is not None:
        mdofs = (3,) if quick else (3, 5)
        for member, (beam, rec) in recs.items():
            for factor in (FACTORS[0], FACTORS[-1]):
                mj += mjcf_agreement(member, beam, rec["factors"][factor]["weight_fit"], mdofs, factor)
        T.write_table(res_dir, f"{NAME}_mjcf", ["member", "weight factor", "dof", "gravity",
                      "max |qpos - phi| (rad)", "tip gap (mm)", "static residual (N·mm)", "settled"], mj,
                      "MJCF export under gravity, settled in MuJoCo, against the chain's equilibrium", MJCF_NOTE)
    shapes_figure(fig_dir, recs, 3)
    errors_figure(fig_dir, recs, dofs)
    summary = {"study": "loads along the member", "quick": quick, "dofs": list(dofs), "factors": list(FACTORS),
               "linear_density_kg_per_m": {m: b.linear_density for m, b in members.items()},
               "weight": [dict(zip(WEIGHT_COLS, r)) for r in wrows],
               "errors": [dict(zip(ERROR_COLS, r)) for r in erows],
               "mjcf": [dict(zip(MJ_COLS, r)) for r in mj]}
    return C.finish(res_dir, NAME, summary, progress, f"[loads along] tables in {res_dir}, figures in {fig_dir}")


WEIGHT_COLS = ["member", "gravity", "weight factor", "q (N/mm)", "total weight (N)", "tip deflection (mm)",
               "tip deflection (% S)", "tip rotation (deg)", "q / q_cr (Greenhill)"]
ERROR_COLS = ["member", "weight factor", "dof", *(f"{k} tip-load fit" for k in KEYS),
              *(f"{k} fit with weight" for k in KEYS), "n_loads", "n_left_out_continuum",
              "n_left_out_equilibrium tip-load fit", "n_left_out_equilibrium fit with weight"]
MJ_COLS = ["member", "weight factor", "dof", "gravity", "max_dphi_rad", "tip_gap_mm", "static_residual", "settled"]


MJCF_NOTE = (f"Fit with the weight (at that factor); to_mjcf(linear_density=factor·ρA, gravity=9.80665·d m/s², "
             f"damping=k·τ_d, τ_d = max({TAU_D:g} s, 2√(mS²/(3 k_min))), timestep {MJ_STEP:g} s), stepped from the "
             f"unloaded shape until max|q̇|·τ_d < {MJ_SETTLED:g} rad; compared with model.equilibrium(0, "
             "distributed=weight). Static residual: the model held at the chain's φ, max|qfrc_passive − qfrc_bias| "
             "(spring + gravity torque) at rest.")
WEIGHT_NOTE = (f"Linear densities: catheter solid Pebax rod D = 1.000 mm (from I = 4.91e-2 mm⁴), ρ = "
               f"{PEBAX_DENSITY:g} kg/m³; CTR tube nitinol ρ = {NITINOL_DENSITY:g} kg/m³. Deflection from the "
               "unloaded tip. q_cr = 7.837·EI/S³ (a column standing under its own weight).")
ERROR_NOTE = ("Errors in % (prbcas.evaluate: e_x, e_y, e_θ of Eq. 16, e_q of the distributed force's magnitude), "
              "evaluated under the weight in the three orientations; catheter: with a lateral point force f_y ∈ "
              "[−4, 4] mN at 60 % of S; CTR: with tip loads off the fit grid. Tip-load fit: Algorithm 2 on the tip "
              "set alone; fit with the weight: on the tip set under the weight (same factor) in the three "
              "orientations{quick}. e_q is normalised by the largest weight of the set: at 1× and 10× the "
              "weight's joint torques are a small fraction of the other loads', so its magnitude read from the "
              "shape is ill-conditioned (e_q > 100 %) for both fits.")


def write_tables(res_dir, wrows, erows, used, quick: bool) -> None:
    """``loads_along_weight`` and ``loads_along`` (CSV + Markdown)."""
    T.write_table(res_dir, f"{NAME}_weight", WEIGHT_COLS, wrows,
                  "What the weight alone does (continuum, no other load)", WEIGHT_NOTE)
    md_cols = ["member", "weight ×", "DoF", *(f"{k} tip fit / weight fit (%)" for k in KEYS)]
    md_rows = [[r[0], r[1], r[2], *(f"{T.fmt(r[3 + i], 3)} / {T.fmt(r[7 + i], 3)}" for i in range(4))]
               for r in erows]
    T.write_table(res_dir, NAME, ERROR_COLS, erows,
                  "PRB errors under gravity: tip-load fit against fit with the weight",
                  ERROR_NOTE.format(quick=" (quick: reduced sets)" if quick else ""),
                  md_columns=md_cols, md_rows=md_rows, left_out=T.combined_left_out(used))


if __name__ == "__main__":
    sys.exit(C.run(main))
