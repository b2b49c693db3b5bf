"""Issue 30's speed table, all five rows measured side by side in one run, with where the time goes.

Rows (:data:`ROWS`), each with its target, the measured value, met yes/no, the accuracy checks of
its answers and, for a row not met, the profile that says where the time goes:

1. **planar continuum** on 682 CTR loads of V-B (every 10th of Table IV/V's 6820; ``--quick``: every
   100th, 69) against scipy ``solve_bvp`` (tol 1e-8, warm-started along the continuation order):
   :func:`studies.benchmarks.engine_profile._timings` (CPU time, medians of alternating repeats of the
   virtual machine, the compiled MX graph and the compiled C loop; the ratio is the C loop's). Its
   profile: the engine's arithmetic floor (compiled parts), control flow and Python per load.
2. **spatial rod sweep per load against the planar sweep** on the same in-plane loads, through the
   public API: ``prbcas.solve_beams(Beam.ctr_inner_tube(), W)`` against
   ``prbcas.spatial.solve_rods(Rod.ctr_inner_tube(), W3)`` with W3 = ``SpatialLoadSet.from_planar(W)``,
   both compiled (the headline) and both interpreted (:func:`row_spatial`; CPU time, medians of
   alternating repeats). Profile: cProfile of the compiled ``solve_rods``, by own time.
3. **estimate_wrench_from_shape(method="prb")**, 25 points, n = 10, against the continuum estimator:
   :func:`studies.benchmarks.speed_round_three._estimator_row` (medians of repeats).
4. **fit_prb at n = 100 from a solution** (the 6820 loads; ``--quick``: 84) against that solution's
   ``solve_beams`` (the virtual machine, as in ``speed_round_three.py``; CPU time, medians of
   alternating repeats). Profile: cProfile of ``fit_prb`` split into the shapes at the 101 joint arcs,
   Eq. (10)'s inverse kinematics, the joint torques and the rest. Accuracy: joint angles and
   stiffness against the previous formulas (:func:`previous_fit`), to 1e-12 rad and 1e-10 relative.
5. **10-DoF spatial chain export**: the C file's size at n = 3, 10 (30 in a full run), its growth
   exponent between the two largest n (O(n): ≤ 1.2) and ``gcc -O2`` of the 10-DoF file (≤ 10 s):
   :func:`studies.benchmarks.spatial_export_size.measure`.

Answers against today's (the code this table was first committed with): the tips of rows 1 and 2,
the wrenches of row 3 and the stiffness of row 4 are compared with ``speed_table_reference.json``
(beside this script's results; written by ``--write-reference`` in a full run) to 1e-10·S (tips) and
1e-10 relative; a quick run compares its loads (a subset of the full run's) where they are stored.

The machine is shared: its description, CPU count and load average are recorded before and after.
No timing is asserted. Run: ``python -m studies.benchmarks.speed_table [--quick] [--out DIR]
[--repeats R] [--write-reference]`` → ``studies/results/benchmarks/speed_table.{json,md}``.
"""

from __future__ import annotations

import cProfile
import json
import pstats
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

import prbcas
from studies import _common as C
from studies.benchmarks import _bench

NAME = "speed_table"
REFERENCE = Path(__file__).resolve().parents[1] / "results" / "benchmarks" / "speed_table_reference.json"
#: (row, what, target text).
ROWS = [
    (1, "planar continuum, 682 CTR loads, vs scipy solve_bvp (tol 1e-8, warm-started sweep)", "≥ 250×"),
    (2, "spatial rod sweep per load vs the planar sweep, same in-plane loads", "≤ 3×"),
    (3, "estimate_wrench_from_shape(method='prb'), 25 points, n = 10, vs the continuum estimator", "≥ 10× faster"),
    (4, "fit_prb at n = 100 from a solution vs that solution's continuum solve", "≤ 0.2×"),
    (5, "10-DoF spatial chain export: C file size and gcc -O2 compile time", "O(n) and ≤ 10 s"),
]
TIP_TOL = 1e-10  # answers against today's: tips within 1e-10·S, other numbers 1e-10 relative


