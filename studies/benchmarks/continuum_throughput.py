"""Continuum throughput on the CTR inner tube (Section V-B, 6820 loads): prbcas against solve_bvp.

Measured side by side in one run, all on the loads of Table IV/V (f ∈ [0, 7.5] mN, ψ ∈ [0, 2π],
m ∈ [0, 200] mN·mm; 11 × 31 × 20):

* **prbcas batch** (``solve_beams``, default mesh 16 × 5): the Newton engine of :mod:`prbcas.planar.newton`
  in CasADi's virtual machine (``compiled=False``) and as compiled C (``compiled=True``; the
  one-off compile time is reported apart), over all 6820 loads, best of ``--repeats``;
* **per-load rootfinder loop**: what ``solve_beams`` did before the batch engine: a Python loop
  calling CasADi's ``rootfinder('newton')`` on the same collocation equations, warm-started from
  the previous load (all 6820 loads);
* **scipy.integrate.solve_bvp** (tol 1e-8, analytic Jacobians ``fun_jac``/``bc_jac``, warm-started
  from the previous load's solution, mesh included) on the first-order system of DESIGN.md
  θ′ = m/EI + κ0, x′ = cos θ, y′ = sin θ, m′ = fx sin θ − fy cos θ, over all 6820 loads in the
  continuation order, starting from the unloaded arc. With ``--subset`` it runs on ``--blocks`` runs
  of ``--block-length`` consecutive loads of the continuation order, evenly spread over it, each
  starting from the unloaded arc; the per-load time is then the mean over the subset.

Accuracy: every tip is compared with a fine reference, prbcas on Mesh(64, 8) (itself checked
against a tight ``solve_ivp`` shooting solution, DOP853 rtol 1e-13, on a spread of loads); both
contestants must be below 1e-8·S in tip position.

``--quick``: every 20th load (341), solve_bvp on 2 runs of 20 loads, one repeat, 6 shooting checks.

Run: ``python -m studies.benchmarks.continuum_throughput [--quick] [--out DIR]`` →
``studies/results/benchmarks/continuum_throughput.{json,md}`` and ``figures/bench_continuum_throughput.png``.
"""

from __future__ import annotations

import os
import tempfile
import time

import casadi as ca
import numpy as np
from scipy.integrate import solve_bvp, solve_ivp
from scipy.optimize import brentq

import prbcas
from prbcas.planar.collocation import Mesh, discretise
from prbcas.planar.solvers import solvers_for
from prbcas.planar.sweep import continuation_order
from studies import _common as C
from studies.benchmarks import _bench

TIP_TARGET = 1e-8  # tip position accuracy required of both contestants, relative to S
#: The clock of every timing: wall time, or with ``--cpu`` this process's CPU time (a shared machine).
CLOCK = {"now": time.perf_counter}


# -- scipy contestants --------------------------------------------------------------------------
def _bvp_problem(w, EI, k0):
    fx, fy, mt = (float(v) for v in w)

    def fun(s, y):
        th, m = y[0], y[3]
        return np.vstack([m / EI + k0, np.cos(th), np.sin(th), fx * np.sin(th) - fy * np.cos(th)])

    def fun_jac(s, y):
        th = y[0]
        J = np.zeros((4, 4, th.size))
        J[0, 3] = 1.0 / EI
        J[1, 0] = -np.sin(th)
        J[2, 0] = np.cos(th)
        J[3, 0] = fx * np.cos(th) + fy * np.sin(th)
        return J

    def bc(ya, yb):
        return np.array([ya[0], ya[1], ya[2], yb[3] - mt])

    A = np.zeros((4, 4))
    A[0, 0] = A[1, 1] = A[2, 2] = 1.0
    B = np.zeros((4, 4))
    B[3, 3] = 1.0

    def bc_jac(ya, yb):
        return A, B

    return fun, fun_jac, bc, bc_jac


def unloaded_arc(S, k0, nodes=11):
    s = np.linspace(0.0, S, nodes)
    if k0 == 0:
        return s, np.vstack([0 * s, s, 0 * s, 0 * s])
    return s, np.vstack([k0 * s, np.sin(k0 * s) / k0, (1 - np.cos(k0 * s)) / k0, 0 * s])


