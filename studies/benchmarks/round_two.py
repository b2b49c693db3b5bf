"""Issue 20 (speed and memory, round two): every row measured side by side with the previous code.

The previous code is the package at ``--baseline`` (a git revision, default the commit the round
started from), extracted with ``git archive`` into a temporary folder. Each measurement runs in a
fresh Python process (:mod:`studies.benchmarks._round_two_workers`) with ``PYTHONPATH`` at either
package, on the same loads, one after the other, so that both see the same machine load:

* **chain**: the CTR inner tube under the 6820 loads of V-B (``solve_beams``), then ``fit_prb``
  and ``evaluate`` at n = 100; stiffness, Eq. (16) errors and every chain tip are kept for the
  accuracy check;
* **table**: Table IV + V cold (``table_iv_v --once``: import, continuum, fits n = 3, 4, 10,
  15, 20, all errors), stiffness and errors kept;
* **mesh K**: one ``solve_beam`` on ``Mesh(K, 5)``: wall time and peak resident memory of the process;
* **continuum**: 682 CTR loads (every 10th of V-B, continuation order) through ``solve_beams``
  (VM and compiled, best of 5) against SciPy ``solve_bvp`` (tol 1e-8, warm-started along the same
  order), with a cProfile split of the prbcas call.

``--quick``: one round, one repeat, Mesh(50, 5) only.

Accuracy: the new results must agree with the previous ones to 1e-10 relative (tips, stiffness,
errors). Run: ``python -m studies.benchmarks.round_two [--quick] [--out DIR]`` →
``studies/results/benchmarks/round_two.{json,md}`` and ``figures/bench_round_two.png``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

import numpy as np

from studies import _common as C
from studies.benchmarks import _bench
from studies.benchmarks._round_two_workers import relative_difference as _rel

BASELINE = "52932b6"  # the commit issue 20's round started from
REL_TOL = 1e-10


# -- driver --------------------------------------------------------------------------------------
def _extract(rev: str) -> Path:
    tmp = Path(tempfile.mkdtemp(prefix="prbcas_baseline_"))
    archive = tmp / "src.tar"
    subprocess.run(["git", "-C", str(_bench.REPO), "archive", "-o", str(archive), rev, "prbcas"], check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(tmp, filter="data")
    return tmp


def _env(pkg: Path, **extra) -> dict:
    """The environment of a fresh process of ``pkg``'s prbcas: ``pkg`` first on the path, then this
    checkout (for ``studies``); run it with ``cwd=pkg``, so that the working folder shadows nothing."""
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(pkg), str(_bench.REPO)]), OMP_NUM_THREADS="1", **extra)


def _run(pkg: Path, args: list[str], timeout=1800) -> dict:
    """One worker of :mod:`studies.benchmarks._round_two_workers` against ``pkg``: its JSON line."""
    out = subprocess.run([sys.executable, "-m", "studies.benchmarks._round_two_workers", *args], capture_output=True,
                         text=True, env=_env(pkg), cwd=pkg, timeout=timeout)
    if out.returncode != 0:
        raise RuntimeError(f"worker {args} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _continuum_rows(new_pkg: Path, base_pkg: Path, tmp: Path, repeats: int, rounds: int = 7) -> dict:
    """The 682-load continuum row: fresh processes of the new and the previous code, alternating for
    ``rounds`` rounds (the machine's load drifts); per package the median over the rounds of each
    timing (and of the profile split) is kept, with every round's values. solve_bvp runs in the first
    process of the new code."""
    runs = {"new": [], "baseline": []}
    for r in range(rounds):
        for tag, pkg in (("new", new_pkg), ("baseline", base_pkg)):
            res = _run(pkg, ["continuum", "--out", str(tmp / f"cont_{tag}.npz"),
                             "--repeats", str(repeats)] + (["--bvp"] if tag == "new" and r == 0 else []))
            print(tag, "continuum", {k: v for k, v in res.items() if k != "profile"}, flush=True)
            runs[tag].append(res)
    cont = {}
    for tag, rs in runs.items():
        med = dict(rs[0])
        for key in ("vm_s", "compiled_s", "first_compiled_call_s"):
            med[key] = float(np.median([x[key] for x in rs]))
            med[f"{key}_rounds"] = [x[key] for x in rs]
        med["profile"] = {k: float(np.median([x["profile"][k] for x in rs])) for k in rs[0]["profile"]}
        cont[tag] = med
    cont["rounds"] = rounds
    cont["tips_rel"] = _rel(np.load(tmp / "cont_new.npz")["tips"], np.load(tmp / "cont_baseline.npz")["tips"])
    return cont


def _table(pkg: Path, dump: Path, repeats: int, cache: Path) -> dict:
    """Table IV + V cold in fresh processes: the stages of the run with the median total.

    ``cache`` is the compiled-engine cache folder the runs see (``PRBCAS_CACHE_DIR``): an empty one
    (the continuum then runs in CasADi's virtual machine, as on a first run), or one where a
    previous run left the compiled engine (the default policy then loads and uses it).
    """
    runs = []
    for _ in range(repeats):
        out = subprocess.run([sys.executable, "-m", "studies.benchmarks.table_iv_v", "--once", "--dump", str(dump)],
                             capture_output=True, text=True, env=_env(pkg, PRBCAS_CACHE_DIR=str(cache)), cwd=pkg,
                             check=True, timeout=1800)
        runs.append(json.loads(out.stdout.strip().splitlines()[-1])["stages"])
    runs.sort(key=lambda r: r["total_including_import"])
    median = dict(runs[len(runs) // 2])
    median["all_totals_including_import"] = [r["total_including_import"] for r in runs]
    return median


def _chain_rows(new_pkg: Path, base_pkg: Path, tmp: Path, repeats: int) -> dict:
    """The n = 100 chain row: timings of both codes and the new-against-previous differences."""
    chain = {}
    for tag, pkg in (("new", new_pkg), ("baseline", base_pkg)):
        chain[tag] = _run(pkg, ["chain", "--out", str(tmp / f"chain_{tag}.npz"), "--repeats",
                                str(repeats if tag == "new" else 1)])
        print(tag, "chain", chain[tag], flush=True)
    a, b = np.load(tmp / "chain_new.npz"), np.load(tmp / "chain_baseline.npz")
    chain["stiffness_rel"], chain["errors_rel"] = _rel(a["stiffness"], b["stiffness"]), _rel(a["errors"], b["errors"])
    chain["prb_tips_rel"] = _rel(a["prb_tip"], b["prb_tip"])
    chain["Z_max_abs_diff"] = float(np.abs(a["Z"] - b["Z"]).max())  # rad: the continuum solutions themselves
    chain["Z_max_ulps"] = float((np.abs(a["Z"] - b["Z"]) / np.spacing(np.abs(b["Z"]).max())).max())
    chain["same_equilibrium_ok"] = bool(np.array_equal(a["ok"], b["ok"]))
    return chain


def _table_rows(new_pkg: Path, base_pkg: Path, tmp: Path, repeats: int) -> tuple[dict, dict]:
    """Table IV + V cold in both codes, with an empty engine cache and with the compiled engine cached."""
    table, cached = {}, {}
    for tag, pkg in (("new", new_pkg), ("baseline", base_pkg)):
        empty = Path(tempfile.mkdtemp(prefix=f"prbcas_cache_{tag}_"))
        table[tag] = _table(pkg, tmp / f"table_{tag}.npz", repeats, empty)
        print(tag, "table", table[tag]["total_including_import"], flush=True)
        warm = Path(tempfile.mkdtemp(prefix=f"prbcas_cache_warm_{tag}_"))
        subprocess.run([sys.executable, "-m", "studies.benchmarks.table_iv_v", "--once"], check=True, timeout=1800,
                       capture_output=True, cwd=pkg,
                       env=_env(pkg, PRBCAS_CACHE_DIR=str(warm), PRBCAS_COMPILE="1"))  # leaves the compiled engine
        cached[tag] = _table(pkg, tmp / f"table_cached_{tag}.npz", repeats, warm)
        print(tag, "table, compiled engine cached", cached[tag]["total_including_import"], flush=True)
    a, b = np.load(tmp / "table_new.npz"), np.load(tmp / "table_baseline.npz")
    table["stiffness_rel"], table["errors_rel"] = _rel(a["stiffness"], b["stiffness"]), _rel(a["errors"], b["errors"])
    c = np.load(tmp / "table_cached_new.npz")
    cached["stiffness_rel_vs_vm"] = _rel(c["stiffness"], a["stiffness"])
    return table, cached


def _mesh_rows(new_pkg: Path, base_pkg: Path, tmp: Path, new_meshes: str, base_meshes: str) -> dict:
    """One solve_beam per mesh K in fresh processes of both codes: time, peak memory, tip difference."""
    meshes = {"new": [], "baseline": []}
    for tag, pkg, Ks in (("new", new_pkg, new_meshes), ("baseline", base_pkg, base_meshes)):
        for K in (int(k) for k in Ks.split(",") if k):
            r = _run(pkg, ["mesh", "--K", str(K), "--out", str(tmp / f"mesh_{tag}_{K}.npz")])
            meshes[tag].append(r)
            print(tag, "mesh", r, flush=True)
    common = sorted({r["K"] for r in meshes["new"]} & {r["K"] for r in meshes["baseline"]})
    meshes["tip_rel"] = {K: _rel(np.load(tmp / f"mesh_new_{K}.npz")["tip"],
                                 np.load(tmp / f"mesh_baseline_{K}.npz")["tip"]) for K in common}
    return meshes


def _last(res_dir: Path) -> dict:
    """The results of the last run (``round_two.json`` in ``res_dir``), mesh keys back to ints."""
    data = json.loads((res_dir / "round_two.json").read_text(encoding="utf-8"))
    data["meshes"]["tip_rel"] = {int(k): v for k, v in data["meshes"]["tip_rel"].items()}
    return data


def main(argv=None):
    ap = C.parser(__doc__, __spec__)
    ap.add_argument("--baseline", default=BASELINE, help="git revision of the previous code")
    ap.add_argument("--repeats", type=int, help="repeats per measurement (default 3; --quick 1)")
    ap.add_argument("--rounds", type=int, help="alternating rounds of the continuum row (default 7; --quick 1)")
    ap.add_argument("--only-continuum", action="store_true", help="re-measure the continuum row only")
    ap.add_argument("--replot", action="store_true", help="redraw the figure and table from the last results (JSON)")
    ap.add_argument("--baseline-meshes", help="meshes K for the previous code, it is O(K²) (default 50,100,200; "
                    "--quick 50)")
    ap.add_argument("--meshes", help="meshes K for the new code (default 50,100,200,800,3000; --quick 50)")
    args = ap.parse_args(argv)
    _bench.defaults(args, repeats=(3, 1), rounds=(7, 1), baseline_meshes=("50,100,200", "50"),
                    meshes=("50,100,200,800,3000", "50"))
    res_dir, fig_dir = _bench.output_dirs(args)
    if args.replot:
        data = _last(res_dir)
        _bench.write(res_dir, "round_two", data, _markdown(data))
        _figure(data, fig_dir)
        return
    new_pkg, base_pkg = _bench.REPO, _extract(args.baseline)
    tmp = Path(tempfile.mkdtemp(prefix="prbcas_round_two_out_"))
    print(f"baseline {args.baseline} in {base_pkg}; machine {_bench.machine()}", flush=True)
    if args.only_continuum:  # re-measure that row only, keep the others of the last run
        data = _last(res_dir)
        data["continuum_682"] = _continuum_rows(new_pkg, base_pkg, tmp, args.repeats, args.rounds)
        data["machine_continuum_682"] = _bench.machine()
    else:
        data = {"machine": _bench.machine(), "baseline": args.baseline}
        data["continuum_682"] = _continuum_rows(new_pkg, base_pkg, tmp, args.repeats, args.rounds)
        data["chain_n100"] = _chain_rows(new_pkg, base_pkg, tmp, args.repeats)
        data["table_iv_v"], data["table_iv_v_cached"] = _table_rows(new_pkg, base_pkg, tmp, args.repeats)
        data["meshes"] = _mesh_rows(new_pkg, base_pkg, tmp, args.meshes, args.baseline_meshes)
    _bench.write(res_dir, "round_two", data, _markdown(data))
    _figure(data, fig_dir)


def _markdown(d) -> str:
    c, ch, t, me = d["continuum_682"], d["chain_n100"], d["table_iv_v"], d["meshes"]
    n = c["new"]["n_loads"]
    bvp = c["new"]["solve_bvp_s"] / n
    rows = [
        (f"continuum, {n} CTR loads, µs/load (VM / compiled; median of {c['rounds']} alternating rounds)",
         f"{c['baseline']['vm_s'] / n * 1e6:.1f} / {c['baseline']['compiled_s'] / n * 1e6:.1f}",
         f"{c['new']['vm_s'] / n * 1e6:.1f} / {c['new']['compiled_s'] / n * 1e6:.1f}",
         f"tips {c['tips_rel']:.1e}"),
        ("  … faster than solve_bvp (tol 1e-8, warm-started), same run (VM / compiled)",
         f"{bvp / (c['baseline']['vm_s'] / n):.0f}× / {bvp / (c['baseline']['compiled_s'] / n):.0f}×",
         f"{bvp / (c['new']['vm_s'] / n):.0f}× / {bvp / (c['new']['compiled_s'] / n):.0f}×", ""),
        (f"Table IV + V cold (fresh process, import included; median of {len(t['new']['all_totals_including_import'])})"
         ", s", f"{t['baseline']['total_including_import']:.2f}",
         f"{t['new']['total_including_import']:.2f}",
         f"stiffness {t['stiffness_rel']:.1e}, errors {t['errors_rel']:.1e}"),
    ]
    tc = d.get("table_iv_v_cached")
    if tc:
        rows.append(("  … the same with the compiled engine left in the cache by an earlier run, s",
                     f"{tc['baseline']['total_including_import']:.2f}", f"{tc['new']['total_including_import']:.2f}",
                     f"stiffness {tc['stiffness_rel_vs_vm']:.1e} vs the VM run"))
    rows += [
        ("evaluate, n = 100, 6820 loads, s", f"{ch['baseline']['evaluate_n100_s']:.2f}",
         f"{ch['new']['evaluate_n100_s']:.2f}", f"chain tips {ch['prb_tips_rel']:.1e}, errors {ch['errors_rel']:.1e}"),
        ("  … as a multiple of the continuum solve of the same loads",
         f"{ch['baseline']['evaluate_n100_s'] / ch['baseline']['continuum_s']:.1f}×",
         f"{ch['new']['evaluate_n100_s'] / ch['new']['continuum_s']:.1f}×", ""),
        ("fit_prb, n = 100, 6820 loads, s", f"{ch['baseline']['fit_n100_s']:.3f}", f"{ch['new']['fit_n100_s']:.3f}",
         f"stiffness {ch['stiffness_rel']:.1e}"),
    ]
    base_by_K = {r["K"]: r for r in me["baseline"]}
    for r in me["new"]:
        b = base_by_K.get(r["K"])
        rows.append((f"solve_beam on Mesh({r['K']}, 5): s, peak MB",
                     f"{b['seconds']:.2f} s, {b['peak_rss_MB']:.0f} MB" if b else "not run (O(K²) memory)",
                     f"{r['seconds']:.2f} s, {r['peak_rss_MB']:.0f} MB",
                     f"tip {me['tip_rel'][r['K']]:.1e}" if r["K"] in me["tip_rel"] else ""))
    prof = c["new"]["profile"]
    fl = ch["new"].get("errors_moved_by_ulps")
    md = ("### Speed and memory, round two (issue 20): previous code against new, side by side in one run\n\n"
          + _bench.table(["measurement", f"previous ({d['baseline']})", "new", "new vs previous (relative)"], rows)
          + (f"\nConditioning: the n = 100 errors of the new code move by {min(fl['1_ulp']):.1e} to "
             f"{max(fl['1_ulp']):.1e} (same measure, three draws) when its continuum solutions are moved by one ulp "
             f"(random signs), and by {min(fl['8_ulp']):.1e} to {max(fl['8_ulp']):.1e} when moved by eight; the "
             f"continuum solutions of the two codes differ by up to {ch['Z_max_abs_diff']:.1e} rad "
             f"({ch['Z_max_ulps']:.0f} ulps of the largest θ).\n" if fl else "")
          + f"\nAccuracy bound: {REL_TOL:g} relative. Chain equilibria failed: previous "
            f"{ch['baseline']['n_failed_equilibrium']}, new {ch['new']['n_failed_equilibrium']}; continuum failed: "
            f"{c['new']['failed']}; solve_bvp failed {c['new']['solve_bvp_failed']}, its tips within "
            f"{c['new']['solve_bvp_tip_vs_prbcas_over_S']:.1e}·S of prbcas.\n\n"
          + f"#### Where the {n}-load compiled `solve_beams` call goes (cProfile, µs per load, median of "
            f"{c['rounds']} rounds)\n\n"
          + _bench.table(["part", "µs/load"], [(k, v) for k, v in prof.items()])
          + f"\nMachine: {d['machine']} (ratios are side by side; the load average says how busy it was).\n")
    return md


def _figure(d, fig_dir):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.3))
    ch, t = d["chain_n100"], d["table_iv_v"]
    labels = ["Table IV+V\ncold", "evaluate\nn = 100", "fit_prb\nn = 100"]
    prev = [t["baseline"]["total_including_import"], ch["baseline"]["evaluate_n100_s"], ch["baseline"]["fit_n100_s"]]
    new = [t["new"]["total_including_import"], ch["new"]["evaluate_n100_s"], ch["new"]["fit_n100_s"]]
    x = np.arange(len(labels))
    a1.bar(x - 0.2, prev, 0.4, label=f"previous ({d['baseline']})", color="tab:gray")
    a1.bar(x + 0.2, new, 0.4, label="new", color="tab:blue")
    a1.set_yscale("log")
    a1.set_xticks(x, labels)
    a1.set_ylabel("wall time (s)")
    a1.set_title("6820 CTR loads (V-B)")
    a1.legend(fontsize=8)
    for tag, style, label in (("baseline", "s--", "previous"), ("new", "o-", "new")):
        rows = d["meshes"][tag]
        K = [r["K"] for r in rows]
        a2.loglog(K, [r["peak_rss_MB"] for r in rows], style, color="tab:blue", label=f"{label}: peak memory (MB)")
        a2.loglog(K, [r["seconds"] for r in rows], style, color="tab:orange", label=f"{label}: wall time (s)")
    a2.set_xlabel("mesh intervals K (degree 5)")
    a2.set_ylabel("peak resident memory (MB) / wall time (s)")
    a2.set_title("one solve_beam on Mesh(K, 5)")
    a2.grid(True, which="both", alpha=0.3)
    a2.legend(fontsize=8, loc="center left")
    fig.tight_layout()
    path = C.save_figure(fig, _bench.figure_path(fig_dir, "round_two"), dpi=120)
    print(f"figure: {path}")


if __name__ == "__main__":
    main()
