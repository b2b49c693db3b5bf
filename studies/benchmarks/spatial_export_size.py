"""Size and compile time of the spatial PRB export against the number of joints.

For n joints, a spatial PRB model of the V-B CTR tube (equal segments l = S/n, the uniform-rod
stiffness, no-load rotations of the 27 mm arc) is exported as :mod:`prbcas.spatial.export` does
(:func:`prbcas.spatial.export.exported_functions`, then CasADi's C code generation as
:func:`prbcas.io.export.generated_c` writes it), and the run records

* the time to build the Functions and to generate the C code (s),
* the size of ``spatial_prb_model.c`` (kB) and of each ``sprb_*.casadi`` file (kB),
* the wall time of ``gcc -O2 -c spatial_prb_model.c`` (s; skipped past ``--compile-timeout``),
* the time per call of each compiled Function (µs): the object linked into a small C program that calls
  it in a loop (q perturbed each call, a result summed so nothing is optimised away; clock_gettime).

The machine is shared (2 cores, other jobs running): treat times as indicative; sizes are exact.

Run: ``python -m studies.benchmarks.spatial_export_size [--quick] [--out DIR] [--dofs 3 10 30]`` →
``studies/results/benchmarks/spatial_export_size.{json,md}``; ``--quick``: n = 3 and 10.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from studies import _common as C
from studies.benchmarks import _bench

NAME = "spatial_export_size"
CALLS = 100_000

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "spatial_prb_model.h"
#define NQ (3 * %(n)d)
typedef int (*fn_t)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int);
typedef int (*work_t)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);
static void run(const char* name, fn_t f, work_t wk, long calls) {
  casadi_int na, nr, ni, nw;
  wk(&na, &nr, &ni, &nw);
  const casadi_real** arg = malloc(sizeof(casadi_real*) * (na + 2));
  casadi_real** res = malloc(sizeof(casadi_real*) * (nr + 1));
  casadi_int* iw = malloc(sizeof(casadi_int) * (ni + 1));
  casadi_real* w = malloc(sizeof(casadi_real) * (nw + 1));
  static casadi_real q[NQ], wr[6] = {0.1, 0.2, 0.3, 0.01, 0.02, 0.03}, out[6 * NQ + 36];
  for (int k = 0; k < NQ; ++k) q[k] = 0.03 * (k + 1);
  arg[0] = q; arg[1] = wr; res[0] = out;
  double sum = 0.0;
  struct timespec t0, t1;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  for (long c = 0; c < calls; ++c) { q[c %% NQ] += 1e-9; f(arg, res, iw, w, 0); sum += out[c %% 12]; }
  clock_gettime(CLOCK_MONOTONIC, &t1);
  printf("%%s %%.6f\n", name, ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / calls / 1e3);
  fprintf(stderr, "checksum %%g\n", sum);
}
int main(void) {
  run("sprb_fk", sprb_fk, sprb_fk_work, %(calls)d);
  run("sprb_jacobian", sprb_jacobian, sprb_jacobian_work, %(calls)d);
  run("sprb_equilibrium_residual", sprb_equilibrium_residual, sprb_equilibrium_residual_work, %(calls)d);
  run("sprb_cartesian_compliance", sprb_cartesian_compliance, sprb_cartesian_compliance_work, %(calls)d);
  return 0;
}
"""
DOFS, QUICK_DOFS = (3, 10, 30), (3, 10)


def spatial_model(n: int):
    """The n-joint spatial chain of the CTR inner tube's unloaded arc (closed-form uniform-rod stiffness)."""
    from prbcas.spatial import Rod, SpatialPRBModel

    rod = Rod.ctr_inner_tube()
    S = rod.length
    kappa = float(np.ravel(rod.curvature(np.array([0.0])))[1])
    EI, _, GJ = (float(v) for v in np.ravel(rod.stiffness(np.array([0.0]))))
    l = S / n
    k = np.tile([EI / l, EI / l, GJ / l], (n, 1))
    k[0] *= 2
    phi0 = np.zeros((n, 3))
    phi0[:, 1] = kappa * l
    phi0[0, 1] = kappa * l / 2
    return SpatialPRBModel(np.full(n, l), k, phi0, [0.0, kappa * l / 2, 0.0])


