"""Per-load solve time of Newton (the batch engine) and IPOPT on the CTR inner tube (issue 2).

Both solvers go through ``prbcas.solve_beams`` on the same loads (every tenth load of the V-B grid
of 6820, in the same run; ``--quick``: every hundredth), after one warm-up call that builds the
CasADi Functions. The timings are printed; nothing is written.

    python -m studies.benchmarks.solver_per_load [--quick]
"""

import time

import numpy as np

import prbcas
from studies import _common as C


def main(argv=None) -> dict:
    args = C.parser(__doc__, __spec__).parse_args(argv)
    step = 100 if args.quick else 10
    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(f=(0, 0.0075, 11), psi=(0, 2 * np.pi, 31), m=(0, 0.2, 20))
    sub = loads.subset(np.arange(0, len(loads), step))
    out = {}
    for solver in ("newton", "ipopt"):
        prbcas.solve_beams(beam, sub.subset([0, 1]), solver=solver)  # build the Functions
        t0 = time.perf_counter()
        sol = prbcas.solve_beams(beam, sub, solver=solver)
        dt = time.perf_counter() - t0
        out[solver] = sol
        print(f"{solver:7s} {len(sub)} loads: {1e3 * dt / len(sub):.3f} ms per load, "
              f"{sol.iterations.mean():.2f} iterations per load, {sol.n_failed} failed")
    gap = np.abs(out["newton"].tips - out["ipopt"].tips).max()
    print(f"largest tip difference Newton vs IPOPT: {gap:.2e} mm")
    return out


if __name__ == "__main__":
    main()
