"""Work against precision: prbcas meshes and solve_bvp tolerances on the same loads, in one run.

A speed ratio between two solvers means little unless both deliver the same accuracy: prbcas's
default mesh (16 intervals of degree 5) puts the CTR tube's tips within about 1e-14·S, while
``solve_bvp`` at tol 1e-8 stops near 3e-10·S. So each contestant is run at several accuracy
settings on the same 682 loads of Section V-B (every 10th of Table IV/V's grid, in continuation
order), and both are measured the same way:

* **prbcas**: ``solve_beams`` with the compiled engine (its compile is done before timing, in a
  private cache) on ``Mesh(K, d)`` for the meshes of ``--meshes`` and the one
  :func:`prbcas.coarsest_mesh` picks for tol 1e-10 (its search is timed apart); best of
  ``--repeats``; every load must succeed (residual, stability and resolution checks);
* **solve_bvp** (analytic Jacobians, warm-started along the same order, as in
  ``continuum_throughput.py``) at the tolerances of ``--tols``, best of ``--bvp-repeats`` sweeps
  (both sides are best-of timings of whole sweeps); every load must succeed;
* **accuracy**: the largest tip-position error over the loads, relative to S, against the
  Mesh(64, 8) reference (checked against DOP853 shooting in ``continuum_throughput.py``).

``--quick``: every 100th load (69), meshes 16 × 5 and 3 × 5, tol 1e-8, two repeats, and the
``coarsest_mesh`` checks at tol 1e-8 only.

Run: ``python -m studies.benchmarks.work_precision [--quick] [--out DIR]`` →
``studies/results/benchmarks/work_precision.{json,md}`` and ``figures/bench_work_precision.png``.
"""

from __future__ import annotations

import os
import tempfile
import time

import numpy as np

import prbcas
from prbcas.planar.collocation import Mesh
from prbcas.planar.sweep import continuation_order
from studies import _common as C
from studies.benchmarks import _bench
from studies.benchmarks.continuum_throughput import run_solve_bvp