def measure(n: int, work: Path, cc: str | None, timeout: float) -> dict:
    """Build, generate and compile the n-joint export in ``work``; sizes in kB, times in s."""
    from prbcas.io.export import generated_c
    from prbcas.spatial.export import C_NAME, c_preamble, exported_functions

    model = spatial_model(n)
    t0 = time.perf_counter()
    fns = exported_functions(model)
    t1 = time.perf_counter()
    c_text, h_text = generated_c(fns, C_NAME, c_preamble(model))
    t2 = time.perf_counter()
    out = work / f"n{n}"
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{C_NAME}.c").write_bytes(c_text)
    (out / f"{C_NAME}.h").write_bytes(h_text)
    sizes = {}
    for name, f in fns.items():
        f.save(str(out / f"{name}.casadi"))
        sizes[name] = (out / f"{name}.casadi").stat().st_size / 1e3
    row = {"dof": n, "build_s": t1 - t0, "codegen_s": t2 - t1, "c_kB": len(c_text) / 1e3, "casadi_kB": sizes,
           "gcc_O2_s": None, "gcc_note": "no C compiler" if cc is None else ""}
    if cc is not None:
        t3 = time.perf_counter()
        try:
            subprocess.run([cc, "-O2", "-c", f"{C_NAME}.c", "-o", f"{C_NAME}.o"], cwd=out, check=True,
                           timeout=timeout, capture_output=True)
            row["gcc_O2_s"] = time.perf_counter() - t3
        except subprocess.TimeoutExpired:
            row["gcc_note"] = f"over {timeout:g} s (stopped)"
            return row
        (out / "harness.c").write_text(HARNESS % {"n": n, "calls": CALLS})
        subprocess.run([cc, "-O2", "-std=c99", "-o", "harness", "harness.c", f"{C_NAME}.o", "-lm"], cwd=out, check=True,
                       capture_output=True)
        lines = subprocess.run([str(out / "harness")], capture_output=True, text=True, check=True).stdout.split("\n")
        row["call_us"] = {name: float(v) for name, v in (line.split() for line in lines if line.strip())}
    return row


def main(argv=None) -> None:
    parser = C.parser(__doc__, __spec__)
    parser.add_argument("--dofs", type=int, nargs="+", default=None, help="numbers of joints (default 3 10 30)")
    parser.add_argument("--compile-timeout", type=float, default=900.0, help="stop gcc after this many seconds")
    args = parser.parse_args(argv)
    dofs = args.dofs or (QUICK_DOFS if args.quick else DOFS)
    res_dir, _ = _bench.output_dirs(args)
    cc = shutil.which("gcc") or shutil.which("cc")
    with tempfile.TemporaryDirectory(prefix="prbcas-export-size-") as tmp:
        rows = [measure(n, Path(tmp), cc, args.compile_timeout) for n in dofs]
    columns = ["n", "build (s)", "codegen (s)", "C (kB)", "largest .casadi (kB)", "gcc -O2 (s)", "fk (µs)",
               "jacobian (µs)", "residual (µs)", "compliance (µs)"]
    calls = ("sprb_fk", "sprb_jacobian", "sprb_equilibrium_residual", "sprb_cartesian_compliance")
    table = _bench.table(columns, [[r["dof"], r["build_s"], r["codegen_s"], r["c_kB"], max(r["casadi_kB"].values()),
                                    r["gcc_O2_s"] if r["gcc_O2_s"] is not None else r["gcc_note"],
                                    *(r.get("call_us", {}).get(c, "-") for c in calls)] for r in rows])
    md = f"# Spatial export size and compile time\n\n{table}\nCompiler: {cc}.\n"
    _bench.write(res_dir, NAME, {"rows": rows, "machine": _bench.machine(), "compiler": cc}, md)


if __name__ == "__main__":
    main()