def run_solve_bvp(W, EI, k0, S, tol):
    """solve_bvp over consecutive loads W, warm-started: (tips N×3, per-load seconds, nodes, ok)."""
    x, y = unloaded_arc(S, k0)
    tips, secs, nodes, ok = [], [], [], []
    for w in W:
        fun, fun_jac, bc, bc_jac = _bvp_problem(w, EI, k0)
        t0 = CLOCK["now"]()
        sol = solve_bvp(fun, bc, x, y, tol=tol, fun_jac=fun_jac, bc_jac=bc_jac, max_nodes=100000)
        secs.append(CLOCK["now"]() - t0)
        ok.append(bool(sol.success))
        nodes.append(sol.x.size)
        tips.append([sol.y[1, -1], sol.y[2, -1], sol.y[0, -1]])
        if sol.success:
            x, y = sol.x, sol.y
    return np.array(tips), np.array(secs), np.array(nodes), np.array(ok)


def shooting_tip(w, EI, k0, S, m0_guess):
    """Tip by shooting on m(0) with DOP853 (rtol 1e-13): an independent check of the fine reference."""
    fun = _bvp_problem(w, EI, k0)[0]

    def end(m0):
        r = solve_ivp(lambda s, y: fun(s, y[:, None])[:, 0], (0, S), [0, 0, 0, m0], method="DOP853",
                      rtol=1e-13, atol=1e-15)
        return r.y[:, -1]

    mt = float(w[2])
    span = 1e-3 + 2 * (abs(w[0]) + abs(w[1])) * S
    m0 = brentq(lambda m0: end(m0)[3] - mt, m0_guess - span, m0_guess + span, xtol=1e-15, rtol=1e-15)
    y = end(m0)
    return np.array([y[1], y[2], y[0]])


def rootfinder_loop(beam, W_ordered):
    """The pre-batch-engine solve_beams: CasADi rootfinder('newton') per load, in a Python loop."""
    col = discretise(beam)
    g_scale = col.EI_scale / beam.length
    rf = ca.rootfinder("bench_newton", "newton", {"x": col.z_sym, "p": col.w_sym, "g": col.gradient_expr},
                       {"error_on_fail": False, "abstol": 1e-12 * g_scale, "abstolStep": 1e-15, "max_iter": 40})
    z = col.z_unloaded
    Z = np.empty((len(W_ordered), col.n_unknowns))
    t0 = CLOCK["now"]()
    for i, w in enumerate(W_ordered):
        z = np.asarray(rf(z, w)).ravel()
        Z[i] = z
    return Z, CLOCK["now"]() - t0


# -- the benchmark --------------------------------------------------------------------------------
def _arguments(argv):
    ap = C.parser(__doc__, __spec__)
    ap.add_argument("--blocks", type=int, help="solve_bvp subset: number of runs of consecutive loads (default 10; "
                    "--quick 2)")
    ap.add_argument("--block-length", type=int, help="solve_bvp subset: loads per run (default 40; --quick 20)")
    ap.add_argument("--subset", action="store_true", help="run solve_bvp on a subset (--blocks × --block-length; "
                    "always with --quick)")
    ap.add_argument("--tol", type=float, default=1e-8, help="solve_bvp tol")
    ap.add_argument("--repeats", type=int, help="repeats of the prbcas timings, best kept (default 3; --quick 1)")
    ap.add_argument("--cpu", action="store_true", help="time by this process's CPU time instead of wall time "
                    "(on a machine shared with other jobs)")
    args = ap.parse_args(argv)
    _bench.defaults(args, blocks=(10, 2), block_length=(40, 20), repeats=(3, 1))
    args.subset = args.subset or args.quick
    return args