# -- measuring helpers -------------------------------------------------------------------------------------
def alternating(fns: dict, repeats: int) -> dict:
    """Median CPU seconds of each callable, called in turn ``repeats`` times (after one untimed call each),
    and under ``<key>_min`` the least (the least disturbed by the other jobs of a shared machine)."""
    for f in fns.values():
        f()
    times = {k: [] for k in fns}
    for _ in range(repeats):
        for k, f in fns.items():
            t0 = time.process_time()
            f()
            times[k].append(time.process_time() - t0)
    return {**{k: float(np.median(v)) for k, v in times.items()}, **{f"{k}_min": min(v) for k, v in times.items()}}


def profile(fn, groups: dict | None = None, top: int = 5) -> dict:
    """cProfile of one call of ``fn``: the share of the total in each group (label: function names, each
    ``name`` or ``file.py:name``; the cumulative time of the group's outermost calls) and the ``top``
    functions by own time (share of the total)."""
    prof = cProfile.Profile()
    prof.enable()
    fn()
    prof.disable()
    stats = pstats.Stats(prof).stats
    total = sum(v[2] for v in stats.values()) or 1.0
    out = {"total_s": total, "groups": {}, "top_own_time": []}
    for label, names in (groups or {}).items():
        def member(k, names=names):
            return f"{Path(k[0]).name}:{k[2]}" in names or k[2] in names
        # cumulative time of the group's outermost calls (a member called by a member is inside it)
        out["groups"][label] = sum(ct[3] for k, v in stats.items() if member(k)
                                   for c, ct in v[4].items() if not member(c)) / total
    if groups:
        out["groups"]["rest"] = max(0.0, 1.0 - sum(out["groups"].values()))
    own = sorted(stats.items(), key=lambda kv: -kv[1][2])[:top]
    out["top_own_time"] = [(f"{Path(k[0]).name}:{k[1]}({k[2]})", v[2] / total) for k, v in own]
    return out


def _profile_text(p: dict) -> str:
    parts = [f"{k} {100 * v:.0f}%" for k, v in p["groups"].items()] or \
            [f"{k} {100 * v:.0f}%" for k, v in p["top_own_time"]]
    return f"cProfile ({p['total_s']:.3f} s): " + ", ".join(parts)


def _check(value: float, limit: float) -> dict:
    return {"value": float(value), "limit": float(limit), "ok": bool(value <= limit)}


def _tips_against(reference: dict | None, key: str, tips: np.ndarray, stride: int, S: float) -> dict | None:
    """Largest tip difference / S against the stored answers (rows ``::stride`` of them), or None."""
    if reference is None or key not in reference:
        return None
    ref = np.asarray(reference[key], dtype=float)[::stride]
    if ref.shape != tips.shape:
        return None
    return _check(np.abs(tips - ref).max() / S, TIP_TOL)


# -- the rows ----------------------------------------------------------------------------------------------
def row_planar(loads, repeats: int, reference, stride: int) -> dict:
    """Row 1: engine_profile's seconds (the C loop against solve_bvp), accuracy against Mesh(64, 8)."""
    from prbcas.planar.collocation import Mesh
    from studies.benchmarks.engine_profile import _timings

    beam = prbcas.Beam.ctr_inner_tube()
    t, _ = _timings(beam, loads, repeats)
    loop = t["solve_beams_us"]["compiled C loop"]
    ratio = t["solve_bvp_us"] / loop
    sol = prbcas.solve_beams(beam, loads, compiled=True)
    vm = prbcas.solve_beams(beam, loads, compiled=False)
    ref = prbcas.solve_beams(beam, loads, mesh=Mesh(64, 8), compiled=False)
    S = beam.length
    checks = {"tips vs Mesh(64, 8) / S": _check(np.abs(sol.tips[:, :2] - ref.tips[:, :2]).max() / S, 1e-8),
              "compiled vs virtual machine tips / S": _check(np.abs(sol.tips - vm.tips).max() / S, TIP_TOL),
              "all loads solved": _check(float(sol.n_failed), 0.0)}
    today = _tips_against(reference, "row1_tips", sol.tips, stride, S)
    if today is not None:
        checks["tips vs today's / S"] = today
    floor = t["arithmetic_floor_us"]
    engine = t["engine_us"]["compiled C loop"]
    where = (f"per load, compiled C loop: {loop:.1f} µs = arithmetic floor {floor:.1f} µs ("
             + ", ".join(f"{k} {p['us_per_call'] * p['calls_per_load']:.1f}" for k, p in t["parts"].items())
             + f") + engine control flow {engine - floor:.1f} µs + Python {loop - engine:.1f} µs; "
             f"solve_bvp {t['solve_bvp_us']:.0f} µs, so ≥ 250× needs ≤ {t['solve_bvp_us'] / 250:.1f} µs per load"
             + (": less than the compiled parts' arithmetic alone (the mesh's operations per load, "
                "engine_profile.py)" if floor > t["solve_bvp_us"] / 250 else ""))
    return {"value": ratio, "met": ratio >= 250, "cell": f"{ratio:.0f}× ({t['solve_bvp_us']:.0f} µs vs {loop:.2f} µs "
            "per load)", "profile": where, "seconds": t, "checks": checks, "answers": {"row1_tips": sol.tips}}


