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
chord angles at the model's joints), from the measured tip pose alone (``"tip"``), and from the tip
pose tared by the model's unloaded tip offset (``"tip tared"``: ``tare=True``, what a user of a force
sensor does). The protocols are fair: within one (member, N, n) every method is evaluated on the same
loads, those that *every* method evaluated under every protocol (``evaluate(..., only=mask)``,
``n_common``); each method's own failures on the N loads are columns of their own
(``left_out_equilibrium``, ``left_out_tip``, ``left_out_tip tared``). A second table repeats
Algorithm 1 without the regularisation (ρ = 0, the paper's problem) on a few cases.

Cost. Algorithm 1 is run where N·n² <= :data:`ALG1_MAX_COST` (its cost per iteration grows with
N·n², the per-load Hessian blocks; measured here: 20 s for N = 341, n = 10 and 41 s for N = 100,
n = 20 on a shared 2-core machine, and the whole study must run in minutes); other cells say
"not run (cost)". Tables hold no timings and are byte-identical from run to run (IPOPT and MUMPS are
deterministic); fit times go to ``timings/alg1_vs_alg2_timings`` (machine-dependent, not committed).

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
PROTOCOLS = ("ik", "tip", "tip tared")
#: protocol → (wrench_estimate, tare) of prbcas.evaluate
PROTOCOL_ARGS = {"ik": ("ik", False), "tip": ("tip", False), "tip tared": ("tip", True)}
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


def _evaluate(model, beam, sol, prot, **kw):
    estimate, tare = PROTOCOL_ARGS[prot]
    with _quiet():
        return prbcas.evaluate(model, beam, solution=sol, wrench_estimate=estimate, tare=tare, **kw)


def failures(model, beam, sol) -> tuple[dict, np.ndarray]:
    """({left_out_* counts of this model on all loads}, mask of the loads it evaluated under every protocol)."""
    ok = np.asarray(sol.success, dtype=bool).copy()
    counts = {}
    for prot in PROTOCOLS:
        e = _evaluate(model, beam, sol, prot, details=True)
        pl, conv = e["per_load"], np.flatnonzero(sol.success)
        if prot == "ik":
            counts["left_out_equilibrium"] = e["n_failed_equilibrium"]
            ok[conv] &= np.asarray(pl["equilibrium_ok"], dtype=bool)
        else:
            counts[f"left_out_{prot}"] = e["n_failed_tip"]
            ok[conv] &= np.asarray(pl["wrench_estimate_ok"], dtype=bool)
    return counts, ok


def evaluate_all(model, beam, sol, common) -> dict:
    """Eq. (16) under every protocol, by prbcas.evaluate, on the loads in ``common`` only (those that
    every compared model evaluated under every protocol)."""
    out = {"n_common": int(common.sum())}
    for prot in PROTOCOLS:
        e = _evaluate(model, beam, sol, prot, only=common)
        if prot == PROTOCOLS[0]:
            out.update({k: e[k] for k in ERR_POS})
        out.update({f"{k}[{prot}]": e[k] for k in ERR_F})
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
    """(row of the fit's status, model or None, fit time or None)."""
    fit, affordable = METHODS[method]
    row = {"beam": name, "N": N, "n": n, "method": method}
    if not affordable(n, N):
        return {**row, "status": "not run (cost)"}, None, None
    t0 = time.perf_counter()
    model = fit(beam, sol, n)
    t = time.perf_counter() - t0
    info = model.info
    if method.startswith("Algorithm 2"):
        row.update(status="closed form", converged="", iterations=0, objective="", kkt_error="")
    else:
        row.update(status=info["status"], converged="yes" if info["converged"] else "no", iterations=info["iterations"],
                   objective=info["objective"], kkt_error=info["kkt_error"])
    return row, model, t


def cell_rows(beam, sol, fitted):
    """Fill each fitted row with its failure counts and its errors on the loads every model evaluated."""
    masks = {}
    for row, model in fitted:
        if model is not None:
            counts, masks[id(row)] = failures(model, beam, sol)
            row.update(counts)
    common = np.logical_and.reduce(list(masks.values())) if masks else None
    for row, model in fitted:
        if model is not None and common.any():
            row.update(evaluate_all(model, beam, sol, common))
    return [row for row, _ in fitted]


COLUMNS = ("beam", "N", "n", "method", "status", "converged", "iterations", "objective", "kkt_error", "n_common",
           *ERR_POS, *(f"{k}[{p}]" for p in PROTOCOLS for k in ERR_F), "left_out_equilibrium", "left_out_tip",
           "left_out_tip tared")


def _unregularised(name, beam, sol, N, dofs):
    out = []
    for n in dofs:
        m = prbcas.fit_prb_coupled(beam, dof=n, solution=sol, regularization=0.0)
        i = m.info
        row = {"beam": name, "N": N, "n": n, "status": i["status"], "converged": "yes" if i["converged"] else "no",
               "iterations": i["iterations"], "objective": i["objective"], "kkt_error": i["kkt_error"],
               "k": " ".join(f"{v:.4g}" for v in m.stiffness)}
        out.extend(cell_rows(beam, sol, [(row, m)]))
    return out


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
                fitted = []
                for method in METHODS:
                    row, model, t = fit_row(name, N, n, method, beam, sol)
                    fitted.append((row, model))
                    if t is not None:
                        timings.append((name, N, n, method, t))
                    if progress:
                        print(f"{name:8s} N={N:5d} n={n:3d} {method:22s} {row['status']:15s} "
                              f"it={row.get('iterations', '')!s:5s} t={'' if t is None else f'{t:.1f}s'}", flush=True)
                rows.extend(cell_rows(beam, sol, fitted))
            if N == (40 if quick else UNREGULARISED["N"]):
                unreg.extend(_unregularised(name, beam, sol, N, (3,) if quick else UNREGULARISED["dofs"]))
    return rows, timings, unreg


def _best(rows, key):
    ok = [r for r in rows if isinstance(r.get(key), float)]
    return min(ok, key=lambda r: r[key]) if ok else None


def _short(r):
    return r["method"].replace("Algorithm ", "A").replace(" (refined)", "r").replace(" (chord links)", "c")


def _failed(r):
    return "/".join(str(r.get(k, 0)) for k in ("left_out_equilibrium", "left_out_tip", "left_out_tip tared"))


def verdict(rows, N):
    """Per member and n: which method wins on tip pose, force from shape, force from tip (untared and
    tared), all on the loads every method evaluated, and cost."""
    out = []
    for name in dict.fromkeys(r["beam"] for r in rows):
        for n in dict.fromkeys(r["n"] for r in rows):
            sel = [r for r in rows if r["beam"] == name and r["N"] == N and r["n"] == n and "e_x" in r]
            if len(sel) < 2:
                continue
            cells = [name, n, sel[0]["n_common"], ", ".join(f"{_short(r)} {_failed(r)}" for r in sel)]
            for key in VERDICT_KEYS:
                b = _best(sel, key)
                others = ", ".join(f"{_short(r)} {T.fmt(r[key], 3)}" for r in sel)
                cells.append(f"**{_short(b)}** ({others})" if b else "—")
            its = ", ".join(f"{_short(r)} {r['iterations']}" for r in sel if not r["method"].startswith("Algorithm 2"))
            cells.append(f"**A2** (closed form; IPOPT iterations: {its})")
            out.append(cells)
    return out


VERDICT_KEYS = ("e_x", "e_fx[ik]", "e_fx[tip]", "e_fx[tip tared]")


def figure(rows, fig_dir, N):
    members = list(dict.fromkeys(r["beam"] for r in rows))
    fig, axes = plt.subplots(len(members), 4, figsize=(17, 3.8 * len(members)), squeeze=False)
    styles = {"Algorithm 2": ("s-", "tab:red"), "Algorithm 2 (chord links)": ("D:", "tab:orange"),
              "Algorithm 1": ("o-", "tab:blue"),
              "Algorithm 1 (refined)": ("^--", "tab:green")}
    for i, name in enumerate(members):
        for j, (key, label) in enumerate((("e_x", "tip position e_x (%)"),
                                          ("e_fx[ik]", "e_fx from the shape, 'ik' (%)"),
                                          ("e_fx[tip]", "e_fx from the tip pose, 'tip' (%)"),
                                          ("e_fx[tip tared]", "e_fx from the tared tip pose (%)"))):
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
    notes = (f"Errors of Eq. (16) in percent, all by `prbcas.evaluate`, on the n_common loads that every "
             f"method of the row's (beam, N, n) evaluated under every protocol (`only=`): e_x, e_y, e_θ from the "
             f"chain's forward equilibrium; e_f[ik] from the measured shape, e_f[tip] from the measured tip pose "
             f"alone, e_f[tip tared] from the tip pose less the model's unloaded tip offset (`tare=True`). "
             f"Algorithm 1: `fit_prb_coupled` (exact Hessian, ρ = 1e-8, max_iter 3000, no wall-clock budget); "
             f"status is a `prbcas.Status` value, converged = IPOPT met its own tol (1e-8, on the objective scaled "
             f"by the data); objective = IPOPT's final E_f* + E_x* + regularisation; kkt_error = IPOPT's last "
             f"scaled max(primal, dual) infeasibility. 'not run (cost)': N·n² > {ALG1_MAX_COST}. "
             f"left_out_*: this method's failures on all N loads (forward equilibrium failed or unstable; tip "
             f"inverse failed, untared and tared); those loads are left out of every method's means.")
    T.write_table(res_dir, NAME, COLUMNS, table_rows, "Algorithm 1 vs Algorithm 2 under every protocol", notes)
    ucols = ("beam", "N", "n", "status", "converged", "iterations", "objective", "kkt_error", "k", "n_common",
             *ERR_POS, *(f"{k}[{p}]" for p in PROTOCOLS for k in ERR_F), "left_out_equilibrium", "left_out_tip",
             "left_out_tip tared")
    T.write_table(res_dir, f"{NAME}_unregularised", ucols, [[r.get(c, "") for c in ucols] for r in unreg],
                  "Algorithm 1 without regularisation (ρ = 0, the paper's problem), from the unloaded start",
                  "k in N·mm/rad. Errors on the loads this model evaluated under every protocol (n_common). "
                  "Compare with the ρ = 1e-8 rows of the main table.")
    N_v = 40 if quick else 341
    T.write_table(res_dir, f"{NAME}_verdict", ("beam", "n", "loads evaluated by all", "left out (eq/tip/tared)",
                                              f"tip pose e_x (N = {N_v})", "force from shape e_fx",
                                              "force from tip e_fx", "force from tared tip e_fx", "cost"),
                  verdict(rows, N_v),
                  f"Which method wins, N = {N_v} (winner in bold; A2 = Algorithm 2, A2c = with chord links, A1 = "
                  "Algorithm 1 from the unloaded start, A1r = Algorithm 1 refined from Algorithm 2)",
                  "Errors in percent (Eq. 16, prbcas.evaluate), every method on the same loads: those that all "
                  "methods of the row evaluated under every protocol ('loads evaluated by all'). 'left out': "
                  "each method's own failures on the N loads (forward equilibrium / tip inverse / tared tip "
                  "inverse). 'tared': the tip pose less the model's unloaded tip offset (`tare=True`).")
    T.write_table(C.timings_dir(res_dir), f"{NAME}_timings", ("beam", "N", "n", "method", "fit_time_s"),
                  [list(t) for t in timings], "Fit wall times (machine-dependent; not part of the tables above)")
    figure(rows, fig_dir, N_v)
    if progress:
        print(f"done in {time.perf_counter() - t0:.0f} s; tables in {res_dir}, figure in {fig_dir}")
    return rows, unreg


if __name__ == "__main__":
    sys.exit(C.run(main))