def _reference(loads, n_check: int) -> dict:
    """The fine reference Mesh(64, 8) and its independent check by shooting on ``n_check`` loads."""
    beam = prbcas.Beam.ctr_inner_tube()
    S, EI, k0, W = beam.length, float(beam.EI(0.0)), float(beam.curvature(0.0)), loads.wrenches
    t0 = time.perf_counter()
    ref = prbcas.solve_beams(beam, loads, mesh=Mesh(64, 8), compiled=False)
    t_ref = time.perf_counter() - t0
    assert ref.success.all()
    check = np.linspace(0, len(loads) - 1, n_check).astype(int)
    shoot = np.array([shooting_tip(W[q], EI, k0, S, float(ref.moment([0.0])[q, 0])) for q in check])
    ref_vs_shoot = float(np.abs(shoot[:, :2] - ref.tips[check, :2]).max() / S)
    print(f"reference Mesh(64, 8): {t_ref:.2f} s; vs shooting on {check.size} loads: {ref_vs_shoot:.2e}·S")
    return {"ref": ref, "t_ref": t_ref, "ref_vs_shoot": ref_vs_shoot}


def _compiled(fresh, loads, graph: bool) -> float:
    """One timed compiled sweep, with the compiled MX graph (``graph``, ``PRBCAS_ENGINE=graph``) or the
    C loop; the engine is switched by an untimed two-load call first (it checks the library's checksum)."""
    if graph:
        os.environ["PRBCAS_ENGINE"] = "graph"
    else:
        os.environ.pop("PRBCAS_ENGINE", None)
    prbcas.solve_beams(fresh, loads.subset(np.arange(2)), compiled=True)
    return _timed(lambda: prbcas.solve_beams(fresh, loads, compiled=True))


def _prbcas(loads, ref, repeats: int) -> dict:
    """The batch engine: cold (building the Functions), then VM and compiled (the C loop, and the MX
    graph it replaces, alternating), best of ``repeats``."""
    fresh = prbcas.Beam.ctr_inner_tube()
    S = fresh.length
    t0 = time.perf_counter()
    sol = prbcas.solve_beams(fresh, loads, compiled=False)
    t_cold = time.perf_counter() - t0
    t_vm = min(_timed(lambda: prbcas.solve_beams(fresh, loads, compiled=False)) for _ in range(repeats))
    eng = solvers_for(discretise(fresh)).engine
    env = os.environ.pop("PRBCAS_ENGINE", None)
    try:
        t0 = time.perf_counter()
        compiled_ok = eng.use_compiled(build=True)
        t_compile = time.perf_counter() - t0
        os.environ["PRBCAS_ENGINE"] = "graph"
        t0 = time.perf_counter()
        graph_ok = eng.use_compiled(build=True)
        t_compile_graph = time.perf_counter() - t0
        t_c, t_g = [], []
        for _ in range(repeats if compiled_ok and graph_ok else 0):
            t_g.append(_compiled(fresh, loads, graph=True))
            t_c.append(_compiled(fresh, loads, graph=False))
        sol_g = prbcas.solve_beams(fresh, loads, compiled=graph_ok)
        os.environ.pop("PRBCAS_ENGINE", None)
        sol_c = prbcas.solve_beams(fresh, loads, compiled=compiled_ok)
    finally:
        os.environ.pop("PRBCAS_ENGINE", None)
        if env is not None:
            os.environ["PRBCAS_ENGINE"] = env
    same_status = [s.value for s in sol_c.status] == [s.value for s in sol_g.status] == [s.value for s in sol.status]
    return {"fresh": fresh, "sol": sol, "t_cold": t_cold, "t_vm": t_vm, "t_compile": t_compile,
            "t_compile_graph": t_compile_graph, "t_c": min(t_c, default=float("nan")),
            "t_g": min(t_g, default=float("nan")),
            "err_prb": np.abs(sol.tips[:, :2] - ref.tips[:, :2]).max(axis=1) / S,
            "err_prb_theta": float(np.abs(sol.tips[:, 2] - ref.tips[:, 2]).max()),
            "vm_vs_c": float(np.abs(sol.Z - sol_c.Z).max()), "graph_vs_c": float(np.abs(sol_g.Z - sol_c.Z).max()),
            "same_status": same_status}


def _loop(fresh, W, order, ref, sol) -> dict:
    """The previous per-load loop, against the reference and the batch engine."""
    Z_loop, t_loop = rootfinder_loop(prbcas.Beam.ctr_inner_tube(), W[order])
    loop_tips = discretise(fresh).tips(Z_loop)
    S = fresh.length
    return {"t_loop": t_loop, "err_loop": float(np.abs(loop_tips[:, :2] - ref.tips[order, :2]).max() / S),
            "loop_vs_batch": float(np.abs(loop_tips - sol.tips[order]).max() / S)}