def main(argv=None):
    ap = C.parser(__doc__, __spec__)
    ap.add_argument("--meshes", help="prbcas meshes KxD (default 16x5,8x5,5x5,3x5,3x4,2x4; --quick 16x5,3x5)")
    ap.add_argument("--tols", help="solve_bvp tolerances (default 1e-6,1e-8,1e-10; --quick 1e-8)")
    ap.add_argument("--repeats", type=int, help="prbcas timings: best of this many, each is ms (default 15; --quick 2)")
    ap.add_argument("--bvp-repeats", type=int, help="solve_bvp timings: best of this many sweeps (default 3; "
                    "--quick 1)")
    args = ap.parse_args(argv)
    quick = args.quick
    _bench.defaults(args, meshes=("16x5,8x5,5x5,3x5,3x4,2x4", "16x5,3x5"), tols=("1e-6,1e-8,1e-10", "1e-8"),
                    repeats=(15, 2), bvp_repeats=(3, 1))
    res_dir, fig_dir = _bench.output_dirs(args)
    os.environ["PRBCAS_CACHE_DIR"] = tempfile.mkdtemp(prefix="prbcas_bench_wp_")  # compiles apart, not timed

    beam = prbcas.Beam.ctr_inner_tube()
    S, EI, k0 = beam.length, float(beam.EI(0.0)), float(beam.curvature(0.0))
    loads = prbcas.LoadSet.polar(**_bench.CTR_LOADS)
    stride = 100 if quick else 10
    sub = loads.subset(np.arange(0, len(loads), stride))
    W = sub.wrenches
    order = continuation_order(W)
    ref = prbcas.solve_beams(beam, sub, mesh=Mesh(64, 8), compiled=False)
    assert ref.success.all()
    print(f"CTR inner tube, {len(sub)} loads; machine: {_bench.machine()}", flush=True)

    # the mesh prbcas.coarsest_mesh picks for tol 1e-10 on these loads (its search timed too)
    t0 = time.perf_counter()
    chosen, report = prbcas.coarsest_mesh(beam, sub, tol=1e-10)
    t_choose = time.perf_counter() - t0
    specs = [(int(a), int(b)) for a, b in (v.lower().split("x") for v in args.meshes.split(","))]
    if (chosen.intervals, chosen.degree) not in specs:
        specs.append((chosen.intervals, chosen.degree))
    rows = []
    for K, d in sorted(specs, key=lambda kd: -kd[0] * kd[1]):
        mesh = Mesh(K, d)
        prbcas.solve_beams(beam, sub, mesh=mesh, compiled=True)  # builds and compiles, not timed
        best, sol = np.inf, None
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            sol = prbcas.solve_beams(beam, sub, mesh=mesh, compiled=True)
            best = min(best, time.perf_counter() - t0)
        err = float(np.abs(sol.tips[:, :2] - ref.tips[:, :2]).max() / S)
        label = f"Mesh({K}, {d})" + (" = coarsest_mesh(tol=1e-10)" if mesh == chosen else "")
        rows.append({"solver": "prbcas", "setting": label, "unknowns": K * d,
                     "us_per_load": best / len(sub) * 1e6, "tip_error_over_S": err, "failed": int(sol.n_failed),
                     "iterations_mean": float(sol.iterations.mean())})
        print(rows[-1], flush=True)
    for tol in (float(t) for t in args.tols.split(",")):
        secs = np.inf  # best of --bvp-repeats whole sweeps: the same kind of figure as prbcas's
        for _ in range(args.bvp_repeats):
            t0 = time.perf_counter()
            tips, _, nodes, ok = run_solve_bvp(W[order], EI, k0, S, tol)
            secs = min(secs, time.perf_counter() - t0)
        err = float(np.abs(tips[:, :2] - ref.tips[order, :2]).max() / S)
        rows.append({"solver": "solve_bvp", "setting": f"tol {tol:g}", "unknowns": float(np.mean(nodes)) * 4,
                     "us_per_load": secs / len(sub) * 1e6, "tip_error_over_S": err, "failed": int((~ok).sum())})
        print(rows[-1], flush=True)

    # coarsest_mesh checked on every load (not only its sample) at 41 arc lengths against Mesh(64, 8),
    # for the CTR tube and the catheter (their V-B and V-A grids, every 10th load)
    checks = []
    catheter = prbcas.Beam.catheter()
    cat_loads = prbcas.LoadSet.polar(f=(0, 0.004, 11), psi=(0, 2 * np.pi, 31), m=(-0.25, 0.25, 10))
    for name, member, member_loads in (("CTR tube", beam, sub),
                                       ("catheter", catheter, cat_loads.subset(np.arange(0, len(cat_loads), stride)))):
        for tol in (1e-8,) if quick else (1e-8, 1e-10):
            t0 = time.perf_counter()
            mesh, rep = prbcas.coarsest_mesh(member, member_loads, tol=tol)
            secs = time.perf_counter() - t0
            checks.append({"member": name, "tol": tol, "mesh": f"Mesh({mesh.intervals}, {mesh.degree})",
                           "met": rep["met"], "search_s": secs, "n_sampled": rep["n_sampled"],
                           "n_loads": len(member_loads), "deviation_all_loads": _deviation(member, member_loads, mesh)})
            print(checks[-1], flush=True)

    data = {"machine": _bench.machine(), "n_loads": len(sub), "rows": rows, "mesh_choice": checks,
            "coarsest_mesh": {"mesh": f"Mesh({chosen.intervals}, {chosen.degree})", "search_s": t_choose,
                              "report": report}}
    _bench.write(res_dir, "work_precision", data, _markdown(data))
    _figure(data, fig_dir)