def row_spatial(loads, repeats: int, reference, stride: int, compiled: bool = True) -> dict:
    """Row 2: solve_rods against solve_beams on the same in-plane loads (public API), per load, like for like:
    both compiled (the planar C loop, ``compiled=True``, against the rod's C block Newton,
    ``RodNewtonOptions(compiled=True)``; the headline) and both interpreted (CasADi's VM against the rod's
    NumPy block Newton, ``compiled=False``). A first compile of either happens before the timing. Without
    ``compiled`` (``--quick``: no 30-s compile of the rod's engine) only the interpreted pair is measured."""
    from prbcas.spatial import Rod, RodNewtonOptions, RodOptions, SpatialLoadSet, solve_rods

    beam, rod = prbcas.Beam.ctr_inner_tube(), Rod.ctr_inner_tube()
    W3 = SpatialLoadSet.from_planar(loads)
    rod_c, rod_py = (RodOptions(newton=RodNewtonOptions(compiled=c)) for c in (compiled, False))
    p, r = prbcas.solve_beams(beam, loads, compiled=compiled), solve_rods(rod, W3, options=rod_c)  # builds, compiles
    runs = {"planar VM": lambda: prbcas.solve_beams(beam, loads, compiled=False),
            "spatial NumPy": lambda: solve_rods(rod, W3, options=rod_py)}
    if compiled:
        runs.update({"planar": lambda: prbcas.solve_beams(beam, loads, compiled=True),
                     "spatial": lambda: solve_rods(rod, W3, options=rod_c)})
    t = alternating(runs, repeats)
    head = ("spatial", "planar") if compiled else ("spatial NumPy", "planar VM")
    ratio, ratio_vm = t[head[0]] / t[head[1]], t["spatial NumPy"] / t["planar VM"]
    tips = np.asarray(r.tip_positions)
    S = beam.length
    checks = {"spatial vs planar tip / S": _check(np.abs(tips[:, :2] - p.tips[:, :2]).max() / S, 1e-8),
              "out-of-plane tip / S": _check(np.abs(tips[:, 2]).max() / S, 1e-10),
              "all loads solved": _check(float(r.n_failed), 0.0)}
    if compiled:  # the rod's two engines on the same loads
        tips_py = np.asarray(solve_rods(rod, W3, options=rod_py).tip_positions)
        checks["rod C vs NumPy engine tip / S"] = _check(np.abs(tips - tips_py).max() / S, 1e-10)
    today = _tips_against(reference, "row2_tips", tips, stride, S)
    if today is not None:
        checks["tips vs today's / S"] = today
    n = len(loads)
    us = {k: v / n * 1e6 for k, v in t.items()}
    out = {"value": ratio, "met": ratio <= 3, "seconds": t,
           "cell": ((f"{ratio:.1f}× compiled ({us['spatial']:.0f} µs vs {us['planar']:.0f} µs per load); "
                     if compiled else "")
                    + f"{ratio_vm:.1f}× interpreted ({us['spatial NumPy']:.0f} vs {us['planar VM']:.0f} µs)"),
           "checks": checks, "answers": {"row2_tips": tips}}
    if not out["met"]:
        prof = profile(lambda: solve_rods(rod, W3, options=rod_c), top=8)
        out["profile_detail"] = prof
        c_share = sum(v for k, v in prof["top_own_time"] if k.startswith("newton_c.py:") and k.endswith("(solve)"))
        floor = (f"the C engine's Newton iterations alone (newton_c solve, own time) "
                 f"{c_share * us[head[0]]:.0f} µs per load; " if compiled and c_share else "")
        out["profile"] = (f"≤ 3× needs ≤ {3 * us[head[1]]:.0f} µs per load; {floor}solve_rods by own time: "
                          + ", ".join(f"{k} {100 * v:.0f}%" for k, v in prof["top_own_time"][:5])
                          + (" (the compiled iterations alone exceed the target: the rod's 7 states per node "
                             "make 16 dense 42 × 42 blocks per factorisation, against the planar engine's 80 "
                             "unknowns in all)" if compiled and c_share * us[head[0]] > 3 * us[head[1]] else
                             " (the rod's fallback ladder, acceptance and checks run in Python per load, the "
                             "planar sweep's in one C call per chunk)"))
    return out


