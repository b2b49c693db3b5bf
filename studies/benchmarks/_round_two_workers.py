"""The measurements of ``round_two.py``, each run in a fresh process against whichever prbcas is on
``PYTHONPATH`` (the new code or the previous code's, extracted by ``round_two.py``):

    python -m studies.benchmarks._round_two_workers NAME --out FILE.npz [--repeats R] [--K K] [--bvp]

prints one JSON line (the timings) and saves the arrays of the accuracy check to ``FILE.npz``.
``NAME`` is ``chain`` (6820 CTR loads, then ``fit_prb`` and ``evaluate`` at n = 100), ``mesh`` (one
``solve_beam`` on ``Mesh(K, 5)``) or ``continuum`` (682 CTR loads, VM and compiled, with a cProfile
split and, with ``--bvp``, SciPy ``solve_bvp``). Only prbcas's public names are used (and the
module paths of both layouts), so that the previous code runs them too.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import json
import os
import pstats
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from studies.benchmarks import _bench


def relative_difference(a, b) -> float:
    """max|a − b| / max|b| (NaN entries ignored)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.nanmax(np.abs(a - b)) / max(np.nanmax(np.abs(b)), 1e-300))


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _best(fn, repeats):
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


# -- workers (run in a fresh process, against whichever prbcas is on PYTHONPATH) -----------------
def worker_chain(out: Path, repeats: int):
    import prbcas

    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(**_bench.CTR_LOADS)
    prbcas.solve_beams(beam, loads, compiled=False)
    t_c, sol = _best(lambda: prbcas.solve_beams(beam, loads, compiled=False), repeats)
    t_fit, model = _best(lambda: prbcas.fit_prb(beam, dof=100, solution=sol), repeats)
    t_eval, err = _best(lambda: prbcas.evaluate(model, beam, solution=sol, details=True), max(1, repeats - 1))
    pl = err["per_load"]
    keys = ("e_x", "e_y", "e_theta", "e_fx", "e_fy", "e_m")
    errors = np.array([err[k] for k in keys])
    np.savez(out, stiffness=model.stiffness, tips=sol.tips, prb_tip=pl["prb_tip"], ok=pl["equilibrium_ok"],
             errors=errors, Z=sol.Z)
    # The conditioning of the n = 100 errors: how far they move when the continuum solutions move by
    # ulps (random signs, seeded), measured the same way as the new-against-previous comparison.
    floor = {}
    for ulps in (1, 8):
        moves = []
        for seed in range(3):
            flip = np.random.default_rng(100 * ulps + seed).choice([-1.0, 1.0], sol.Z.shape)
            moved = dataclasses.replace(sol, Z=sol.Z * (1 + ulps * np.finfo(float).eps * flip))
            e2 = prbcas.evaluate(prbcas.fit_prb(beam, dof=100, solution=moved), beam, solution=moved)
            moves.append(relative_difference(np.array([e2[k] for k in keys]), errors))
        floor[f"{ulps}_ulp"] = moves
    return {"continuum_s": t_c, "fit_n100_s": t_fit, "evaluate_n100_s": t_eval, "errors_moved_by_ulps": floor,
            "n_failed_equilibrium": int(err["n_failed_equilibrium"]), "prbcas": prbcas.__file__}


def worker_mesh(out: Path, K: int):
    import prbcas

    Mesh = prbcas.Mesh
    beam = prbcas.Beam.ctr_inner_tube()
    t0 = time.perf_counter()
    sol = prbcas.solve_beam(beam, [0.005, 0.003, 0.1], mesh=Mesh(K, 5))
    t = time.perf_counter() - t0
    np.savez(out, tip=sol.tip)
    return {"K": K, "seconds": t, "peak_rss_MB": _peak_mb(), "success": bool(sol.success)}


