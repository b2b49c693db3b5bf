"""Spatial continuum throughput on the CTR inner tube: prbcas solve_rods against SciPy shooting.

Measured side by side in one run on the same loads (a spherical set, |F| <= 7.5 mN along 14
directions x moments 0 / 0.2 N·mm about ±x, ±y, ±z: (1 + 2·14)·(1 + 6) = 203 loads by default), in
the same continuation order (:func:`prbcas.spatial.solve.continuation_order`):

* **prbcas Newton sweep** (``solve_rods``, default mesh 16 × 5) in four variants (:data:`VARIANTS`):
  CasADi's ``rootfinder('newton')`` with each load from the previous solution (the sweep before
  this change), with the secant predictor, the block Newton of :mod:`prbcas.spatial.newton`, and
  block Newton + predictor (the default after it); all in this run on the same loads, their answers
  checked against the original to 1e-10·S, on the spherical set and on a set of radial rays; the
  one-off build of the CasADi Functions and of the unloaded solve is timed apart;
* **prbcas IPOPT per load** (``solve_rod(..., solver="ipopt")`` from the unloaded shape) on every
  ``--ipopt-stride``-th load;
* **SciPy shooting** (``solve_ivp`` DOP853, rtol 1e-10, atol 1e-12, + ``scipy.optimize.root``
  'hybr' on m(0), warm-started from the previous load's m(0)), :mod:`studies.benchmarks._shooting`.

Cross-check: the largest tip-position difference between prbcas and shooting over all loads, and
between the Newton and IPOPT tips. ``--quick``: 6 directions (91 loads), one repeat, IPOPT on every
20th load and shooting on every 5th.

Run: ``python -m studies.benchmarks.spatial_throughput [--quick] [--out DIR] [--directions 14]
[--shooting-stride 1]`` → ``studies/results/benchmarks/spatial_throughput.{json,md}``.
"""

from __future__ import annotations

import time

import numpy as np

from prbcas.spatial import Rod, RodNewtonOptions, RodOptions, SpatialLoadSet, solve_rod, solve_rods
from prbcas.spatial.collocation import discretise_rod
from prbcas.spatial.solve import continuation_order, secant_factor
from prbcas.spatial.solvers import solvers_for
from studies import _common as C
from studies.benchmarks import _bench
from studies.benchmarks._shooting import shoot


def run_shooting(rod, W):
    """Shooting over loads W in order, warm-started: tips (N, 3), seconds (N,), root residuals (N,)."""
    stiff = lambda s: rod.stiffness(s)[0]  # noqa: E731
    curv = lambda s: rod.curvature(s)[0]  # noqa: E731
    guess, tips, secs, res = None, [], [], []
    for w in W:
        t0 = time.perf_counter()
        p, _, sol = shoot(rod.length, stiff, curv, w, rtol=1e-10, atol=1e-12, guess=guess)
        secs.append(time.perf_counter() - t0)
        tips.append(p)
        res.append(float(np.abs(sol.fun).max()))
        guess = sol.x
    return np.array(tips), np.array(secs), np.array(res)


#: The Newton sweep as it was (CasADi's rootfinder, each load from the previous solution) and what
#: was added: the secant predictor, the block Newton of prbcas.spatial.newton, and both (the default).
VARIANTS = {
    "before: CasADi rootfinder, previous solution": RodOptions(newton=RodNewtonOptions(engine="casadi", predict=False)),
    "CasADi rootfinder + secant predictor": RodOptions(newton=RodNewtonOptions(engine="casadi", predict=True)),
    "block Newton, previous solution": RodOptions(newton=RodNewtonOptions(engine="block", predict=False)),
    "after: block Newton + secant predictor (default)": RodOptions(),
}


def sweep_variants(rod, loads, repeats: int):
    """Every variant of :data:`VARIANTS` on ``loads``, interleaved ``repeats`` times in this run:
    solutions, best seconds and Jacobian factorisations per load, keyed by variant."""
    col = discretise_rod(rod)
    for o in VARIANTS.values():
        solve_rod(rod, np.zeros(6), solver="newton", options=o)  # builds the Functions, solves w = 0
    best, sols, fact = {k: np.inf for k in VARIANTS}, {}, {}
    for _ in range(repeats):
        for k, o in VARIANTS.items():
            sv = solvers_for(col, o)
            f0 = sv.factorisations
            t0 = time.perf_counter()
            sols[k] = solve_rods(rod, loads, options=o)
            best[k] = min(best[k], time.perf_counter() - t0)
            fact[k] = (sv.factorisations - f0) / len(loads)
    return sols, best, fact


