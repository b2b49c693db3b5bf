"""Time per call of the exported PRB Jacobian: compiled C against the CasADi virtual machine.

For n = 10 and n = 30 joints, a PRB model of the V-B CTR tube (equal segments l = S/n; stiffness of
the uniform-beam closed form k1 = 2EI/l, k_i = EI/l; no-load angles of the 27 mm arc) is exported
with :func:`prbcas.io.export.export_model`, and ``prb_jacobian`` (φ[n] → J, 3×n) is timed, all in one run:

* **C, timing loop**: the generated ``prb_model.c`` compiled with ``cc -O2`` into a small C program
  that calls ``prb_jacobian(arg, res, iw, w, mem)`` in a loop (φ perturbed each call, result summed so
  nothing is optimised away); clock_gettime around the loop.
* **C via ctypes**: the same code as a shared library called from Python once per evaluation (what a
  Python controller would see; dominated by the ctypes call overhead).
* **CasADi VM, per call**: ``casadi.Function.load("prb_jacobian.casadi")`` called from Python with a
  NumPy vector (includes Python/DM conversion overhead).
* **CasADi VM, batched**: the loaded Function mapped over 10 000 columns (``f.map(N, "serial")``),
  one call: the virtual machine's own cost per evaluation, Python overhead amortised.

Each figure is the median over repeats. The machine is shared (2 cores, other jobs running), so
treat the numbers as indicative; the ratios within one run are the point.

``--quick``: n = 10 only, 3 repeats of a tenth of the calls.

Run: ``python -m studies.benchmarks.export_jacobian [--quick] [--out DIR]`` →
``studies/results/benchmarks/export_jacobian.md``.
"""

from __future__ import annotations

import ctypes
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

import prbcas
from prbcas import Beam, PRBModel
from prbcas.io.export import export_model
from studies import _common as C
from studies.benchmarks import _bench

DOFS = (10, 30)
REPEATS = 7

C_BENCH = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "prb_model.h"
#define N_DOF %(n)d
int main(int argc, char** argv) {
  long calls = atol(argv[1]);
  int repeats = atoi(argv[2]);
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  prb_jacobian_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  const casadi_real* arg[sz_arg > 1 ? sz_arg : 1];
  casadi_real* res[sz_res > 1 ? sz_res : 1];
  casadi_int iw[sz_iw > 0 ? sz_iw : 1];
  casadi_real w[sz_w > 0 ? sz_w : 1];
  casadi_real phi[N_DOF], J[3 * N_DOF];
  for (int i = 0; i < N_DOF; ++i) phi[i] = 0.03 * (i + 1);
  arg[0] = phi; res[0] = J;
  int mem = prb_jacobian_checkout();
  double sum = 0.0;
  for (int r = 0; r < repeats; ++r) {
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long c = 0; c < calls; ++c) {
      phi[c %% N_DOF] += 1e-9;
      prb_jacobian(arg, res, iw, w, mem);
      sum += J[(c * 7) %% (3 * N_DOF)];
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("%%.6f\n", ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / calls);
  }
  prb_jacobian_release(mem);
  fprintf(stderr, "checksum %%g\n", sum);
  return 0;
}
"""


def _model(n: int) -> PRBModel:
    beam = Beam.ctr_inner_tube()
    EI, S, kappa = float(beam.EI(0.0)), beam.length, float(beam.curvature(0.0))
    l = S / n
    k = np.full(n, EI / l)
    k[0] = 2 * EI / l
    phi0 = np.full(n, kappa * l)
    phi0[0] = kappa * l / 2  # chords of the arc
    return PRBModel(np.full(n, l), k, phi0, tip_offset=kappa * l / 2)


def _compiler() -> str:
    for name in ("cc", "gcc", "clang"):
        if shutil.which(name):
            return shutil.which(name)
    raise SystemExit("no C compiler found (cc, gcc or clang)")


def _median_time(fn, calls: int, repeats: int = REPEATS) -> float:
    """Median seconds per call of ``fn`` over ``repeats`` batches of ``calls``."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        times.append((time.perf_counter() - t0) / calls)
    return statistics.median(times)


