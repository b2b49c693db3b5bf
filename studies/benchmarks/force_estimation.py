"""Time per wrench estimate: the PRB estimator (Python, CasADi VM, exported C) against the continuum one.

One run, one machine, side by side, on the V-B CTR tube under w = (3, −5 mN, 0.1 N·mm) with noisy
point observations (σ = 0.02 mm):

* **continuum, cold**: :func:`prbcas.estimate_wrench_from_shape` from the unloaded shape, 25 points
  with s known (and 25 curvatures);
* **continuum, warm**: the same with ``guess`` = the previous estimate (a tracking loop);
* **PRB n = 3, 10, 20**, one marker per joint (closed-form chain fit), and n = 3 with 25 markers,
  n = 10 with 30 (Gauss-Newton chain fit): :meth:`PRBEstimator.estimate` (Python, with its
  covariance), the frozen ``PRBEstimator.function`` in CasADi's VM (wrench only), and the exported
  C (``export_estimator``) compiled with ``cc -O2`` and timed in a C loop (clock_gettime).

Medians over repeats. The machine is shared (2 cores, other jobs), so the ratios within the run are
the point, not the absolute numbers.

Run: ``python -m studies.benchmarks.force_estimation [--quick] [--out DIR]`` →
``studies/results/benchmarks/force_estimation.{json,md}``.
"""

from __future__ import annotations

import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import prbcas
from prbcas.estimation import PRBEstimator, estimate_wrench_from_shape, export_estimator
from studies import _common as C
from studies.benchmarks import _bench as B

W = np.array([0.003, -0.005, 0.1])
SIGMA = 0.02