def _bvp(W, order, ref, args) -> dict:
    """solve_bvp on the subset (or everything), warm-started within each run of consecutive loads."""
    beam = prbcas.Beam.ctr_inner_tube()
    S, EI, k0 = beam.length, float(beam.EI(0.0)), float(beam.curvature(0.0))
    if not args.subset:
        runs = [order]
    else:
        L = args.block_length
        starts = np.linspace(0, len(W) - L, args.blocks).astype(int)
        runs = [order[a:a + L] for a in starts]
    subset = np.concatenate(runs)
    t0 = time.perf_counter()
    results = [run_solve_bvp(W[run], EI, k0, S, args.tol) for run in runs]
    t_bvp_total = time.perf_counter() - t0
    bvp_tips = np.vstack([r[0] for r in results])
    return {"runs": runs, "subset": subset, "t_bvp_total": t_bvp_total,
            "bvp_secs": np.concatenate([r[1] for r in results]), "bvp_nodes": np.concatenate([r[2] for r in results]),
            "bvp_ok": np.concatenate([r[3] for r in results]),
            "err_bvp": np.abs(bvp_tips[:, :2] - ref.tips[subset, :2]).max(axis=1) / S}


def _data(r: dict, N: int, args) -> dict:
    """The JSON document of the run from the measurements ``r``."""
    runs, subset, bvp_secs, bvp_nodes = r["runs"], r["subset"], r["bvp_secs"], r["bvp_nodes"]
    per = r["per"]
    return {
        "machine": _bench.machine(),
        "n_loads": N,
        "solve_bvp_loads": int(subset.size),
        "solve_bvp_subset": ("all loads, one warm-started sweep" if not args.subset
                             else f"{len(runs)} runs of {len(runs[0])} consecutive loads"),
        "solve_bvp_tol": args.tol,
        "clock": "process_time" if args.cpu else "perf_counter",
        "seconds": {"reference_64x8": r["t_ref"], "prbcas_cold_first_call": r["t_cold"], "prbcas_vm": r["t_vm"],
                    "prbcas_compile_once": r["t_compile"], "prbcas_compiled": r["t_c"],
                    "prbcas_compile_graph_once": r["t_compile_graph"], "prbcas_compiled_graph": r["t_g"],
                    "rootfinder_loop": r["t_loop"],
                    "solve_bvp_subset_total": r["t_bvp_total"]},
        "per_load_seconds": per,
        "ratio_solve_bvp_over_prbcas_vm": per["solve_bvp"] / per["prbcas_vm"],
        "ratio_solve_bvp_over_prbcas_compiled": per["solve_bvp"] / per["prbcas_compiled"],
        "ratio_solve_bvp_over_prbcas_compiled_graph": per["solve_bvp"] / per["prbcas_compiled_graph"],
        "ratio_solve_bvp_over_prbcas_vm_same_loads": per["solve_bvp"] / per["prbcas_vm_on_bvp_subset"],
        "ratio_rootfinder_loop_over_prbcas_vm": r["t_loop"] / r["t_vm"],
        "ratio_rootfinder_loop_over_prbcas_compiled": r["t_loop"] / r["t_c"],
        "tip_error_over_S": {"prbcas_max": float(r["err_prb"].max()), "prbcas_theta_max_rad": r["err_prb_theta"],
                              "solve_bvp_max": float(r["err_bvp"].max()), "rootfinder_loop_max": r["err_loop"],
                              "reference_vs_shooting": r["ref_vs_shoot"]},
        "prbcas_vm_vs_compiled_max_dz": r["vm_vs_c"],
        "prbcas_graph_vs_loop_max_dz": r["graph_vs_c"],
        "prbcas_statuses_equal_vm_graph_loop": r["same_status"],
        "rootfinder_loop_vs_batch_tip_over_S": r["loop_vs_batch"],
        "prbcas_failed": int(r["sol"].n_failed),
        "solve_bvp_failed": int((~r["bvp_ok"]).sum()),
        "solve_bvp_nodes": {"median": float(np.median(bvp_nodes)), "max": int(bvp_nodes.max())},
        "solve_bvp_per_load_ms": {"median": float(np.median(bvp_secs) * 1e3),
                                  "p90": float(np.percentile(bvp_secs, 90) * 1e3),
                                  "max": float(bvp_secs.max() * 1e3)},
    }