def row_estimator(repeats: int, reference) -> dict:
    """Row 3: speed_round_three's estimator row, in this process."""
    from studies.benchmarks.speed_round_three import _estimator_row

    arrays: dict = {}
    e = _estimator_row(prbcas, repeats, arrays)
    ratio = e["continuum_s"] / e["prb_s"]
    checks = {"unloaded tube's wrench, max |z| (25 markers, 10 seeds)": _check(e["unloaded_max_abs_z"], 4.0)}
    for key in ("prb25_w", "joints10_w"):
        if reference is not None and key in reference:
            ref = np.asarray(reference[key])
            d = np.abs(arrays[key] - ref)  # forces relative to |f|, the moment to |m|
            rel = max(d[:2].max() / np.hypot(*ref[:2]), d[2] / abs(ref[2]))
            checks[f"{key} vs today's (forces to |f|, moment to |m|)"] = _check(rel, TIP_TOL)
    out = {"value": ratio, "met": ratio >= 10, "seconds": e, "checks": checks,
           "cell": f"{ratio:.1f}× ({e['prb_s'] * 1e3:.2f} ms vs {e['continuum_s'] * 1e3:.1f} ms)",
           "answers": {k: arrays[k] for k in ("prb25_w", "joints10_w")}}
    if not out["met"]:
        out["profile"] = "not met: the PRB estimator's call is profiled by speed_round_three.py"
    return out


def previous_fit(sol, n: int):
    """(φ per load, k) of fit_prb(dof=n) by the formulas before issue 30's round three: shapes with NumPy's
    cos/sin, Eq. (10) by inverse_kinematics, τ = J(φ)ᵀw from cos/sin of cumsum φ, Eq. (14)."""
    from prbcas.planar.chain import PRBModel
    from prbcas.planar.fit.decoupled import eq14_stiffness
    from prbcas.planar.fit.joints import inverse_kinematics, joint_arc_lengths

    s = joint_arc_lengths(np.full(n, sol.beam.length / n))  # the fit's arcs, to the last bit (k feels 1e-16)
    s[-1] = sol.beam.length
    phi0 = inverse_kinematics(sol.unloaded.collocation.shape(sol.unloaded.z, s, tips=True)[0][0])
    phi = inverse_kinematics(sol.collocation.shape(sol.Z, s, tips=True)[0])
    tau = PRBModel(np.diff(s), np.ones(n), phi0, 0.0).torques(phi, sol.loads.wrenches)
    return phi, eq14_stiffness(tau, phi - phi0)


FIT_GROUPS = {"shapes at the 101 joint arcs": {"collocation_shape.py:shape"},
              "Eq. (10) inverse kinematics": {"chord_joint_angles", "inverse_kinematics", "chord_vectors"},
              "joint torques (Eq. 7)": {"torques_from_chords", "load_torques"}, "Eq. (14)": {"eq14_stiffness"}}