def worker_continuum(out: Path, repeats: int, with_bvp: bool):
    import prbcas

    try:
        from prbcas.planar.sweep import continuation_order
    except ImportError:  # the previous layout
        from prbcas.sweep import continuation_order

    os.environ["PRBCAS_CACHE_DIR"] = tempfile.mkdtemp(prefix="prbcas_round_two_")  # compile measured apart
    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(**_bench.CTR_LOADS)
    sub = loads.subset(np.arange(0, len(loads), 10))
    W = sub.wrenches
    order = continuation_order(W)
    prbcas.solve_beams(beam, sub, compiled=False)
    t_vm, sol = _best(lambda: prbcas.solve_beams(beam, sub, compiled=False), repeats)
    t0 = time.perf_counter()
    prbcas.solve_beams(beam, sub, compiled=True)
    t_compile = time.perf_counter() - t0
    t_cc, sol_c = _best(lambda: prbcas.solve_beams(beam, sub, compiled=True), repeats)
    res = {"n_loads": len(sub), "vm_s": t_vm, "compiled_s": t_cc, "first_compiled_call_s": t_compile,
           "iterations_mean": float(sol.iterations.mean()), "failed": int(sol.n_failed),
           "vm_vs_compiled_max_dz": float(np.abs(sol.Z - sol_c.Z).max())}
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(repeats):
        prbcas.solve_beams(beam, sub, compiled=True)
    prof.disable()
    res["profile"] = _split(prof, repeats * len(sub))
    if with_bvp:
        from studies.benchmarks.continuum_throughput import run_solve_bvp

        S, EI, k0 = beam.length, float(beam.EI(0.0)), float(beam.curvature(0.0))
        t0 = time.perf_counter()
        tips, secs, _, ok = run_solve_bvp(W[order], EI, k0, S, 1e-8)
        res["solve_bvp_s"] = time.perf_counter() - t0
        res["solve_bvp_failed"] = int((~ok).sum())
        res["solve_bvp_tip_vs_prbcas_over_S"] = float(np.abs(tips[:, :2] - sol.tips[order, :2]).max() / S)
    np.savez(out, tips=sol.tips)
    return res


def _split(prof, n_loads) -> dict:
    """Per-load microseconds by part of the solve_beams call (cProfile cumulative times)."""
    parts = {"engine (CasADi Function calls; the new engine includes the checks' compression and gap)":
             lambda f, n: "Function_call" in n or (n == "_evaluate" and "newton" in f),
             "acceptance (Solvers.accepted)": lambda f, n: n == "accepted" and "solvers.py" in f,
             "stability check (Collocation.unstable)": lambda f, n: n == "unstable" and "collocation.py" in f,
             "resolution check (Collocation.resolution_gap)": lambda f, n: n == "resolution_gap" and "collocation" in f,
             "DM → NumPy conversions (DM.full)": lambda f, n: n == "full" and "casadi" in f}
    stats = pstats.Stats(prof).stats
    total = max(row[3] for (f, _, n), row in stats.items() if n == "solve_beams")
    out = {label: 1e6 * sum(row[3] for (f, _, n), row in stats.items() if test(f, n)) / n_loads
           for label, test in parts.items()}
    out["rest (Python: ordering, chunking, bookkeeping)"] = 1e6 * total / n_loads - sum(out.values())
    out["total solve_beams"] = 1e6 * total / n_loads
    return out


WORKERS = {"chain": worker_chain, "mesh": worker_mesh, "continuum": worker_continuum}


def main(argv=None):
    ap = argparse.ArgumentParser(prog=f"python -m {__spec__.name}", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("name", choices=sorted(WORKERS), help="the measurement")
    ap.add_argument("--out", required=True, help="the .npz file of the arrays")
    ap.add_argument("--K", type=int, default=16, help="mesh intervals (mesh)")
    ap.add_argument("--bvp", action="store_true", help="also SciPy solve_bvp (continuum)")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    kw = {"chain": dict(repeats=args.repeats), "mesh": dict(K=args.K),
          "continuum": dict(repeats=max(args.repeats, 5), with_bvp=args.bvp)}[args.name]
    print(json.dumps(WORKERS[args.name](Path(args.out), **kw)))


if __name__ == "__main__":
    main()
