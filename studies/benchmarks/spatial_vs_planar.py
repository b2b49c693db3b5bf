"""Issue 30: the spatial rod sweep's cost per load against the planar sweep's, on the same in-plane loads.

The CTR inner tube as a planar beam (``prbcas.Beam.ctr_inner_tube()``, ``prbcas.solve_beams``) and as a
spatial rod (``prbcas.spatial.Rod.ctr_inner_tube()``, ``prbcas.spatial.solve_rods``), default meshes, on
the in-plane loads f in linspace(0, 7.5e-3, 6) × 12 directions × m in linspace(0, 0.2, 4) (288; --quick:
3 × 6 × 2 = 36), the spatial wrench w = (fx, fy, 0, 0, 0, m). Side by side in one run, interleaved
``--repeats`` times (best kept, wall and CPU time of this process, the machine being shared):

* the planar sweep with its defaults (the engine it picks is named), in CasADi's virtual machine
  (``compiled=False``) and as the compiled C loop (``compiled=True``, :mod:`prbcas.planar.newton_cloop`);
* the spatial sweep with the NumPy block Newton of :mod:`prbcas.spatial.newton` (``compiled=False``, the
  engine before issue 30) and with the same iteration compiled to C (:mod:`prbcas.spatial.newton_c`,
  ``compiled=True``); the two checked against each other (statuses, max position difference / S).

Also: the first-use compile of the C library (code generation + gcc, in an empty temporary cache, then
the lookup in the cache in use), the Jacobian factorisations and Newton steps per load, the cost of the
C engine's parts (one G, a chord solve, a fresh solve), and a cProfile of the compiled sweep (where the
time per load goes).

Run: ``python -m studies.benchmarks.spatial_vs_planar [--quick] [--out DIR] [--repeats 5]``
→ ``studies/results/benchmarks/spatial_vs_planar.{json,md}``.
"""

from __future__ import annotations

import cProfile
import os
import pstats
import tempfile
import time

import numpy as np

import prbcas
from prbcas.planar.collocation import discretise
from prbcas.planar.solvers import solvers_for as planar_solvers
from prbcas.spatial import Rod, RodNewtonOptions, RodOptions, newton_c, solve_rods
from prbcas.spatial.collocation import discretise_rod
from prbcas.spatial.newton import BlockNewton
from prbcas.spatial.solvers import solvers_for
from studies import _common as C
from studies.benchmarks import _bench

ENGINES = {"spatial, NumPy block Newton (before)": RodOptions(newton=RodNewtonOptions(compiled=False)),
           "spatial, compiled C block Newton": RodOptions(newton=RodNewtonOptions(compiled=True))}


def loads(quick: bool):
    """(planar loads (N, 3), spatial wrenches (N, 6)) of the module notes."""
    f, n_dir, m = (np.linspace(0, 7.5e-3, 3), 6, np.linspace(0, 0.2, 2)) if quick else \
        (np.linspace(0, 7.5e-3, 6), 12, np.linspace(0, 0.2, 4))
    th = np.linspace(0, 2 * np.pi, n_dir, endpoint=False)
    P = np.array([(a * np.cos(t), a * np.sin(t), mm) for a in f for t in th for mm in m])
    W = np.zeros((len(P), 6))
    W[:, 0], W[:, 1], W[:, 5] = P[:, 0], P[:, 1], P[:, 2]
    return P, W


def first_compile(rod) -> dict:
    """Seconds of the C library's first use: in an empty cache (code generation + compile), then in the
    cache in use (a lookup by recipe, or the same compile when it is not there yet)."""
    engine = BlockNewton(discretise_rod(rod), 1e-13, 1e-15, 25, 0.3)
    before = os.environ.get("PRBCAS_CACHE_DIR")
    with tempfile.TemporaryDirectory(prefix="prbcas_cold_") as tmp:
        os.environ["PRBCAS_CACHE_DIR"] = tmp
        t0 = time.perf_counter()
        cold = newton_c.compiled_block_newton(engine, build=True)
        t_cold = time.perf_counter() - t0
    if before is None:
        os.environ.pop("PRBCAS_CACHE_DIR")
    else:
        os.environ["PRBCAS_CACHE_DIR"] = before
    t0 = time.perf_counter()
    warm = newton_c.compiled_block_newton(engine, build=True)
    return {"compiler": newton_c.compiler(), "cold_compile_s": t_cold, "built": cold is not None,
            "cache_lookup_or_compile_s": time.perf_counter() - t0, "library": warm.library if warm else None}


def sweeps(beam, rod, P, W, repeats: int) -> tuple[dict, dict]:
    """Best wall and CPU microseconds per load of every sweep, and the spatial solutions."""
    runs = {"planar (prbcas.solve_beams, defaults)": lambda: prbcas.solve_beams(beam, P),
            "planar, CasADi's VM (compiled=False)": lambda: prbcas.solve_beams(beam, P, compiled=False),
            "planar, compiled C loop (compiled=True)": lambda: prbcas.solve_beams(beam, P, compiled=True)}
    runs.update({k: (lambda o=o: solve_rods(rod, W, options=o)) for k, o in ENGINES.items()})
    for fn in runs.values():
        fn()  # builds every Function, solves w = 0
    best = {k: [np.inf, np.inf] for k in runs}
    sols = {}
    for _ in range(repeats):
        for k, fn in runs.items():
            t0, c0 = time.perf_counter(), time.process_time()
            sols[k] = fn()
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            best[k] = [min(best[k][0], 1e6 * wall / len(P)), min(best[k][1], 1e6 * cpu / len(P))]
    return best, sols


