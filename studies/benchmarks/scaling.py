"""Scaling of the pipeline with the number of loads N (100 to 10⁵) and the PRB DoF n (3 to 100).

CTR inner tube (Section V-B), polar load grids over the V-B ranges (f ∈ [0, 7.5] mN, ψ ∈ [0, 2π],
m ∈ [0, 200] mN·mm) with N = 100 … 100 000 loads:

* against N: ``solve_beams`` with the batch engine in CasADi's VM and compiled, with the compiled
  engine on a :class:`prbcas.ProcessExecutor` of 2 workers (pool start-up excluded, reported apart)
  for N >= 10⁴, and ``fit_prb`` + ``evaluate`` for n = 3; log-log slope of time against N fitted over
  N >= 1000; memory: peak resident set size of the process and the size of the solution array Z;
* against n: ``fit_prb`` and ``evaluate`` for n = 3 … 100 from one precomputed solution of the 6820
  loads of Table IV/V (``--n-loads`` to use every k-th load instead).

``--quick``: N up to 1000, n up to 10, the scan over n on 682 loads.

Run: ``python -m studies.benchmarks.scaling [--quick] [--out DIR]`` →
``studies/results/benchmarks/scaling.{json,md}`` and ``figures/bench_scaling.png``.
"""

from __future__ import annotations

import resource
import time

import numpy as np

import prbcas
from studies import _common as C
from studies.benchmarks import _bench

#: (f count, ψ count, m count) of the polar grids: N = product.
GRIDS = ((4, 5, 5), (5, 10, 6), (10, 10, 10), (10, 30, 10), (20, 25, 20), (25, 40, 30), (40, 50, 50))
DOFS = (3, 5, 10, 20, 30, 50, 100)


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _time(fn, repeats):
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _against_N(beam, max_loads: int, workers: int) -> tuple[list, float]:
    """The rows against N (solve VM, compiled, on processes; fit and evaluate n = 3) and the pool start-up."""
    rows_N = []
    t0 = time.perf_counter()
    pool = prbcas.ProcessExecutor(max_workers=workers)
    pool.map(_warm, [None] * workers)
    t_pool = time.perf_counter() - t0
    for a, b, c in GRIDS:
        loads = prbcas.LoadSet.polar(f=(0, 0.0075, a), psi=(0, 2 * np.pi, b), m=(0, 0.2, c))
        N = len(loads)
        if N > max_loads:
            break
        reps = 3 if N <= 3000 else 1
        t_vm, _ = _time(lambda ls=loads: prbcas.solve_beams(beam, ls, compiled=False), reps)
        t_c, sol = _time(lambda ls=loads: prbcas.solve_beams(beam, ls, compiled=True), reps)
        t_p = float("nan")
        if N >= 10000:
            t_p, sol_p = _time(lambda ls=loads: prbcas.solve_beams(beam, ls, compiled=True, executor=pool), 1)
            assert np.array_equal(sol_p.Z, sol.Z, equal_nan=True), "process executor differs from serial"
        t0 = time.perf_counter()
        model = prbcas.fit_prb(beam, dof=3, solution=sol)
        t_fit = time.perf_counter() - t0
        t0 = time.perf_counter()
        prbcas.evaluate(model, beam, solution=sol)
        t_eval = time.perf_counter() - t0
        rows_N.append({"N": N, "solve_vm": t_vm, "solve_compiled": t_c, "solve_processes": t_p, "fit_n3": t_fit,
                       "evaluate_n3": t_eval, "failed": int(sol.n_failed),
                       "mean_newton_iterations": float(sol.iterations.mean()), "Z_MB": sol.Z.nbytes / 2**20,
                       "peak_rss_MB": _rss_mb()})
        r = rows_N[-1]
        print(f"N={N:6d}: VM {t_vm:.3f} s, compiled {t_c:.3f} s, processes {t_p:.3f} s, fit {t_fit:.3f} s, "
              f"evaluate {t_eval:.3f} s, failed {r['failed']}, peak RSS {r['peak_rss_MB']:.0f} MB", flush=True)
        del sol
    pool.close()
    return rows_N, t_pool


def _against_n(beam, loads, dofs) -> list:
    """The rows against n: fit_prb and evaluate from one solution of ``loads``."""
    sol = prbcas.solve_beams(beam, loads)
    rows_n = []
    for n in dofs:
        t0 = time.perf_counter()
        model = prbcas.fit_prb(beam, dof=n, solution=sol)
        t_fit = time.perf_counter() - t0
        t0 = time.perf_counter()
        e = prbcas.evaluate(model, beam, solution=sol)
        t_eval = time.perf_counter() - t0
        rows_n.append({"n": n, "fit": t_fit, "evaluate": t_eval, "e_x": e["e_x"],
                       "failed_equilibrium": e["n_failed_equilibrium"]})
        print(f"n={n:3d}: fit {t_fit:.3f} s, evaluate {t_eval:.3f} s", flush=True)
    return rows_n