def row_fit(loads, repeats: int, reference) -> dict:
    """Row 4: fit_prb(dof=100, solution=sol) against solve_beams(compiled=False) of the same loads."""
    from prbcas.planar.fit.joints import inverse_kinematics

    beam = prbcas.Beam.ctr_inner_tube()
    sol = prbcas.solve_beams(beam, loads, compiled=False)
    t = alternating({"solve": lambda: prbcas.solve_beams(beam, loads, compiled=False),
                     "fit": lambda: prbcas.fit_prb(beam, dof=100, solution=sol)}, repeats)
    ratio = t["fit"] / t["solve"]
    model = prbcas.fit_prb(beam, dof=100, solution=sol)
    phi_prev, k_prev = previous_fit(sol, 100)
    phi = inverse_kinematics(sol.shape(np.asarray(model.info["joint_arc_lengths"])))
    checks = {"joint angles vs the previous formulas (rad)": _check(np.abs(phi - phi_prev).max(), 1e-12),
              "stiffness vs the previous formulas (relative)": _check(np.max(np.abs(model.stiffness / k_prev - 1)),
                                                                       1e-10)}
    if reference is not None and reference.get("row4_n_loads") == len(loads):
        checks["stiffness vs today's (relative)"] = _check(
            np.max(np.abs(model.stiffness / np.asarray(reference["row4_k"]) - 1)), TIP_TOL)
    prof = min((profile(lambda: prbcas.fit_prb(beam, dof=100, solution=sol), FIT_GROUPS) for _ in range(3)),
               key=lambda p: p["total_s"])  # the least disturbed of three
    return {"value": ratio, "met": ratio <= 0.2, "seconds": t, "n_loads": len(loads), "checks": checks,
            "cell": f"{ratio:.3f}× ({t['fit']:.3f} s vs {t['solve']:.3f} s, {len(loads)} loads; least of the "
                    f"repeats: {t['fit_min'] / t['solve_min']:.3f}×)",
            "profile": _profile_text(prof), "profile_detail": prof,
            "answers": {"row4_k": model.stiffness, "row4_n_loads": len(loads)}}


def row_export(dofs) -> dict:
    """Row 5: spatial_export_size's measurement at each n; growth exponent of the C file, 10-DoF compile."""
    from studies.benchmarks.spatial_export_size import measure

    cc = shutil.which("gcc") or shutil.which("cc")
    with tempfile.TemporaryDirectory(prefix="prbcas-speed-table-") as tmp:
        rows = {n: measure(n, Path(tmp), cc, 120.0) for n in dofs}
    a, b = sorted(dofs)[-2:]
    slope = float(np.log(rows[b]["c_kB"] / rows[a]["c_kB"]) / np.log(b / a))
    gcc = rows[10]["gcc_O2_s"]
    met = slope <= 1.2 and gcc is not None and gcc <= 10
    sizes = ", ".join(f"n = {n}: {r['c_kB']:.0f} kB" for n, r in rows.items())
    cell = (f"C file {sizes} (growth n^{slope:.2f}); gcc -O2 at n = 10: "
            + (f"{gcc:.2f} s" if gcc is not None else rows[10]["gcc_note"]))
    out = {"value": gcc, "growth_exponent": slope, "met": met, "cell": cell, "rows": rows, "compiler": cc,
           "checks": {"C file growth exponent (O(n))": _check(slope, 1.2)}, "answers": {}}
    if not met:
        out["profile"] = f"build {rows[10]['build_s']:.2f} s, codegen {rows[10]['codegen_s']:.2f} s, gcc {gcc} s"
    return out


# -- the driver --------------------------------------------------------------------------------------------
def _plain(v):
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        return v.item()
    return v


