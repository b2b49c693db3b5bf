"""Issue 30 (speed, round three): the rows of its table measured side by side in one run, with the previous code.

The previous code is the package at ``--baseline`` (a git revision, default the commit the round
started from), extracted with ``git archive``; every measurement runs in a fresh process of either
package (this script with ``--worker``), alternating new and previous for ``--rounds`` rounds so both
see the same machine load; each number is the median over the rounds of a median over ``--repeats``.

Rows (:data:`ROWS`; the ones marked "not measured here" belong to other work and keep their place):

3. **PRB shape estimator**: ``estimate_wrench_from_shape(method="prb")``, 25 noisy points (σ = 0.02 mm)
   on the CTR tube under w = (3, −5 mN, 0.1 N·mm), a 10-DoF model, against the continuum estimator on
   the same points (from the unloaded shape). Per call, after a first call that builds what is cached
   (also reported). Accuracy: with one marker per joint (n = 3, 10) the estimate and its covariance
   must equal the previous code's; with markers between the joints the estimate changed by design
   (the markers are placed on the links, issue 31 red team 4), shown by the unloaded tube's wrench in
   standard deviations (25 markers, 3-DoF, 10 seeds, true wrench zero).
4. **fit_prb at n = 100 from a solution** of the 6820 CTR loads of V-B, against that solution's
   ``solve_beams``. Accuracy: the joint angles of every load (Eq. 10 at the 101 joint arcs) and the
   fitted stiffness against the previous code's.

``--quick``: 84 loads, one round, two repeats. Run: ``python -m studies.benchmarks.speed_round_three
[--quick] [--out DIR] [--baseline REV] [--rounds R] [--repeats R]`` →
``studies/results/benchmarks/speed_round_three.{json,md}``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from studies import _common as C
from studies.benchmarks import _bench

BASELINE = "3395f7c"  # the commit this round's estimator and fit work started from
W = np.array([0.003, -0.005, 0.1])
SIGMA = 0.02
QUICK_LOADS = dict(f=(0.0, 0.0075, 3), psi=(0.0, 2 * np.pi, 7), m=(0.0, 0.2, 4))

#: The rows of issue 30's table: (number, what, target, measured here).
ROWS = [
    (1, "planar continuum, 682 CTR loads, vs scipy solve_bvp", "≥ 250×", False),
    (2, "spatial rod sweep per load vs the planar sweep", "≤ 3×", False),
    (3, "estimate_wrench_from_shape(method='prb'), 25 points, n = 10, vs the continuum estimator", "≥ 10× faster",
     True),
    (4, "fit_prb at n = 100 from a solution, vs that solution's continuum solve", "≤ 0.2×", True),
    (5, "10-DoF spatial chain export: C file and compile", "compile ≤ 10 s", False),
]


# -- the worker (a fresh process of either package) ------------------------------------------------------
def _median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _estimator_row(prbcas, repeats: int, arrays: dict) -> dict:
    from prbcas.estimation import estimate_wrench_from_shape

    beam = prbcas.Beam.ctr_inner_tube()
    sol = prbcas.solve_beam(beam, W)
    loads = prbcas.LoadSet.polar(f=(0, 0.0075, 6), psi=(0, 2 * np.pi, 13), m=(0, 0.2, 6))
    models = dict(zip((3, 10), prbcas.fit_prb(beam, loads, dof=[3, 10])))
    rng = np.random.default_rng(1)
    s25 = np.arange(1, 26) * beam.length / 25
    pts = sol.shape(s25)[:, :2] + SIGMA * rng.standard_normal((25, 2))

    def prb():
        return estimate_wrench_from_shape(beam, pts, s25, SIGMA, method="prb", model=models[10])

    t0 = time.perf_counter()
    prb()
    first = time.perf_counter() - t0
    t_prb = _median_time(prb, 10 * repeats)
    estimate_wrench_from_shape(beam, pts, s25, SIGMA)  # builds the continuum estimator's Functions
    t_cont = _median_time(lambda: estimate_wrench_from_shape(beam, pts, s25, SIGMA), repeats)
    for n in (3, 10):  # one marker per joint: the results must not change
        s = np.arange(1, n + 1) * beam.length / n
        p = sol.shape(s)[:, :2] + SIGMA * rng.standard_normal((n, 2))
        est = estimate_wrench_from_shape(beam, p, s, SIGMA, method="prb", model=models[n])
        arrays[f"joints{n}_w"], arrays[f"joints{n}_cov"] = est.wrench, est.covariance
    est = prb()
    arrays["prb25_w"] = est.wrench
    p0 = prbcas.solve_beam(beam, np.zeros(3)).shape(s25)[:, :2]
    z = []
    for seed in range(10):
        noisy = p0 + SIGMA * np.random.default_rng(seed).standard_normal(p0.shape)
        e = estimate_wrench_from_shape(beam, noisy, s25, SIGMA, method="prb", model=models[3])
        z.append(np.abs(e.wrench / e.std).max())
    return {"prb_first_s": first, "prb_s": t_prb, "continuum_s": t_cont, "unloaded_max_abs_z": float(max(z))}


def _fit_row(prbcas, repeats: int, quick: bool, arrays: dict) -> dict:
    from prbcas.planar.fit.joints import inverse_kinematics

    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(**(QUICK_LOADS if quick else _bench.CTR_LOADS))
    prbcas.solve_beams(beam, loads, compiled=False)
    t_solve = _median_time(lambda: prbcas.solve_beams(beam, loads, compiled=False), repeats)
    sol = prbcas.solve_beams(beam, loads, compiled=False)
    prbcas.fit_prb(beam, dof=100, solution=sol)
    t_fit = _median_time(lambda: prbcas.fit_prb(beam, dof=100, solution=sol), repeats)
    model = prbcas.fit_prb(beam, dof=100, solution=sol)
    s = np.linspace(0.0, beam.length, 101)
    arrays["fit_phi"] = inverse_kinematics(sol.shape(s))
    arrays["fit_k"], arrays["fit_phi0"] = model.stiffness, model.phi0
    return {"solve_s": t_solve, "fit_s": t_fit, "n_loads": len(loads)}


def worker(out: Path, repeats: int, quick: bool) -> dict:
    import prbcas

    arrays: dict = {}
    result = {"prbcas": prbcas.__file__, "estimator": _estimator_row(prbcas, repeats, arrays),
              "fit": _fit_row(prbcas, repeats, quick, arrays)}
    np.savez(out, **arrays)
    return result


# -- the driver --------------------------------------------------------------------------------------------
def _run(pkg: Path, out: Path, repeats: int, quick: bool) -> dict:
    from studies.benchmarks.round_two import _env

    cmd = [sys.executable, "-m", "studies.benchmarks.speed_round_three", "--worker", str(out), "--repeats",
           str(repeats)] + (["--quick"] if quick else [])
    proc = subprocess.run(cmd, capture_output=True, text=True, env=_env(pkg), cwd=pkg, timeout=3600)
    if proc.returncode != 0:
        raise RuntimeError(f"worker against {pkg} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _medians(runs: list[dict]) -> dict:
    out = {}
    for part in ("estimator", "fit"):
        out[part] = {k: statistics.median(r[part][k] for r in runs) for k in runs[0][part]}
    return out


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def _accuracy(new: Path, old: Path) -> dict:
    a, b = np.load(new), np.load(old)
    out = {f"joints{n}_{q}_rel": _rel(a[f"joints{n}_{q}"], b[f"joints{n}_{q}"]) for n in (3, 10) for q in ("w", "cov")}
    out["fit_phi_abs_rad"] = float(np.max(np.abs(a["fit_phi"] - b["fit_phi"])))
    out["fit_phi0_abs_rad"] = float(np.max(np.abs(a["fit_phi0"] - b["fit_phi0"])))
    out["fit_k_rel"] = _rel(a["fit_k"], b["fit_k"])
    out["prb25_w_new"], out["prb25_w_previous"] = a["prb25_w"].tolist(), b["prb25_w"].tolist()
    return out


def main(argv=None):
    ap = C.parser(__doc__, __spec__)
    ap.add_argument("--baseline", default=BASELINE, help=f"git revision of the previous code (default {BASELINE}); "
                    "'none': measure the new code only")
    ap.add_argument("--rounds", type=int, help="alternating rounds (default 3; --quick 1)")
    ap.add_argument("--repeats", type=int, help="repeats per measurement in each round (default 5; --quick 2)")
    ap.add_argument("--worker", metavar="FILE", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    _bench.defaults(args, rounds=(3, 1), repeats=(5, 2))
    if args.worker:
        print(json.dumps(worker(Path(args.worker), args.repeats, args.quick)))
        return None
    res_dir, _ = _bench.output_dirs(args)
    tmp = Path(tempfile.mkdtemp(prefix="prbcas_round_three_"))
    base_pkg = None
    if args.baseline.lower() != "none":
        from studies.benchmarks.round_two import _extract

        base_pkg = _extract(args.baseline)
    print(f"machine {_bench.machine()}", flush=True)
    new_runs, old_runs = [], []
    for r in range(args.rounds):
        new_runs.append(_run(_bench.REPO, tmp / f"new{r}.npz", args.repeats, args.quick))
        if base_pkg is not None:
            old_runs.append(_run(base_pkg, tmp / f"old{r}.npz", args.repeats, args.quick))
    data = {"machine": _bench.machine(), "baseline": args.baseline if base_pkg else None, "rounds": args.rounds,
            "repeats": args.repeats, "new": _medians(new_runs), "new_runs": new_runs}
    if base_pkg is not None:
        data["previous"], data["previous_runs"] = _medians(old_runs), old_runs
        data["accuracy"] = _accuracy(tmp / "new0.npz", tmp / "old0.npz")
    _bench.write(res_dir, "speed_round_three", data, _markdown(data))
    return data


def _cells(d: dict) -> dict:
    e, f = d["estimator"], d["fit"]
    return {3: (f"{e['prb_s'] * 1e3:.2f} ms (first call {e['prb_first_s'] * 1e3:.1f} ms) vs "
                f"{e['continuum_s'] * 1e3:.1f} ms: {e['continuum_s'] / e['prb_s']:.1f}× faster",
                e["continuum_s"] / e["prb_s"] >= 10),
            4: (f"{f['fit_s']:.3f} s vs {f['solve_s']:.3f} s ({f['n_loads']} loads): "
                f"{f['fit_s'] / f['solve_s']:.3f}×", f["fit_s"] / f["solve_s"] <= 0.2)}


def _markdown(d: dict) -> str:
    new = _cells(d["new"])
    old = _cells(d["previous"]) if "previous" in d else {}
    rows = []
    for num, what, target, here in ROWS:
        if not here:
            rows.append((num, what, "not measured here", "not measured here", target, "—"))
            continue
        rows.append((num, what, old[num][0] if old else "—", new[num][0], target, "yes" if new[num][1] else "no"))
    m = d["machine"]
    md = ("### Issue 30, rows 3 and 4: new against previous, same run\n\n"
          + _bench.table(["row", "what", f"previous ({d['baseline']})", "new", "target", "met"], rows)
          + f"\nMedians over {d['rounds']} alternating rounds of medians over {d['repeats']} repeats (the PRB "
          f"estimator: {10 * d['repeats']}); machine: {m['processor']}, {m['cpu_count']} CPUs, load average "
          f"{m['load_average']}, Python {m['python']}, CasADi {m['casadi']}, NumPy {m['numpy']}.\n")
    if "accuracy" in d:
        a = d["accuracy"]
        z_new, z_old = d["new"]["estimator"]["unloaded_max_abs_z"], d["previous"]["estimator"]["unloaded_max_abs_z"]
        md += (f"\nAccuracy against the previous code: markers at the joints (n = 3, 10): wrench "
               f"{a['joints3_w_rel']:.1e}, {a['joints10_w_rel']:.1e} and covariance {a['joints3_cov_rel']:.1e}, "
               f"{a['joints10_cov_rel']:.1e} relative; fit_prb n = 100: joint angles of every load within "
               f"{a['fit_phi_abs_rad']:.1e} rad (φ0 {a['fit_phi0_abs_rad']:.1e} rad), stiffness "
               f"{a['fit_k_rel']:.1e} relative. Markers between the joints are placed on the links now (issue 31, "
               f"red team 4): the unloaded tube (25 markers, 3-DoF, 10 seeds) gives a wrench at most "
               f"{z_new:.2f} standard deviations from zero (previous {z_old:.1f}).\n")
    return md


if __name__ == "__main__":
    main()
