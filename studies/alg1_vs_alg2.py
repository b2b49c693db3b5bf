"""Algorithm 1 (coupled NLP, Eq. 8) against Algorithm 2 (decoupled, Eq. 10 + 14), under every protocol.

Members: the CTR inner tube (Section V-B, curved) and the catheter (Section V-A, straight), with
N ∈ SIZES loads drawn (seeded, without replacement) from the paper's grids and n ∈ DOFS. The methods
(:data:`METHODS`, a registry name → fit function) all fit from the same continuum solutions:

* ``Algorithm 2``: :func:`prbcas.fit_prb` (closed form);
* ``Algorithm 1``: :func:`prbcas.fit_prb_coupled` from the unloaded start (exact Hessian, ρ = 1e-8,
  IPOPT iteration budget 3000, no wall-clock budget);
* ``Algorithm 1 (refined)``: the same NLP started from Algorithm 2's model (``start="decoupled"``).

Every model is evaluated by :func:`prbcas.evaluate` (the library's one Eq. 16) under each protocol:
position errors e_x, e_y, e_θ from the chain's forward equilibrium under the applied wrench (the same
for both force protocols), and force errors e_f from the measured shape (``"ik"``: the continuum's
chord angles at the model's joints) and from the measured tip pose alone (``"tip"``). A second table
repeats Algorithm 1 without the regularisation (ρ = 0, the paper's problem) on a few cases.

Cost. Algorithm 1 is run where N·n² <= :data:`ALG1_MAX_COST` (its cost per iteration grows with
N·n², the per-load Hessian blocks; measured here: 20 s for N = 341, n = 10 and 41 s for N = 100,
n = 20 on a shared 2-core machine, and the whole study must run in minutes); other cells say
"not run (cost)". Tables hold no timings and are byte-identical from run to run (IPOPT and MUMPS are
deterministic); fit times go to ``alg1_vs_alg2_timings`` (machine-dependent).

Run ``python -m studies.alg1_vs_alg2 [--quick] [--out DIR]``.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import prbcas
from prbcas.planar.metrics import LeftOutLoadsWarning
from studies import _common as C
from studies import _tables as T

NAME = "alg1_vs_alg2"
DOFS = (3, 4, 5, 10, 20)
SIZES = (100, 341, 3410)
ALG1_MAX_COST = 40000
SEED = 0
UNREGULARISED = {"N": 100, "dofs": (3, 5, 10)}
PROTOCOLS = ("ik", "tip")
ERR_POS = ("e_x", "e_y", "e_theta")
ERR_F = ("e_fx", "e_fy", "e_m")


def beams():
    return {
        "ctr": (prbcas.Beam.ctr_inner_tube(),
                prbcas.LoadSet.polar(f=(0, 0.0075, 11), psi=(0, 2 * np.pi, 31), m=(0, 0.2, 20))),
        "catheter": (prbcas.Beam.catheter(),
                     prbcas.LoadSet.grid(fx=(-0.004, 0.004, 11), fy=(-0.004, 0.004, 31), m=(-0.25, 0.25, 10))),
    }


def subset(loads, N, seed=SEED):
    """N loads of the grid drawn without replacement (seeded), in grid order."""
    if N >= len(loads):
        return loads
    idx = np.sort(np.random.default_rng(seed).choice(len(loads), N, replace=False))
    return loads.subset(idx)


# -- the methods: name → (fit(beam, sol, n) → PRBModel, affordable(n, N) → bool) -----------------------
def _alg2(beam, sol, n):
    return prbcas.fit_prb(beam, dof=n, solution=sol)


def _alg2_chord(beam, sol, n):
    """Algorithm 2 with chord links (an extension: links are the unloaded chords, k refitted by Eq. 14)."""
    return prbcas.fit_prb(beam, dof=n, solution=sol, links="chord")


def _alg1(start, **kw):
    def fit(beam, sol, n):
        return prbcas.fit_prb_coupled(beam, dof=n, solution=sol, start=start, **kw)
    return fit


def _affordable(n, N):
    return N * n * n <= ALG1_MAX_COST


METHODS = {
    "Algorithm 2": (_alg2, lambda n, N: True),
    "Algorithm 2 (chord links)": (_alg2_chord, lambda n, N: True),
    "Algorithm 1": (_alg1("unloaded"), _affordable),
    "Algorithm 1 (refined)": (_alg1("decoupled"), _affordable),
}


def evaluate_all(model, beam, sol) -> dict:
    """Eq. (16) under every protocol, by prbcas.evaluate; left-out loads are counted, not hidden."""
    out = {}
    for prot in PROTOCOLS:
        with _quiet():
            e = prbcas.evaluate(model, beam, solution=sol, wrench_estimate=prot)
        if prot == PROTOCOLS[0]:
            out.update({k: e[k] for k in ERR_POS})
            out["left_out_equilibrium"] = e["n_failed_equilibrium"]
        out.update({f"{k}[{prot}]": e[k] for k in ERR_F})
        if prot == "tip":
            out["left_out_tip"] = e["n_failed_tip"]
    return out


class _quiet:
    """Collect LeftOutLoadsWarning: the counts are in the table (left_out_* columns)."""

    def __enter__(self):
        import warnings

        self._ctx = warnings.catch_warnings()
        self._ctx.__enter__()
        warnings.simplefilter("ignore", LeftOutLoadsWarning)

    def __exit__(self, *exc):
        self._ctx.__exit__(*exc)


def fit_row(name, N, n, method, beam, sol):
    fit, affordable = METHODS[method]
    row = {"beam": name, "N": N, "n": n, "method": method}
    if not affordable(n, N):
        return {**row, "status": "not run (cost)"}, None
    t0 = time.perf_counter()
    model = fit(beam, sol, n)
    t = time.perf_counter() - t0
    info = model.info
    if method.startswith("Algorithm 2"):
        row.update(status="closed form", converged="", iterations=0, objective="", kkt_error="")
    else:
        row.update(status=info["status"], converged="yes" if info["converged"] else "no", iterations=info["iterations"],
                   objective=info["objective"], kkt_error=info["kkt_error"])
    row.update(evaluate_all(model, beam, sol))
    return row, t


COLUMNS = ("beam", "N", "n", "method", "status", "converged", "iterations", "objective", "kkt_error",
           *ERR_POS, *(f"{k}[{p}]" for p in PROTOCOLS for k in ERR_F), "left_out_equilibrium", "left_out_tip")


def run(quick: bool, progress: bool = True):
    names = ("ctr",) if quick else ("ctr", "catheter")
    sizes = (40,) if quick else SIZES
    dofs = (3,) if quick else DOFS
    rows, timings, unreg = [], [], []
    for name in names:
        beam, grid = beams()[name]
        for N in sizes:
            sol = prbcas.solve_beams(beam, subset(grid, N))
            for n in dofs:
                for method in METHODS:
                    row, t = fit_row(name, N, n, method, beam, sol)
                    rows.append(row)
                    if t is not None:
                        timings.append((name, N, n, method, t))
                    if progress:
                        print(f"{name:8s} N={N:5d} n={n:3d} {method:22s} {row['status']:15s} "
                              f"it={row.get('iterations', '')!s:5s} t={'' if t is None else f'{t:.1f}s'}", flush=True)
            if N == (40 if quick else UNREGULARISED["N"]):
                for n in ((3,) if quick else UNREGULARISED["dofs"]):
                    m = prbcas.fit_prb_coupled(beam, dof=n, solution=sol, regularization=0.0)
                    i = m.info
                    unreg.append({"beam": name, "N": N, "n": n, "status": i["status"],
                                  "converged": "yes" if i["converged"] else "no",
                                  "iterations": i["iterations"], "objective": i["objective"],
                                  "kkt_error": i["kkt_error"], "k": " ".join(f"{v:.4g}" for v in m.stiffness),
                                  **evaluate_all(m, beam, sol)})
    return rows, timings, unreg


def _best(rows, key):
    ok = [r for r in rows if isinstance(r.get(key), float)]
    return min(ok, key=lambda r: r[key]) if ok else None


def _short(r):
    return r["method"].replace("Algorithm ", "A").replace(" (refined)", "r").replace(" (chord links)", "c")


def _left(r, key):
    n_left = r.get("left_out_tip", 0) if key.endswith("[tip]") else 0
    return f" [{n_left} left out]" if n_left else ""


def verdict(rows, N):
    """Per member and n: which method wins on tip pose, force from shape, force from tip, cost."""
    out = []
    for name in dict.fromkeys(r["beam"] for r in rows):
        for n in dict.fromkeys(r["n"] for r in rows):
            sel = [r for r in rows if r["beam"] == name and r["N"] == N and r["n"] == n and "e_x" in r]
            if len(sel) < 2:
                continue
            cells = [name, n]
            for key in ("e_x", "e_fx[ik]", "e_fx[tip]"):
                b = _best(sel, key)
                others = ", ".join(f"{_short(r)} {T.fmt(r[key], 3)}" + _left(r, key) for r in sel)
                cells.append(f"**{_short(b)}** ({others})" if b else "—")
            its = ", ".join(f"{_short(r)} {r['iterations']}" for r in sel if not r["method"].startswith("Algorithm 2"))
            cells.append(f"**A2** (closed form; IPOPT iterations: {its})")
            out.append(cells)
    return out


def figure(rows, fig_dir, N):
    members = list(dict.fromkeys(r["beam"] for r in rows))
    fig, axes = plt.subplots(len(members), 3, figsize=(13, 3.8 * len(members)), squeeze=False)
    styles = {"Algorithm 2": ("s-", "tab:red"), "Algorithm 2 (chord links)": ("D:", "tab:orange"),
              "Algorithm 1": ("o-", "tab:blue"),
              "Algorithm 1 (refined)": ("^--", "tab:green")}
    for i, name in enumerate(members):
        for j, (key, label) in enumerate((("e_x", "tip position e_x (%)"),
                                          ("e_fx[ik]", "e_fx from the shape, 'ik' (%)"),
                                          ("e_fx[tip]", "e_fx from the tip pose, 'tip' (%)"))):
            ax = axes[i][j]
            for method, (st, col) in styles.items():
                sel = [r for r in rows if r["beam"] == name and r["N"] == N and r["method"] == method
                       and isinstance(r.get(key), float)]
                if sel:
                    ax.semilogy([r["n"] for r in sel], [r[key] for r in sel], st, color=col, label=method)
            ax.set_xscale("log")
            ticks = sorted({r["n"] for r in rows})
            ax.set_xticks(ticks, [str(t) for t in ticks])
            ax.xaxis.set_minor_formatter(plt.NullFormatter())
            ax.set_xlabel("PRB DoF n")
            ax.set_ylabel(label)
            ax.set_title(f"{name}, N = {N}")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    path = Path(fig_dir) / f"{NAME}_errors.png"
    return C.save_figure(fig, path, dpi=110, metadata={"Software": None})


def main(quick: bool = False, progress: bool = True):
    res_dir, fig_dir = C.output_dirs(quick)
    t0 = time.perf_counter()
    rows, timings, unreg = run(quick, progress)
    table_rows = [[r.get(c, "") for c in COLUMNS] for r in rows]
    notes = (f"Errors of Eq. (16) in percent, all by `prbcas.evaluate`: e_x, e_y, e_θ from the chain's forward "
             f"equilibrium; e_f[ik] from the measured shape, e_f[tip] from the measured tip pose alone. "
             f"Algorithm 1: `fit_prb_coupled` (exact Hessian, ρ = 1e-8, max_iter 3000, no wall-clock budget); "
             f"status is a `prbcas.Status` value, converged = IPOPT met its own tol (1e-8, on the objective scaled "
             f"by the data); objective = IPOPT's final E_f* + E_x* + regularisation; kkt_error = IPOPT's last "
             f"scaled max(primal, dual) infeasibility. 'not run (cost)': N·n² > {ALG1_MAX_COST}. "
             f"left_out_*: loads left out of the means (forward equilibrium failed or unstable; tip inverse failed).")
    T.write_table(res_dir, NAME, COLUMNS, table_rows, "Algorithm 1 vs Algorithm 2 under every protocol", notes)
    ucols = ("beam", "N", "n", "status", "converged", "iterations", "objective", "kkt_error", "k", *ERR_POS,
             *(f"{k}[{p}]" for p in PROTOCOLS for k in ERR_F))
    T.write_table(res_dir, f"{NAME}_unregularised", ucols, [[r.get(c, "") for c in ucols] for r in unreg],
                  "Algorithm 1 without regularisation (ρ = 0, the paper's problem), from the unloaded start",
                  "k in N·mm/rad. Compare with the ρ = 1e-8 rows of the main table.")
    N_v = 40 if quick else 341
    T.write_table(res_dir, f"{NAME}_verdict", ("beam", "n", f"tip pose e_x (N = {N_v})", "force from shape e_fx",
                                              "force from tip e_fx", "cost"), verdict(rows, N_v),
                  f"Which method wins, N = {N_v} (winner in bold; A2 = Algorithm 2, A1 = Algorithm 1 from the "
                  "unloaded start, A1r = Algorithm 1 refined from Algorithm 2)",
                  "Errors in percent (Eq. 16, prbcas.evaluate). '[k left out]': loads whose tip pose the chain "
                  "cannot reach, left out of that mean.")
    T.write_table(res_dir, f"{NAME}_timings", ("beam", "N", "n", "method", "fit_time_s"),
                  [list(t) for t in timings], "Fit wall times (machine-dependent; not part of the tables above)")
    figure(rows, fig_dir, N_v)
    if progress:
        print(f"done in {time.perf_counter() - t0:.0f} s; tables in {res_dir}, figure in {fig_dir}")
    return rows, unreg


if __name__ == "__main__":
    sys.exit(C.run(main))