def _markdown(data: dict, r: dict, N: int, tol: float) -> str:
    per, subset, err_prb = r["per"], r["subset"], r["err_prb"]
    vm = per["prbcas_vm"]
    rows = [
        ("prbcas batch, CasADi VM", N, vm * 1e6, err_prb.max(), 1.0),
        ("prbcas batch, compiled MX graph (before)", N, per["prbcas_compiled_graph"] * 1e6, err_prb.max(),
         vm / per["prbcas_compiled_graph"]),
        ("prbcas batch, compiled C loop", N, per["prbcas_compiled"] * 1e6, err_prb.max(), vm / per["prbcas_compiled"]),
        ("prbcas batch, VM, solve_bvp's loads", subset.size, per["prbcas_vm_on_bvp_subset"] * 1e6,
         err_prb[subset].max(), vm / per["prbcas_vm_on_bvp_subset"]),
        ("per-load rootfinder loop (before)", N, per["rootfinder_loop"] * 1e6, r["err_loop"],
         vm / per["rootfinder_loop"]),
        (f"scipy solve_bvp (tol {tol:g})", subset.size, per["solve_bvp"] * 1e6, r["err_bvp"].max(),
         vm / per["solve_bvp"]),
    ]
    t_loop, t_vm, t_c = r["t_loop"], r["t_vm"], r["t_c"]
    ms = data["solve_bvp_per_load_ms"]
    return ("### Continuum throughput, CTR inner tube (V-B), measured in one run\n\n"
            + _bench.table(["solver", "loads", "µs per load", "max tip error / S", "speed vs prbcas VM"], rows)
            + f"\n- **solve_bvp / prbcas: {data['ratio_solve_bvp_over_prbcas_vm']:.0f}× (VM), "
              f"{data['ratio_solve_bvp_over_prbcas_compiled']:.0f}× (compiled C loop; the compiled MX graph before it: "
              f"{data['ratio_solve_bvp_over_prbcas_compiled_graph']:.0f}×)**, on the same loads "
              f"{data['ratio_solve_bvp_over_prbcas_vm_same_loads']:.0f}× (VM); both below {TIP_TARGET:g}·S in tip "
              f"position against Mesh(64, 8) (which agrees with DOP853 shooting to {r['ref_vs_shoot']:.1e}·S).\n"
            + f"- The batch engine is {t_loop / t_vm:.1f}× (VM) / {t_loop / t_c:.1f}× (compiled) faster than the "
              f"per-load rootfinder loop it replaces; their tips agree to {r['loop_vs_batch']:.1e}·S.\n"
            + f"- solve_bvp ran on {data['solve_bvp_subset']} ({subset.size} loads, {r['t_bvp_total']:.1f} s): "
              f"median {ms['median']:.2f} ms, 90th percentile {ms['p90']:.2f} ms, max {ms['max']:.1f} ms per load; "
              f"{data['solve_bvp_failed']} failed.\n"
            + f"- prbcas: first call {r['t_cold']:.2f} s (building the CasADi Functions included); one-off compile "
              f"{r['t_compile']:.2f} s (the graph: {r['t_compile_graph']:.2f} s; into an empty cache; later runs load "
              f"it); VM and compiled results differ by {r['vm_vs_c']:.1e} rad at most, graph and loop by "
              f"{r['graph_vs_c']:.1e}; statuses equal: {r['same_status']}.\n"
            + f"- Load average during the run: {data['machine']['load_average']} on {os.cpu_count()} cores "
              "(the ratios are measured side by side).\n")


