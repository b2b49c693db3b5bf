"""PRB dynamics: chain frequencies against DoF (lumped and fitted inertia) and a step response in MuJoCo.

Members: the straight catheter of V-A (μ = 0.01 kg/m, an assumed density) and the precurved CTR inner
tube of V-B (nitinol, 6.3e-4 kg/m). Chains: n equal arcs with the links their chords and the
discretised bending springs k_i = EI/l (2EI/l at the clamp: half an arc), the uniform rigid-link chain
that Algorithm 2's fits approach for these members; inertia lumped (each link its arc) or fitted to
the first three frequencies (:meth:`prbcas.PRBModel.with_inertia`). References: :func:`prbcas.modes`.

Step response: a tip force fy = 1e-3·k̄/S applied at t = 0 to the member at rest, undamped. Continuum
and prbcas chain: exact modal superposition of the linearised systems,
y(t) = Σ_i (y_i Q_i/ω_i²)(1 − cos ω_i t) over the M-normalised modes (the continuum truncated at its
resolved modes: the error is the static remainder reported, ``continuum_truncation``). MuJoCo: the
exported 10-DoF fitted chain integrated by RK4 (step 1/40 of its highest period) with the force
applied at the tip site each step (nonlinear, but at this amplitude linear to ~1e-3).
"""

from __future__ import annotations

import sys

import numpy as np
from scipy.linalg import eigh

import prbcas
from prbcas.planar.chain.inertia import _curve, mass_matrix
from prbcas.planar.modes import chebyshev_operators, modal_matrices

from . import _common as C
from . import _tables as T

NAME = "dynamics"
MEMBERS = (("catheter (V-A)", prbcas.Beam.catheter, 0.01), ("CTR inner tube (V-B)", prbcas.Beam.ctr_inner_tube, 6.3e-4))


def chain(beam, n):
    """The uniform rigid-link chain of n equal arcs (module notes)."""
    l = beam.length / n
    s = np.arange(n + 1) * l
    d = np.diff(_curve(beam)(s), axis=0)
    k = beam.EI(s[:-1]) / l
    k[0] *= 2
    return prbcas.PRBModel(np.hypot(d[:, 0], d[:, 1]), k, np.diff(np.concatenate([[0], np.arctan2(d[:, 1], d[:, 0])])))


def frequency_rows(dofs):
    rows = []
    for label, make, mu in MEMBERS:
        beam = make()
        ref = prbcas.modes(beam, mu, 3)
        for n in dofs:
            base = chain(beam, n)
            fits = (("lumped", base.with_inertia(beam, mu)), ("fitted", base.with_inertia(beam, mu, n_modes=3)))
            for method, model in fits:
                f = model.modes(min(3, n))
                err = np.full(3, np.nan)
                err[: f.size] = 100 * (f / ref[: f.size] - 1)
                rows.append([label, n, method, *ref, *np.pad(f, (0, 3 - f.size), constant_values=np.nan), *err])
    return rows


def modal_step(K, M, Q, out, t):
    """Undamped response out·q(t) of M q̈ + K q = Q (step at t = 0), by exact modal superposition."""
    w2, V = eigh(K, M)
    amp = (out @ V) * (V.T @ Q) / w2
    return (1 - np.cos(np.sqrt(w2)[None, :] * t[:, None])) @ amp, float(out @ np.linalg.solve(K, Q))