def start_residuals(rod, loads, sol):
    """Median ‖G(z; w)‖∞ at the start of each load of the sweep, from the previous solution and from
    its secant prediction (loads where the prediction applies, γ > 0), on the converged ``sol``."""
    sv = solvers_for(discretise_rod(rod))
    W, Z, order = loads.wrenches, sol.Z, continuation_order(loads.wrenches)
    plain, predicted = [], []
    for a, b, c in zip(order[2:], order[1:-1], order[:-2]):
        gamma = secant_factor(W[a], W[b], W[c], rod.length)
        if gamma > 0 and np.isfinite(Z[[a, b, c]]).all():
            plain.append(sv.residual(Z[b], W[a]))
            predicted.append(sv.residual(Z[b] + gamma * (Z[b] - Z[c]), W[a]))
    return float(np.median(plain)), float(np.median(predicted)), len(plain)


def newton_sweeps(rod, sets: dict, repeats: int) -> tuple[dict, list, dict]:
    """Every Newton-sweep variant on every load set: the default's solutions per set, table rows, data."""
    S = rod.length
    pairs, pred_rows, pred_data = {}, [], {}
    first, last = list(VARIANTS)[0], list(VARIANTS)[-1]
    for name, L in sets.items():
        sols, best, fact = sweep_variants(rod, L, repeats)
        pairs[name] = sols
        r_plain, r_pred, n_pred = start_residuals(rod, L, sols[last])
        n = len(L)
        pred_data[name] = {"n_loads": n, "start_residual_median_previous": r_plain,
                           "start_residual_median_predicted": r_pred, "loads_predicted": n_pred, "variants": {}}
        for k, b in sols.items():
            both = sols[first].success & b.success
            gap = float(np.abs(sols[first].tip_positions[both] - b.tip_positions[both]).max() / S)
            if not gap <= 1e-10:
                raise RuntimeError(f"{name}, {k}: tips differ from the original sweep by {gap:.3g}·S (> 1e-10·S)")
            pred_rows.append([name, n, k, f"{b.iterations.mean():.3f}", f"{fact[k]:.3f}", 1e3 * best[k] / n,
                              f"{(best[first] / best[k]):.2f}", int(b.n_failed), f"{gap:.2g}" if k != first else "—"])
            pred_data[name]["variants"][k] = {"iterations_mean": float(b.iterations.mean()),
                                              "factorisations_per_load": fact[k], "ms_per_load": 1e3 * best[k] / n,
                                              "failed": int(b.n_failed), "tip_gap_over_S": gap}
    return {name: sols[last] for name, sols in pairs.items()}, pred_rows, pred_data


def _markdown(rows, pred_rows, d: dict, args) -> str:
    N, n_sh, n_ip = d["n_loads"], d["shooting_loads"], d["ipopt_loads"]
    t_newton = d["newton_s"]
    return ("### Spatial throughput: CTR inner tube, per load\n\n"
            + _bench.table(["solver", "loads", "ms per load", "failed", "max tip diff vs Newton / S"], rows)
            + f"\nShooting / Newton per-load time ratio: {(d['shooting_s'] / n_sh) / (t_newton / N):.3g}; IPOPT / "
              f"Newton: {(d['ipopt_s'] / n_ip) / (t_newton / N):.3g}. One-off build of the CasADi Functions and the "
              f"unloaded solve: {d['build_s']:.2f} s (not in the per-load times). Shooting 'failed' counts loads "
              f"whose root residual |m(S) − M| exceeds 1e-9 N·mm.\n\n"
            + "### Newton sweep: before and after\n\n"
            + _bench.table(["load set", "loads", "Newton sweep", "iterations / load", "Jacobian factorisations / load",
                            "ms per load", "speed-up vs before", "failed", "max tip diff vs before / S"], pred_rows)
            + f"\nAll variants in the same run on the same loads, interleaved {args.repeats} times (best time kept), "
              "answers checked against the original sweep (to 1e-10·S, else the benchmark stops). Iterations are "
              "as each solution reports them (CasADi's rootfinder counts its Jacobian evaluations including the "
              "final converged check; the block Newton counts its steps, chord steps with a kept factorisation "
              "included), fallbacks included. 'spherical' is the load set above (force magnitudes 0, 3.75, "
              f"7.5 mN along {args.directions} directions × moments 0 / 0.2 N·mm about ±x, ±y, ±z); 'radial rays' "
              f"is 15 force magnitudes up to 7.5 mN along each of the {args.directions} directions, no moment, so "
              "that consecutive loads mostly lie on straight lines, where the secant is exact to first order.\n\n"
              "Secant predictor: median start residual ‖G‖∞ over the loads where it applies (γ > 0), from the "
            + "; ".join(f"{k}: previous solution {v['start_residual_median_previous']:.2g}, predicted "
                        f"{v['start_residual_median_predicted']:.2g} ({v['loads_predicted']} loads)"
                        for k, v in d["predictor"].items())
            + f". Newton stops at ‖G‖∞ <= {RodOptions().newton.abstol:g}; with a fresh Jacobian at every step "
              "(CasADi's rootfinder) it needs two steps and a final check from a start residual of 1e-4 as from "
              "1e-6 (quadratic convergence), so the prediction saves it an iteration only where it brings the "
              "start residual near 1e-7, i.e. on much finer load steps. The block Newton's chord steps converge "
              "linearly, so there a better start saves steps. The time goes into factorising the Jacobian: the "
              "block Newton factorises it by elimination along the rod (K dense 7(d+1) blocks) and keeps the "
              "factorisation from load to load.\n")