def main(argv=None):
    args = _arguments(argv)
    CLOCK["now"] = time.process_time if args.cpu else time.perf_counter
    res_dir, fig_dir = _bench.output_dirs(args)
    # a private, empty engine cache: the compile is measured, not loaded from an earlier run
    os.environ["PRBCAS_CACHE_DIR"] = tempfile.mkdtemp(prefix="prbcas_bench_cache_")
    loads = prbcas.LoadSet.polar(**_bench.CTR_LOADS)
    if args.quick:
        loads = loads.subset(np.arange(0, len(loads), 20))
    W, N = loads.wrenches, len(loads)
    order = continuation_order(W)
    print(f"CTR inner tube, {N} loads; machine: {_bench.machine()}")
    r = _reference(loads, 6 if args.quick else 24)
    r.update(_prbcas(loads, r["ref"], args.repeats))
    r.update(_loop(r["fresh"], W, order, r["ref"], r["sol"]))
    r.update(_bvp(W, order, r["ref"], args))
    # prbcas on exactly the subset's loads too (same run structure: chunks of block_length)
    sub_loads = loads.subset(r["subset"])
    chunk = len(r["runs"][0]) if args.subset else None
    t_sub_vm = min(_timed(lambda: prbcas.solve_beams(r["fresh"], sub_loads, compiled=False, chunk_size=chunk))
                   for _ in range(args.repeats))
    r["per"] = {"prbcas_vm": r["t_vm"] / N, "prbcas_compiled": r["t_c"] / N, "prbcas_compiled_graph": r["t_g"] / N,
                "prbcas_vm_on_bvp_subset": t_sub_vm / r["subset"].size, "rootfinder_loop": r["t_loop"] / N,
                "solve_bvp": float(r["bvp_secs"].mean())}
    data = _data(r, N, args)
    _bench.write(res_dir, "continuum_throughput", data, _markdown(data, r, N, args.tol))
    _figure(r["per"], r["err_prb"], r["err_bvp"], r["bvp_secs"], r["subset"], args.tol, fig_dir)


def _timed(fn):
    t0 = CLOCK["now"]()
    fn()
    return CLOCK["now"]() - t0


def _figure(per, err_prb, err_bvp, bvp_secs, subset, tol, fig_dir):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    bins = np.logspace(np.log10(max(bvp_secs.min(), 1e-6) * 1e6) - 0.2, np.log10(bvp_secs.max() * 1e6) + 0.1, 40)
    a1.hist(bvp_secs * 1e6, bins=bins, color="tab:orange", alpha=0.8, label=f"solve_bvp per load (tol {tol:g})")
    for key, color, label in (("prbcas_vm", "tab:blue", "prbcas batch, VM (mean)"),
                              ("prbcas_compiled_graph", "tab:olive", "prbcas batch, compiled MX graph (mean)"),
                              ("prbcas_compiled", "tab:green", "prbcas batch, compiled C loop (mean)"),
                              ("rootfinder_loop", "tab:gray", "per-load rootfinder loop (mean)")):
        a1.axvline(per[key] * 1e6, color=color, lw=2, label=label)
    a1.axvline(per["solve_bvp"] * 1e6, color="tab:red", lw=2, ls="--", label="solve_bvp (mean)")
    a1.set_xscale("log")
    a1.set_ylim(0, 1.7 * a1.get_ylim()[1])  # room for the legend above the histogram
    a1.set_xlabel("time per load (µs)")
    a1.set_ylabel("number of loads (solve_bvp)")
    a1.set_title("Time per load, CTR inner tube")
    a1.legend(fontsize=8)
    a2.semilogy(np.arange(err_prb.size), np.maximum(err_prb, 1e-17), ".", ms=2, color="tab:blue",
                label="prbcas, Mesh(16, 5), all loads")
    a2.semilogy(subset, np.maximum(err_bvp, 1e-17), ".", ms=3, color="tab:orange", label=f"solve_bvp (tol {tol:g})")
    a2.axhline(TIP_TARGET, color="k", ls="--", lw=1, label="target 1e-8·S")
    a2.set_xlabel("load index q")
    a2.set_ylabel("tip position error / S (vs Mesh(64, 8))")
    a2.set_title("Tip accuracy")
    a2.set_ylim(1e-15, 1e-5)
    a2.legend(fontsize=8, loc="upper left", ncol=2)
    fig.tight_layout()
    path = C.save_figure(fig, _bench.figure_path(fig_dir, "continuum_throughput"), dpi=120)
    print(f"figure: {path}")


if __name__ == "__main__":
    main()
