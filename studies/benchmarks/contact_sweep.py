"""A sweep against one obstacle beside the same sweep without it, per load (issue 27).

The V-A catheter under lateral tip forces fy = 0.0005 … 0.2 N (``--loads``, default 40; ``--quick``
8), in increasing order, solved two ways on the default mesh:

* **free** — ``prbcas.solve_beams(beam, loads)``: the continuum sweep without obstacles;
* **one wall** — ``prbcas.solve_beams(beam, loads, obstacles=[Wall((0, 5), (0, -1))])``: a wall
  5 mm above the catheter, which its tip reaches at fy ≈ 3EI·5 mm/S³ = 2.1 mN; each load starts from the
  previous solution (the constrained minimisation, IPOPT, then the exact contact conditions by root
  finding on the collocation with a knot at the contact).

Both are timed after a warm-up that builds the Functions (best of ``--repeats``); the table gives
the time per load side by side, the loads in contact and the failures.

Run: ``python -m studies.benchmarks.contact_sweep [--quick] [--out DIR] [--repeats R] [--loads N]`` →
``studies/results/benchmarks/contact_sweep.{json,md}``.
"""

from __future__ import annotations

import time

import numpy as np

import prbcas
from studies import _common as C
from studies.benchmarks import _bench


def loads(n: int) -> np.ndarray:
    """n lateral tip forces (N), increasing: rows [0, fy, 0]."""
    return np.column_stack([np.zeros(n), np.geomspace(0.0005, 0.2, n), np.zeros(n)])


def timed(beam, W, obstacles, repeats: int) -> dict:
    """Best-of-``repeats`` wall time of one sweep, after a two-load warm-up."""
    kw = {} if obstacles is None else {"obstacles": obstacles}
    t0 = time.perf_counter()
    prbcas.solve_beams(beam, W[:2], **kw)
    warm = time.perf_counter() - t0
    best, sol = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        sol = prbcas.solve_beams(beam, W, **kw)
        best = min(best, time.perf_counter() - t0)
    ok = np.asarray(sol.success)
    touching = 0 if obstacles is None else int(sum(bool(c) for c in sol.contacts))
    return {"seconds": best, "per_load_ms": 1e3 * best / len(W), "warm_up_s": warm,
            "failed": int((~ok).sum()), "in_contact": touching}


def main(argv=None) -> dict:
    p = C.parser(__doc__, __spec__)
    p.add_argument("--repeats", type=int, default=None, help="repeats per timing (best taken; default 2, quick 1)")
    p.add_argument("--loads", type=int, default=None, help="number of tip loads (default 40, quick 8)")
    args = _bench.defaults(p.parse_args(argv), repeats=(2, 1))
    res_dir, _ = _bench.output_dirs(args)
    n = args.loads or (8 if args.quick else 40)
    beam, W = prbcas.Beam.catheter(), loads(n)
    wall = [prbcas.Wall((0.0, 5.0), (0.0, -1.0))]
    rows = {"free": timed(beam, W, None, args.repeats), "one wall": timed(beam, W, wall, args.repeats)}
    base = rows["free"]["per_load_ms"]
    lines = ["| sweep | loads | ms per load | × free | in contact | failed |", "|---|---|---|---|---|---|"]
    for key, r in rows.items():
        r["ratio_to_free"] = r["per_load_ms"] / base
        lines.append(f"| {key} | {n} | {r['per_load_ms']:.2f} | {r['ratio_to_free']:.1f} | {r['in_contact']} | "
                     f"{r['failed']} |")
    data = {"machine": _bench.machine(), "loads": n, "repeats": args.repeats, "rows": rows}
    _bench.write(res_dir, "contact_sweep", data, "\n".join(lines) + "\n")
    return data


if __name__ == "__main__":
    main()