def main(argv=None):
    ap = C.parser(__doc__, __spec__)
    ap.add_argument("--directions", type=int, help="force directions of the load set (default 14; --quick 6)")
    ap.add_argument("--ipopt-stride", type=int, help="IPOPT on every k-th load (default 10; --quick 20)")
    ap.add_argument("--shooting-stride", type=int, help="SciPy shooting on every k-th load (default 1; --quick 5)")
    ap.add_argument("--repeats", type=int, help="interleaved repeats of the Newton sweeps, best kept (default 2; "
                    "--quick 1)")
    args = ap.parse_args(argv)
    _bench.defaults(args, directions=(14, 6), ipopt_stride=(10, 20), shooting_stride=(1, 5), repeats=(2, 1))
    res_dir, _ = _bench.output_dirs(args)
    rod = Rod.ctr_inner_tube()
    S = rod.length
    sets = {
        "spherical": SpatialLoadSet.spherical(f=(0, 7.5e-3, 3), directions=args.directions, m=(0, 0.2, 2)),
        "radial rays": SpatialLoadSet.spherical(f=(0, 7.5e-3, 16), directions=args.directions, m=0.0),
    }
    loads = sets["spherical"]
    W = loads.wrenches
    order = continuation_order(W)

    t0 = time.perf_counter()
    solve_rod(rod, np.zeros(6))  # builds the collocation, IPOPT and Newton Functions, solves w = 0
    build = time.perf_counter() - t0
    defaults, pred_rows, pred_data = newton_sweeps(rod, sets, args.repeats)
    batch = defaults["spherical"]
    t_newton = len(loads) * pred_data["spherical"]["variants"][list(VARIANTS)[-1]]["ms_per_load"] / 1e3

    sub = order[:: args.ipopt_stride]
    t0 = time.perf_counter()
    ipopt = [solve_rod(rod, W[q], solver="ipopt") for q in sub]
    t_ipopt = time.perf_counter() - t0

    shot = order[:: args.shooting_stride]
    tips_sh, secs_sh, res_sh = run_shooting(rod, W[shot])
    t_shoot = float(secs_sh.sum())
    tips_pr = batch.tip_positions[shot]
    diff_sh = float(np.abs(tips_pr - tips_sh).max() / S)
    diff_ip = float(max(np.abs(s.tip_position - batch.tip_positions[q]).max() for s, q in zip(ipopt, sub)) / S)
    N = len(loads)
    rows = [
        ["prbcas solve_rods (block Newton sweep, secant predictor)", N, 1e3 * t_newton / N, int(batch.n_failed), "—"],
        ["prbcas solve_rod (IPOPT, from unloaded)", len(sub), 1e3 * t_ipopt / len(sub),
         int(sum(not s.success for s in ipopt)), f"{diff_ip:.2g}"],
        ["SciPy shooting (DOP853 rtol 1e-10 + root)", len(shot), 1e3 * t_shoot / len(shot),
         int((res_sh > 1e-9).sum()), f"{diff_sh:.2g}"],
    ]
    data = {"machine": _bench.machine(), "n_loads": N, "build_s": build, "newton_s": t_newton,
            "ipopt_s": t_ipopt, "ipopt_loads": len(sub), "shooting_s": t_shoot, "shooting_loads": len(shot),
            "max_tip_diff_shooting_over_S": diff_sh, "max_tip_diff_ipopt_over_S": diff_ip,
            "newton_failed": int(batch.n_failed), "shooting_max_root_residual": float(res_sh.max()),
            "predictor": pred_data}
    _bench.write(res_dir, "spatial_throughput", data, _markdown(rows, pred_rows, data, args))
    return data


if __name__ == "__main__":
    main()