def parts(rod, W) -> dict:
    """Microseconds (CPU, best of 5) of the compiled engine's parts near a solution of the sweep."""
    sv = solvers_for(discretise_rod(rod), ENGINES["spatial, compiled C block Newton"])
    eng = sv.block
    w = W[len(W) // 2]
    memo: dict = {}
    z, _, _ = eng.solve(sv.col.straight_guess(), w, memo)
    mem = memo["compiled"]

    def best(fn, n=100):
        out = np.inf
        for _ in range(5):
            c0 = time.process_time()
            for _ in range(n):
                fn()
            out = min(out, 1e6 * (time.process_time() - c0) / n)
        return out

    def chord():
        mem[2][0] = 1
        return eng.solve(z, w * 1.002, memo)

    def fresh():
        mem[2][0] = 0
        return eng.solve(z, w * 1.002, memo)

    return {"G and its norm": best(lambda: eng.evaluate(z, w), 1000),
            f"chord solve ({chord()[1]} steps, no factorisation)": best(chord),
            f"fresh solve ({fresh()[1]} steps, 1 factorisation)": best(fresh),
            "resolution gap": best(lambda: eng.resolution_gap(z), 1000)}


def profile(rod, W, top: int = 12) -> list:
    """cProfile of one compiled sweep: (function, CPU µs per load in it, calls per load), by own time."""
    options = ENGINES["spatial, compiled C block Newton"]
    pr = cProfile.Profile(time.process_time)
    pr.enable()
    solve_rods(rod, W, options=options)
    pr.disable()
    st = pstats.Stats(pr).stats
    rows = sorted(((f"{os.path.basename(k[0])}:{k[2]}", v[2], v[0]) for k, v in st.items()), key=lambda r: -r[1])
    return [[name, 1e6 * t / len(W), calls / len(W)] for name, t, calls in rows[:top]]


def main(argv=None):
    ap = C.parser(__doc__, __spec__)
    ap.add_argument("--repeats", type=int, help="interleaved repeats of the sweeps, best kept (default 5; --quick 2)")
    args = ap.parse_args(argv)
    _bench.defaults(args, repeats=(5, 2))
    res_dir, _ = _bench.output_dirs(args)
    beam, rod = prbcas.Beam.ctr_inner_tube(), Rod.ctr_inner_tube()
    P, W = loads(args.quick)
    compile_info = first_compile(rod)
    best, sols = sweeps(beam, rod, P, W, args.repeats)
    old, new = (sols[k] for k in ENGINES)
    S = rod.length
    same = [a.value for a in old.status] == [b.value for b in new.status]
    ok = old.success & new.success
    positions = lambda sol: sol.Z[ok].reshape(ok.sum(), -1, 7)[..., 4:7]  # noqa: E731
    diff = float(np.abs(positions(old) - positions(new)).max())
    counts = {}
    for k, o in ENGINES.items():
        sv = solvers_for(discretise_rod(rod), o)
        f0 = sv.factorisations
        s = solve_rods(rod, W, options=o)
        counts[k] = {"factorisations_per_load": (sv.factorisations - f0) / len(W),
                     "newton_steps_per_load": float(np.mean(s.iterations)), "engine": type(sv.block).__name__}
    planar_keys = [k for k in best if k.startswith("planar")]
    ratio = {k: {p: best[k][1] / best[p][1] for p in planar_keys} for k in ENGINES}
    eng_planar = planar_solvers(discretise(beam)).engine
    planar_engine = f"compiled {eng_planar.compiled_path.name}" if eng_planar.compiled_path else "CasADi's VM"
    data = {"machine": _bench.machine(), "loads": len(P), "repeats": args.repeats, "compile": compile_info,
            "planar_engine": planar_engine, "us_per_load_wall_cpu": best, "ratio_to_planar_cpu": ratio,
            "counts": counts, "statuses_equal": same, "max_position_diff_over_S": diff / S,
            "statuses": {k: sorted({s.value for s in v.status}) for k, v in sols.items() if k in ENGINES},
            "compiled_parts_us": parts(rod, W), "profile_us_per_load": profile(rod, W)}
    rows = [[k, v[0], v[1], *(("—",) * len(planar_keys) if k in planar_keys else
                              (f"{ratio[k][p]:.2f}" for p in planar_keys))] for k, v in best.items()]
    md = (f"# Spatial vs planar sweep per load (issue 30)\n\n{len(P)} in-plane loads, CTR inner tube, default meshes, "
          f"best of {args.repeats} interleaved runs; load average {data['machine']['load_average']}; "
          f"planar engine: {planar_engine}.\n\n"
          + _bench.table(["sweep", "µs / load (wall)", "µs / load (CPU)", "× planar defaults (CPU)",
                          "× planar VM (CPU)", "× planar C loop (CPU)"], rows)
          + f"\nNumPy vs compiled spatial: statuses equal {same}, max position difference {diff / S:.2g}·S; "
          + "; ".join(f"{k}: {c['factorisations_per_load']:.3f} factorisations and {c['newton_steps_per_load']:.2f} "
                      "steps per load" for k, c in counts.items())
          + f".\n\nFirst use of the C library: {compile_info['cold_compile_s']:.1f} s in an empty cache (code "
          f"generation + {compile_info['compiler']}), {compile_info['cache_lookup_or_compile_s']:.2f} s in the cache "
          "in use.\n\nCompiled engine's parts (CPU µs):\n\n"
          + _bench.table(["part", "µs"], list(data["compiled_parts_us"].items()))
          + "\nWhere the compiled sweep's time goes (cProfile, CPU µs per load by own time):\n\n"
          + _bench.table(["function", "µs / load", "calls / load"], data["profile_us_per_load"]))
    _bench.write(res_dir, "spatial_vs_planar", data, md)
    return data


if __name__ == "__main__":
    main()