def main(argv=None):
    ap = C.parser(__doc__, __spec__)
    ap.add_argument("--max-loads", type=int, help="largest N (default 100000; --quick 1000)")
    ap.add_argument("--n-loads", type=int, help="loads for the scan over n, every k-th of 6820 (default 6820; "
                    "--quick 682)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    res_dir, fig_dir = _bench.output_dirs(args)
    _bench.defaults(args, max_loads=(100000, 1000), n_loads=(6820, 682))
    dofs = tuple(n for n in DOFS if n <= 10) if args.quick else DOFS

    beam = prbcas.Beam.ctr_inner_tube()
    prbcas.solve_beams(beam, prbcas.LoadSet.polar(f=(0, 0.0075, 3), psi=(0, 6, 3), m=(0, 0.2, 3)), compiled=True)
    rows_N, t_pool = _against_N(beam, args.max_loads, args.workers)
    loads = prbcas.LoadSet.polar(**_bench.CTR_LOADS)
    step = max(1, round(len(loads) / args.n_loads))
    loads = loads.subset(np.arange(0, len(loads), step))
    rows_n = _against_n(beam, loads, dofs)

    big = [r for r in rows_N if r["N"] >= 1000]
    slopes = {}
    for key in ("solve_vm", "solve_compiled", "fit_n3", "evaluate_n3"):
        x = np.log([r["N"] for r in big])
        y = np.log([r[key] for r in big])
        slopes[key] = float(np.polyfit(x, y, 1)[0]) if len(big) >= 2 else float("nan")
    nn = [r for r in rows_n if r["n"] >= 10]
    slopes_n = {k: float(np.polyfit(np.log([r["n"] for r in nn]), np.log([r[k] for r in nn]), 1)[0])
                for k in ("fit", "evaluate")} if len(nn) >= 2 else {}
    data = {"machine": _bench.machine(), "against_N": rows_N, "against_n": rows_n, "slopes_N": slopes,
            "slopes_n": slopes_n, "pool_startup_s": t_pool, "n_loads_for_n_scan": len(loads)}
    _bench.write(res_dir, "scaling", data, _markdown(data, args.workers))
    _figure(rows_N, rows_n, args.workers, len(loads), fig_dir)


def _markdown(d: dict, workers: int) -> str:
    rows_N, rows_n = d["against_N"], d["against_n"]
    return ("### Scaling with the number of loads N (CTR inner tube, V-B ranges)\n\n"
            + _bench.table(["N", "solve VM s", "solve compiled s", f"solve compiled, {workers} processes s",
                            "µs/load (compiled)", "Newton it./load", "fit n=3 s", "evaluate n=3 s", "failed",
                            "Z MB", "peak RSS MB"],
                           [(r["N"], r["solve_vm"], r["solve_compiled"], r["solve_processes"],
                             r["solve_compiled"] / r["N"] * 1e6, r["mean_newton_iterations"], r["fit_n3"],
                             r["evaluate_n3"], r["failed"], r["Z_MB"], r["peak_rss_MB"]) for r in rows_N])
            + "\nLog-log slope of time against N for N >= 1000 (1 = linear): "
            + ", ".join(f"{k} {v:.3f}" for k, v in d["slopes_N"].items())
            + f". Process pool start-up ({workers} workers, spawn, excluded above): {d['pool_startup_s']:.2f} s; the "
              "process results are checked identical to the serial ones.\n\n"
            + f"### Scaling with the DoF n ({d['n_loads_for_n_scan']} loads, one continuum solution)\n\n"
            + _bench.table(["n", "fit_prb s", "evaluate s", "e_x %", "failed equilibria"],
                           [(r["n"], r["fit"], r["evaluate"], r["e_x"], r["failed_equilibrium"]) for r in rows_n])
            + "\nLog-log slope against n for n >= 10: " + ", ".join(f"{k} {v:.2f}" for k, v in d["slopes_n"].items())
            + f"\n\nMachine: {_bench.machine()} (the load average says how busy it was).\n")


def _warm(_):
    """Start a worker and build the Functions it will use (excluded from the timings)."""
    beam = prbcas.Beam.ctr_inner_tube()
    prbcas.solve_beams(beam, prbcas.LoadSet.polar(f=(0, 0.0075, 3), psi=(0, 6, 3), m=(0, 0.2, 3)), compiled=True)
    return True


def _figure(rows_N, rows_n, workers, n_loads, fig_dir):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.3))
    N = np.array([r["N"] for r in rows_N], dtype=float)
    for key, style, label in (("solve_vm", "o-", "solve_beams, CasADi VM"),
                              ("solve_compiled", "s-", "solve_beams, compiled"),
                              ("solve_processes", "^-", f"solve_beams, compiled, {workers} processes"),
                              ("fit_n3", "d--", "fit_prb, n = 3"),
                              ("evaluate_n3", "v--", "evaluate, n = 3")):
        y = np.array([r[key] for r in rows_N], dtype=float)
        ok = np.isfinite(y)
        a1.loglog(N[ok], y[ok], style, label=label, ms=5)
    ref = np.array([r["solve_compiled"] for r in rows_N])
    a1.loglog(N, ref[-1] * N / N[-1], "k:", lw=1, label="∝ N (slope 1)")
    a1.set_xlabel("number of loads N")
    a1.set_ylabel("wall time (s)")
    a1.set_title("Cost against N (CTR inner tube)")
    a1.grid(True, which="both", alpha=0.3)
    a1.legend(fontsize=8)
    n = np.array([r["n"] for r in rows_n], dtype=float)
    a2.loglog(n, [r["fit"] for r in rows_n], "o-", label="fit_prb (Eq. 10, 14)")
    a2.loglog(n, [r["evaluate"] for r in rows_n], "s-", label="evaluate (Eq. 16)")
    a2.set_xlabel("PRB degrees of freedom n")
    a2.set_ylabel("wall time (s)")
    a2.set_title(f"Cost against n ({n_loads} loads)")
    a2.grid(True, which="both", alpha=0.3)
    a2.legend(fontsize=8)
    fig.tight_layout()
    path = C.save_figure(fig, _bench.figure_path(fig_dir, "scaling"), dpi=120)
    print(f"figure: {path}")


if __name__ == "__main__":
    main()