def main(argv=None) -> dict:
    ap = C.parser(__doc__, __spec__)
    ap.add_argument("--repeats", type=int, help="alternating repeats per measurement (default 7; --quick 3)")
    ap.add_argument("--write-reference", action="store_true", help="store this (full) run's answers as today's")
    args = ap.parse_args(argv)
    _bench.defaults(args, repeats=(7, 3))
    if args.write_reference and args.quick:
        ap.error("--write-reference needs a full run")
    res_dir, _ = _bench.output_dirs(args)
    before = _bench.machine()
    print(f"machine before: {before}", flush=True)
    reference = json.loads(REFERENCE.read_text()) if REFERENCE.is_file() and not args.write_reference else None
    stride = 100 if args.quick else 10
    all_loads = prbcas.LoadSet.polar(**_bench.CTR_LOADS)
    sub = all_loads.subset(np.arange(0, len(all_loads), stride))
    from studies.benchmarks.speed_round_three import QUICK_LOADS

    fit_loads = prbcas.LoadSet.polar(**QUICK_LOADS) if args.quick else all_loads
    rows = {}
    for num, run in ((1, lambda: row_planar(sub, args.repeats, reference, stride // 10)),
                     (2, lambda: row_spatial(sub, args.repeats, reference, stride // 10, not args.quick)),
                     (3, lambda: row_estimator(args.repeats, reference)),
                     (4, lambda: row_fit(fit_loads, args.repeats, reference)),
                     (5, lambda: row_export((3, 10) if args.quick else (3, 10, 30)))):
        t0 = time.perf_counter()
        rows[num] = run()
        print(f"row {num}: {rows[num]['cell']} ({time.perf_counter() - t0:.1f} s)", flush=True)
    after = _bench.machine()
    print(f"machine after: {after}", flush=True)
    answers = {k: v for r in rows.values() for k, v in r.pop("answers").items()}
    if args.write_reference:
        C.write_json(REFERENCE, _plain(answers))
    data = _plain({"machine_before": before, "machine_after": after, "quick": args.quick, "repeats": args.repeats,
                   "reference": REFERENCE.name if reference is not None else None,
                   "rows": {num: {"what": what, "target": target, **rows[num]} for num, what, target in ROWS}})
    data["all_checks_ok"] = all(c["ok"] for r in data["rows"].values() for c in r["checks"].values())
    _bench.write(res_dir, NAME, data, markdown(data))
    return data


def markdown(d: dict) -> str:
    """The table, the checks and the profiles of the rows not met."""
    table = _bench.table(["row", "what", "target", "measured", "met"],
                         [(n, r["what"], r["target"], r["cell"], "yes" if r["met"] else "no")
                          for n, r in d["rows"].items()])
    b, a = d["machine_before"], d["machine_after"]
    md = [f"### Issue 30's speed table ({'quick' if d['quick'] else 'full'} run)\n\n", table,
          f"\nMachine: {b['processor']}, {b['cpu_count']} CPUs, Python {b['python']}, CasADi {b['casadi']}, NumPy "
          f"{b['numpy']}; load average before {_load(b)}, after {_load(a)} ({b['date_utc']} to {a['date_utc']} "
          f"UTC). Rows 1, 2, 4: CPU time of this process, medians of {d['repeats']} alternating repeats; row 3: "
          "medians of repeats (wall time); row 5: gcc's wall time."
          + (" **The machine was loaded** (other jobs running; load average above half the CPU count): the "
             "times are indicative, the ratios measured side by side." if _loaded(b, a) else "")
          + "\n\n#### Where the time goes (every row not met; rows 1 and 4 always)\n\n"]
    md += [f"- row {n}{'' if not r['met'] else ' (met)'}: {r['profile']}\n" for n, r in d["rows"].items()
           if "profile" in r]
    md.append("\n#### Accuracy checks\n\n")
    md.append(_bench.table(["row", "check", "value", "limit", "ok"],
                           [(n, k, f"{c['value']:.2e}", f"{c['limit']:.0e}", "yes" if c["ok"] else "NO")
                            for n, r in d["rows"].items() for k, c in r["checks"].items()]))
    md.append(f"\nAll checks pass: {'yes' if d['all_checks_ok'] else 'NO'}; answers against today's: "
              f"{d['reference'] or 'no stored reference'}.\n")
    return "".join(md)


def _loaded(*machines) -> bool:
    return any(m["load_average"] is not None and m["load_average"][0] > m["cpu_count"] / 2 for m in machines)


def _load(m: dict) -> str:
    return "n/a" if m["load_average"] is None else ", ".join(f"{v:.2f}" for v in m["load_average"])


if __name__ == "__main__":
    main()