C_LOOP = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "prb_wrench_estimator.h"
int main(int argc, char** argv) {
  long reps = atol(argv[1]);
  int m2 = argc - 2;
  casadi_real* y = malloc(sizeof(casadi_real) * m2);
  for (int i = 0; i < m2; ++i) y[i] = strtod(argv[2 + i], NULL);
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  prb_wrench_estimator_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  const casadi_real** arg = malloc(sizeof(casadi_real*) * (sz_arg > 1 ? sz_arg : 1));
  casadi_real** res = malloc(sizeof(casadi_real*) * (sz_res > 3 ? sz_res : 3));
  casadi_int* iw = malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  casadi_real* w = malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  casadi_real wr[3], phi[256], step, acc = 0;
  arg[0] = y; res[0] = wr; res[1] = phi; res[2] = &step;
  int mem = prb_wrench_estimator_checkout();
  struct timespec t0, t1;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  for (long r = 0; r < reps; ++r) {
    y[0] += 1e-12;  /* a different input each call */
    if (prb_wrench_estimator(arg, res, iw, w, mem)) return 3;
    acc += wr[0];
  }
  clock_gettime(CLOCK_MONOTONIC, &t1);
  prb_wrench_estimator_release(mem);
  double dt = (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec);
  printf("%.17g %.17g %.17g %.9g %.3g\n", wr[0], wr[1], wr[2], dt / reps, acc);
  return 0;
}
"""


def _median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv=None) -> dict:
    args = C.parser(__doc__, __spec__).parse_args(argv)
    quick = args.quick
    res_dir, _ = B.output_dirs(args)
    beam = prbcas.Beam.ctr_inner_tube()
    sol = prbcas.solve_beam(beam, W)
    rng = np.random.default_rng(1)
    repeats = 3 if quick else 15
    rows, data = [], {"machine": B.machine(), "wrench": W, "sigma": SIGMA, "results": []}

    s25 = np.arange(1, 26) * beam.length / 25
    pts = sol.shape(s25)[:, :2] + SIGMA * rng.standard_normal((25, 2))
    kap = beam.curvature(s25) + sol.moment(s25) / beam.EI(s25) + 1e-4 * rng.standard_normal(25)
    estimate_wrench_from_shape(beam, pts, s25, SIGMA)  # build the Functions once (not timed)
    cold = _median_time(lambda: estimate_wrench_from_shape(beam, pts, s25, SIGMA), repeats)
    prev = estimate_wrench_from_shape(beam, pts, s25, SIGMA).wrench
    pts2 = sol.shape(s25)[:, :2] + SIGMA * rng.standard_normal((25, 2))
    warm = _median_time(lambda: estimate_wrench_from_shape(beam, pts2, s25, SIGMA, guess=prev), repeats)
    estimate_wrench_from_shape(beam, curvatures=kap, curvature_s=s25, sigma_curvature=1e-4)
    curv = _median_time(lambda: estimate_wrench_from_shape(beam, curvatures=kap, curvature_s=s25,
                                                           sigma_curvature=1e-4), repeats)
    for label, t in (("continuum, 25 points, cold", cold), ("continuum, 25 points, warm start", warm),
                     ("continuum, 25 curvatures, cold", curv)):
        rows.append([label, t * 1e6, "—", "—"])
        data["results"].append({"method": label, "python_us": t * 1e6})

    loads = prbcas.LoadSet.polar(f=(0, 0.0075, 6), psi=(0, 2 * np.pi, 13), m=(0, 0.2, 6))
    dofs = (3, 10) if quick else (3, 10, 20)
    models = dict(zip(sorted(set(dofs) | {3, 10}), prbcas.fit_prb(beam, loads, dof=sorted(set(dofs) | {3, 10}))))
    cc = shutil.which("cc") or shutil.which("gcc")
    layouts = [(n, n) for n in dofs] + [(3, 25), (10, 30)]  # (DoF, markers): at the joints, then Gauss-Newton
    for n, count in layouts:
        s = np.arange(1, count + 1) * beam.length / count
        y = np.concatenate((sol.shape(s)[:, :2] + SIGMA * rng.standard_normal((count, 2))).T)
        est = PRBEstimator(models[n], s, SIGMA)
        py = _median_time(lambda est=est, y=y: est.estimate(y), repeats * 10)
        f = est.function
        vm = _median_time(lambda f=f, y=y: f(y), repeats * 10)
        c_us, c_w = float("nan"), None
        if cc is not None:
            with tempfile.TemporaryDirectory() as tmp:
                paths = export_estimator(models[n], s, tmp, sigma=SIGMA)
                (Path(tmp) / "main.c").write_text(C_LOOP)
                exe = Path(tmp) / "prog"
                subprocess.run([cc, "-O2", "-std=c99", "-o", str(exe), "main.c", paths["c"], "-lm"], cwd=tmp,
                               check=True, capture_output=True)
                reps = 2000 if quick else 20000
                runs = [subprocess.run([str(exe), str(reps), *[repr(float(v)) for v in y]], check=True,
                                       capture_output=True, text=True).stdout.split() for _ in range(3)]
                c_us = statistics.median(float(r[3]) for r in runs) * 1e6
                c_w = [float(v) for v in runs[0][:3]]
        w_py = est.estimate(y).wrench
        label = f"PRB n={n}, {count} markers" + (" (at the joints: closed-form IK)" if est.at_joints
                                                  else " (chain fit: 8 Gauss-Newton iterations)")
        rows.append([label, py * 1e6, vm * 1e6, c_us])
        data["results"].append({"method": label, "python_us": py * 1e6, "casadi_vm_us": vm * 1e6, "c_us": c_us,
                                "wrench_python": w_py, "wrench_c_first_call": c_w})
    rows.append(["ratio: continuum cold (Python) / PRB n=10 at the joints (C)", cold / (next(r for r in data["results"]
                 if r["method"].startswith("PRB n=10"))["c_us"] * 1e-6), "—", "—"])
    md = ("### Time per wrench estimate (µs), CTR tube, σ = 0.02 mm, same run\n\n"
          + B.table(["estimator", "Python (µs)", "CasADi VM, wrench only (µs)", "exported C (µs)"], rows)
          + f"\nMedians; machine: {data['machine']['processor']}, load average {data['machine']['load_average']}. "
          "'Python' for the PRB includes its delta-method covariance; the VM and C columns run the frozen "
          "estimator (wrench only): the closed-form inverse kinematics of Eq. (10) when the markers sit at the "
          "segment ends, otherwise 8 unrolled Gauss-Newton iterations of the chain fit; then the wrench.\n")
    B.write(res_dir, "force_estimation", data, md)
    return data


if __name__ == "__main__":
    main()