def bench(n: int, work: Path, cc: str, repeats: int = REPEATS, scale: float = 1.0) -> dict:
    """Export the n-joint model into ``work`` and time ``prb_jacobian`` every way; ``scale`` scales the calls."""
    model = _model(n)
    out = work / f"n{n}"
    export_model(model, out)
    (out / "bench.c").write_text(C_BENCH % {"n": n})
    subprocess.run([cc, "-O2", "-std=c99", "-o", "bench", "bench.c", "prb_model.c", "-lm"], cwd=out, check=True)
    subprocess.run([cc, "-O2", "-fPIC", "-shared", "-o", "libprb.so", "prb_model.c", "-lm"], cwd=out, check=True)

    calls_c = int(200_000 * scale)
    lines = subprocess.run([str(out / "bench"), str(calls_c), str(repeats)], capture_output=True, text=True,
                           check=True).stdout.split()
    c_loop_ns = statistics.median(float(v) for v in lines)

    lib = ctypes.CDLL(str(out / "libprb.so"))
    real_p = ctypes.POINTER(ctypes.c_double)
    lib.prb_jacobian.argtypes = [ctypes.POINTER(real_p), ctypes.POINTER(real_p), ctypes.c_void_p,
                                 ctypes.c_void_p, ctypes.c_int]
    lib.prb_jacobian.restype = ctypes.c_int
    phi = np.ascontiguousarray(model.phi0 + 0.1)
    J = np.zeros(3 * n)
    arg = (real_p * 1)(phi.ctypes.data_as(real_p))
    res = (real_p * 1)(J.ctypes.data_as(real_p))
    f = lib.prb_jacobian
    assert f(arg, res, None, None, 0) == 0  # SZ_IW = SZ_W = 0 for this Function
    np.testing.assert_allclose(J.reshape(n, 3).T, model.jacobian(phi), rtol=0, atol=1e-12)
    ctypes_us = _median_time(lambda: f(arg, res, None, None, 0), int(20_000 * scale), repeats) * 1e6

    vm = ca.Function.load(str(out / "prb_jacobian.casadi"))
    np.testing.assert_allclose(np.asarray(vm(phi)), model.jacobian(phi), rtol=0, atol=1e-12)
    vm_call_us = _median_time(lambda: vm(phi), int(5_000 * scale), repeats) * 1e6
    batch = 10_000
    mapped = vm.map(batch, "serial")
    PHI = np.repeat(phi[:, None], batch, axis=1) + np.linspace(0, 1e-3, batch)[None, :]
    vm_batch_us = _median_time(lambda: mapped(PHI), 1, repeats) * 1e6 / batch
    last = np.asarray(mapped(PHI))[:, -n:]  # the map stacks the 3×n results side by side
    np.testing.assert_allclose(last, model.jacobian(PHI[:, -1]), rtol=0, atol=1e-12)
    return {"n": n, "c_loop_ns": c_loop_ns, "ctypes_us": ctypes_us, "vm_call_us": vm_call_us,
            "vm_batch_us": vm_batch_us, "sx_ops": vm.n_instructions()}


def main(argv=None) -> None:
    args = C.parser(__doc__, __spec__).parse_args(argv)
    res_dir, _ = _bench.output_dirs(args)
    dofs, repeats, scale = ((10,), 3, 0.1) if args.quick else (DOFS, REPEATS, 1.0)
    cc = _compiler()
    cc_version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    with tempfile.TemporaryDirectory(prefix="prbcas-bench-") as tmp:
        rows = [bench(n, Path(tmp), cc, repeats, scale) for n in dofs]
    lines = [
        "# Exported PRB Jacobian: compiled C against the CasADi virtual machine",
        "",
        "Time per evaluation of `prb_jacobian` (φ[n] → J, 3×n) exported by `prbcas export`, measured in one "
        "run by `python -m studies.benchmarks.export_jacobian` (median of "
        f"{repeats} repeats). See the script's docstring for what each column times.",
        "",
        "| n | SX instructions | C, timing loop (ns) | C via ctypes from Python (µs) | CasADi VM, Python call (µs) "
        "| CasADi VM, batched map (µs) | VM batched / C loop |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ratio = r["vm_batch_us"] * 1e3 / r["c_loop_ns"]
        lines.append(f"| {r['n']} | {r['sx_ops']} | {r['c_loop_ns']:.0f} | {r['ctypes_us']:.2f} | "
                     f"{r['vm_call_us']:.1f} | {r['vm_batch_us']:.3f} | {ratio:.1f}× |")
    lines += [
        "",
        f"Machine: {platform.machine()}, {platform.system()} {platform.release()}, {os.cpu_count()} CPUs shared with "
        f"other jobs (1-min load average {load:.2f} at start); compiler: {cc_version}, `-O2`; Python "
        f"{platform.python_version()}, CasADi {ca.__version__}, prbcas {getattr(prbcas, '__version__', '0.1.0')}.",
        "",
        "Reading: the compiled C Jacobian is what a kHz controller should call; from Python, per-call "
        "overhead (ctypes or CasADi's argument conversion) dominates, and batching through `map` recovers most "
        "of the VM's speed. The ctypes, VM and batched-VM results are checked against `PRBModel.jacobian` "
        "to 1e-12 in the script (the C loop runs the same compiled code; `tests/io/test_export.py` checks it "
        "from C). The C cost is dominated by the n sines and n cosines of the chain angles.",
        "",
    ]
    out = C.atomic_write_text(res_dir / "export_jacobian.md", "\n".join(lines))
    print("\n".join(lines))
    print(f"wrote {out}", file=sys.stderr)


if __name__ == "__main__":
    main()
