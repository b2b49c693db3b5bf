"""Sweeps with loads along the member against the same tip-load sweep (issue 26), per load, in one run.

The CTR inner tube (Section V-B) under the 6820 tip wrenches of Table IV/V (f ∈ [0, 7.5] mN,
ψ ∈ [0, 2π], m ∈ [0, 200] mN·mm; ``--quick``: every 20th load), solved by ``prbcas.solve_beams``
four ways on the default mesh (16 × 5):

* **tip** — the tip wrenches alone (the tip-load engine);
* **distributed** — the same wrenches plus the tube's weight as a uniform distributed force
  (nitinol, 6450 kg/m³, gravity along −y);
* **two point loads** — the same wrenches plus point wrenches at 0.4 S and 0.75 S (a knot is added
  off the uniform mesh for 0.4 S, so the mesh is not uniform);
* **distributed per load** — the weight scaled per load (an (N, 2) array), so every load has its own
  parameter vector.

Each is timed in CasADi's virtual machine (``compiled=False``) and, where a C compiler is found, as
compiled C (``compiled=True``, the one-off compile apart), best of ``--repeats``, after a warm-up
that builds the Functions. The target is a per-load cost within about 1.5× the tip sweep's.

Run: ``python -m studies.benchmarks.loads_along_sweep [--quick] [--out DIR] [--repeats R]`` →
``studies/results/benchmarks/loads_along_sweep.{json,md}``.
"""

from __future__ import annotations

import time

import numpy as np

import prbcas
from studies import _common as C
from studies.benchmarks import _bench

#: Nitinol's density (kg/m³).
NITINOL_DENSITY = 6450.0


def cases(beam, loads):
    """{name: load set} of the comparison."""
    area = np.pi * (0.406**2 - 0.203**2) / 4.0 * 1e-6  # m²
    q = prbcas.gravity_load(beam, linear_density=NITINOL_DENSITY * area)
    S, N = beam.length, len(loads)
    W = loads.wrenches
    scale = np.linspace(0.5, 1.5, N)[:, None]
    return {
        "tip": loads,
        "distributed": prbcas.LoadSet(W, distributed=q),
        "two point loads": prbcas.LoadSet(W, point_loads={0.4 * S: np.array([0.0, -1e-3, 0.0]),
                                                         0.75 * S: np.array([5e-4, 0.0, 0.01])}),
        "distributed per load": prbcas.LoadSet(W, distributed=scale * np.array(q)[None, :]),
    }


def timed(beam, loads, compiled: bool, repeats: int) -> dict:
    """Best-of-``repeats`` wall time of one sweep, after a warm-up (the Functions, and the compile)."""
    t0 = time.perf_counter()
    prbcas.solve_beams(beam, loads.subset([0, 1]), compiled=compiled)
    warm = time.perf_counter() - t0
    best, sol = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        sol = prbcas.solve_beams(beam, loads, compiled=compiled)
        best = min(best, time.perf_counter() - t0)
    used = sol.collocation.cached(("solvers", prbcas.ContinuumOptions()), lambda: None)
    return {"seconds": best, "per_load_us": 1e6 * best / len(loads), "warm_up_s": warm,
            "compiled": used is not None and used.engine.compiled_path is not None,
            "failed": int(sol.n_failed), "iterations": float(sol.iterations.mean()),
            "intervals": int(sol.collocation.n_intervals)}


def main(argv=None) -> dict:
    p = C.parser(__doc__, __spec__)
    p.add_argument("--repeats", type=int, default=None, help="repeats per timing (best taken; default 2, quick 1)")
    args = _bench.defaults(p.parse_args(argv), repeats=(2, 1))
    res_dir, _ = _bench.output_dirs(args)
    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(**_bench.CTR_LOADS)
    if args.quick:
        loads = loads.subset(np.arange(0, len(loads), 20))
    rows = {}
    for compiled in (False, True):
        for name, ls in cases(beam, loads).items():
            rows[f"{name} ({'C' if compiled else 'VM'})"] = timed(beam, ls, compiled, args.repeats)
    lines = ["| sweep | engine | loads | µs per load | × tip | iterations | failed | intervals |",
             "|---|---|---|---|---|---|---|---|"]
    for key, r in rows.items():
        engine = "C" if key.endswith("(C)") else "VM"
        base = rows[f"tip ({engine})"]["per_load_us"]
        r["ratio_to_tip"] = r["per_load_us"] / base
        shown = engine if engine == "VM" or r["compiled"] else "C (not available: VM)"
        lines.append(f"| {key.rsplit(' (', 1)[0]} | {shown} | {len(loads)} | {r['per_load_us']:.1f} | "
                     f"{r['ratio_to_tip']:.2f} | {r['iterations']:.2f} | {r['failed']} | {r['intervals']} |")
    data = {"machine": _bench.machine(), "loads": len(loads), "repeats": args.repeats, "rows": rows}
    _bench.write(res_dir, "loads_along_sweep", data, "\n".join(lines) + "\n")
    return data


if __name__ == "__main__":
    main()