def _deviation(beam, loads, mesh, points: int = 41) -> float:
    """Largest centreline difference from Mesh(64, 8) over every load: x, y relative to S, θ in rad."""
    s = np.linspace(0.0, beam.length, points)
    a = prbcas.solve_beams(beam, loads, mesh=mesh)
    b = prbcas.solve_beams(beam, loads, mesh=Mesh(64, 8))
    assert a.success.all() and b.success.all()
    d = np.abs(a.shape(s) - b.shape(s))
    return float(max(d[..., :2].max() / beam.length, d[..., 2].max()))


def _markdown(d) -> str:
    bvp8 = next((r for r in d["rows"] if r["solver"] == "solve_bvp" and r["setting"] == "tol 1e-08"), None)
    table = [(r["solver"], r["setting"], f"{r['unknowns']:.0f}", f"{r['us_per_load']:.1f}",
              f"{r['tip_error_over_S']:.1e}", r["failed"],
              f"{bvp8['us_per_load'] / r['us_per_load']:.3g}×" if bvp8 else "") for r in d["rows"]]
    return (f"### Work against precision: {d['n_loads']} CTR loads, prbcas meshes and solve_bvp tolerances, one run\n\n"
            + _bench.table(["solver", "setting", "unknowns per load", "µs per load", "max tip error / S",
                            "failed", "speed vs solve_bvp tol 1e-8"], table)
            + "\nTip errors against prbcas on Mesh(64, 8); about 1.2e-14·S is the round-off floor of that comparison. "
              "prbcas: compiled engine, best of the repeats; solve_bvp: analytic Jacobians, warm-started, best of "
              "its repeated sweeps; its unknowns are 4 × its mean mesh nodes.\n"
            + (f"\n`prbcas.coarsest_mesh(beam, loads, tol=1e-10)` picked {d['coarsest_mesh']['mesh']} in "
               f"{d['coarsest_mesh']['search_s']:.2f} s (it solved {d['coarsest_mesh']['report']['n_sampled']} of the "
               "loads on a reference and on each candidate).\n" if "coarsest_mesh" in d else "")
            + ("\n#### `coarsest_mesh` checked on every load (41 arc lengths, against Mesh(64, 8))\n\n"
               + _bench.table(["member", "tol", "mesh picked", "met", "loads sampled / all", "search s",
                               "deviation on all loads"],
                              [(c["member"], f"{c['tol']:g}", c["mesh"], c["met"], f"{c['n_sampled']} / {c['n_loads']}",
                               f"{c['search_s']:.2f}", f"{c['deviation_all_loads']:.1e}") for c in d["mesh_choice"]])
               if "mesh_choice" in d else "")
            + f"\nMachine: {d['machine']}\n")


def _figure(d, fig_dir):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for solver, marker in (("prbcas", "o"), ("solve_bvp", "s")):
        rs = [r for r in d["rows"] if r["solver"] == solver]
        # prbcas: one point per mesh (no line: the meshes are not a sequence); solve_bvp: a tolerance sweep
        ax.loglog([r["tip_error_over_S"] for r in rs], [r["us_per_load"] for r in rs], marker=marker,
                  ls="none" if solver == "prbcas" else "-",
                  label="prbcas (compiled), meshes K × d" if solver == "prbcas" else "SciPy solve_bvp, tolerances")
        for i, r in enumerate(sorted(rs, key=lambda r: r["us_per_load"])):
            right = solver == "solve_bvp" or i % 2 == 0  # alternate sides: points share an error
            ax.annotate(r["setting"].split(" =")[0].replace("Mesh", ""), (r["tip_error_over_S"], r["us_per_load"]),
                        textcoords="offset points", xytext=(6 if right else -6, 0), ha="left" if right else "right",
                        va="center", fontsize=8)
    ax.set_xlabel("max tip position error / S (against Mesh(64, 8))")
    ax.set_ylabel("time per load (µs)")
    ax.set_title(f"Work against precision, {d['n_loads']} CTR loads")
    ax.margins(x=0.12, y=0.12)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path = C.save_figure(fig, _bench.figure_path(fig_dir, "work_precision"), dpi=130)
    print(f"figure: {path}")


if __name__ == "__main__":
    main()