def continuum_step(beam, mu, fy, t, nodes=64):
    ops = chebyshev_operators(beam.length, nodes)
    theta = ops.integral @ beam.curvature(ops.s)
    K, M, (_, _, Ry) = modal_matrices(beam, mu * 1e-6 * np.ones_like(ops.s), ops, theta, np.zeros(2))
    w2, V = eigh(M, K)  # resolved modes: the largest 1/ω², nodes/4 of them
    keep = V[:, ::-1][:, : nodes // 4]
    Vm = keep / np.sqrt(np.sum(keep * (M @ keep), axis=0))
    lam = np.sum(Vm * (K @ Vm), axis=0)
    y_tip, Q = Ry[-1], fy * Ry[-1]
    amp = (y_tip @ Vm) * (Vm.T @ Q) / lam
    static = float(y_tip @ np.linalg.solve(K, Q))
    return (1 - np.cos(np.sqrt(lam)[None, :] * t[:, None])) @ amp, abs(amp.sum() / static - 1)


def mujoco_step(model, fy, t_end):
    import mujoco

    f = model.modes(model.dof)
    dt = 1.0 / (40 * f[-1])
    m = mujoco.MjModel.from_xml_string(prbcas.to_mjcf(model, timestep=dt).replace('"implicitfast"', '"RK4"'))
    d = mujoco.MjData(m)
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
    bid = int(m.site_bodyid[sid])
    ts, ys = [], []
    while d.time < t_end:
        d.qfrc_applied[:] = 0
        mujoco.mj_forward(m, d)
        mujoco.mj_applyFT(m, d, np.array([0.0, fy, 0.0]), np.zeros(3), d.site_xpos[sid].copy(), bid, d.qfrc_applied)
        mujoco.mj_step(m, d)
        ts.append(d.time)
        ys.append(d.site_xpos[sid][1])
    return np.array(ts), np.array(ys) - model.tip(model.phi0)[1]


def step_response(progress):
    label, make, mu = MEMBERS[0]
    beam = make()
    model = chain(beam, 10).with_inertia(beam, mu, n_modes=3)
    fy = 1e-3 * model.stiffness.min() / model.total_length
    t_end = 3.0 / model.modes(1)[0]
    t = np.linspace(0, t_end, 1500)
    y_cont, trunc = continuum_step(beam, mu, fy, t)
    J = model.jacobian(model.phi0)
    y_chain, _ = modal_step(np.diag(model.stiffness), mass_matrix(model, model.phi0), fy * J[1], J[1], t)
    out = {"t": t, "continuum": y_cont, "chain": y_chain, "fy_N": fy, "continuum_truncation": trunc}
    try:
        out["mujoco_t"], out["mujoco"] = mujoco_step(model, fy, t_end)
    except ImportError:
        C.say(progress, "[dynamics] mujoco not installed: the MuJoCo step response is left out")
    return out


def figures(rows, step, fig_dir):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, (label, *_rest) in zip(axes, MEMBERS):
        for method, style in (("lumped", "-o"), ("fitted", "--s")):
            sel = [r for r in rows if r[0] == label and r[2] == method]
            for j in range(3):
                ax.semilogy([r[1] for r in sel], [max(abs(r[9 + j]), 1e-12) for r in sel], style,
                            label=f"{method}, mode {j + 1}")
        ax.set(title=label, xlabel="DoF", ylabel="|f_chain / f_continuum − 1| (%)")
    axes[0].legend(fontsize=7)
    C.save_figure(fig, fig_dir / f"{NAME}_frequencies.png", dpi=150)
    fig, ax = plt.subplots(figsize=(6, 3.8))
    ax.plot(step["t"] * 1e3, step["continuum"], "k-", label="continuum (modal)")
    ax.plot(step["t"] * 1e3, step["chain"], "b--", label="10-DoF chain, prbcas (modal)")
    if "mujoco" in step:
        ax.plot(step["mujoco_t"] * 1e3, step["mujoco"], "r:", label="10-DoF chain, MuJoCo RK4")
    ax.set(xlabel="t (ms)", ylabel="tip y (mm)", title=f"step tip force fy = {step['fy_N']:.3g} N, catheter")
    ax.legend(fontsize=7)
    C.save_figure(fig, fig_dir / f"{NAME}_step.png", dpi=150)


def main(quick: bool = False, progress: bool = True) -> dict:
    """Write the frequency table, the step-response summary and the two figures; return the summary."""
    res_dir, fig_dir = C.output_dirs(quick)
    timing: dict = {}
    dofs = (3, 10) if quick else (3, 5, 10, 20, 40)
    with C.timed(timing, "frequencies"):
        rows = frequency_rows(dofs)
    cols = ["member", "dof", "inertia", "f1 continuum (Hz)", "f2 continuum (Hz)", "f3 continuum (Hz)",
            "f1 chain (Hz)", "f2 chain (Hz)", "f3 chain (Hz)", "e1 (%)", "e2 (%)", "e3 (%)"]
    T.write_table(res_dir, NAME, cols, rows, "Chain natural frequencies against the continuum's (prbcas.modes)",
                  "Uniform rigid-link chains (study docstring); lumped: each link its arc; fitted: effective density "
                  "fitted to the first three frequencies (PRBModel.with_inertia). Densities 0.01 kg/m (catheter, "
                  "assumed) and 6.3e-4 kg/m (CTR tube). See studies/dynamics.py and docs/dynamics.md.")
    with C.timed(timing, "step response"):
        step = step_response(progress)
    summary = {"study": NAME, "quick": quick, "dofs": list(dofs), "fy_N": step["fy_N"],
               "continuum_truncation": step["continuum_truncation"],
               "chain_vs_continuum_max_over_peak": float(np.abs(step["chain"] - step["continuum"]).max()
                                                         / np.abs(step["continuum"]).max())}
    if "mujoco" in step:
        ref = np.interp(step["mujoco_t"], step["t"], step["chain"])
        summary["mujoco_vs_chain_max_over_peak"] = float(np.abs(step["mujoco"] - ref).max() / np.abs(ref).max())
    with C.timed(timing, "figures"):
        figures(rows, step, fig_dir)
    summary["timing_s"] = timing
    return C.finish(res_dir, NAME, summary, progress, f"[dynamics] done in {sum(timing.values()):.1f} s")


if __name__ == "__main__":
    sys.exit(C.run(main))
