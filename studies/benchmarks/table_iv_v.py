"""Wall time of the whole Table IV + V computation (CTR inner tube, Section V-B), and where it goes.

The computation: the continuum model under the 6820 loads of V-B (``solve_beams``), the decoupled
PRB fit for n = 3, 4, 10, 15, 20 from those solutions (``fit_prb(..., dof=[...])``: stiffness,
Table IV) and the six Eq. (16) errors of each model (``evaluate``: Table V).

Timed three ways in one run:

* **cold**: a fresh Python process that imports prbcas and does everything once (CasADi Functions
  built from scratch: collocation, Newton engine, the PRB chains of each n);
* **warm**: the same again in this process with the Functions built (what a second design
  iteration costs);
* **profiled**: a cold computation under cProfile in this process (a fresh beam; the PRB chain
  Functions, cached per n, are rebuilt too), with the per-stage breakdown and the top functions by
  own time.

``--quick``: every 10th load (682) and n = 3, 4.

Run: ``python -m studies.benchmarks.table_iv_v [--quick] [--out DIR]`` →
``studies/results/benchmarks/table_iv_v.{json,md}``, ``studies/results/benchmarks/table_iv_v_profile.txt``
and ``figures/bench_table_iv_v.png``.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import pstats
import subprocess
import sys
import time
from pathlib import Path

T_IMPORT0 = time.perf_counter()  # before `import prbcas`: the cold run reports the import too
import prbcas  # noqa: E402
from studies import _common as C  # noqa: E402
from studies.benchmarks import _bench  # noqa: E402

DOFS = [3, 4, 10, 15, 20]
ERRORS = ("e_x", "e_y", "e_theta", "e_fx", "e_fy", "e_m")


def compute(beam=None, quick: bool = False):
    """The Table IV + V computation (``quick``: every 10th load, n = 3, 4); returns (stage seconds, models,
    errors)."""
    stages = {}
    t0 = time.perf_counter()
    beam = beam or prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(**_bench.CTR_LOADS)
    if quick:
        loads = loads.subset(list(range(0, len(loads), 10)))
    sol = prbcas.solve_beams(beam, loads)
    t1 = time.perf_counter()
    stages[f"continuum (solve_beams, {len(loads)} loads)"] = t1 - t0
    models = prbcas.fit_prb(beam, dof=DOFS[:2] if quick else DOFS, solution=sol)
    t2 = time.perf_counter()
    stages[f"fit_prb (Eq. 10, 14), n = 3..{models[-1].dof}"] = t2 - t1
    errors = []
    for m in models:
        ta = time.perf_counter()
        errors.append(prbcas.evaluate(m, beam, solution=sol))
        stages[f"evaluate (Eq. 16), n = {m.dof}"] = time.perf_counter() - ta
    stages["total"] = time.perf_counter() - t0
    assert sol.n_failed == 0, sol.n_failed
    return stages, models, errors


def _once(dump=None, quick: bool = False):
    stages, models, errors = compute(quick=quick)
    stages["total_including_import"] = time.perf_counter() - T_IMPORT0
    if dump:  # stiffness and errors, for the accuracy check of studies/benchmarks/round_two.py
        import numpy as np

        np.savez(dump, stiffness=np.concatenate([m.stiffness for m in models]),
                 errors=np.array([[e[k] for k in ERRORS] for e in errors]))
    print(json.dumps({"stages": stages}))


def main(argv=None):
    ap = C.parser(__doc__, __spec__)
    ap.add_argument("--once", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--dump", help=argparse.SUPPRESS)
    ap.add_argument("--replot", action="store_true", help="redraw the figure from the last results (JSON)")
    args = ap.parse_args(argv)
    if args.once:  # the cold run (a fresh process); prints its stages, writes only --dump
        _once(args.dump, args.quick)
        return
    res_dir, fig_dir = _bench.output_dirs(args)
    if args.replot:
        data = json.loads((res_dir / "table_iv_v.json").read_text(encoding="utf-8"))
        _figure(data["cold"], data["warm"], fig_dir)
        return

    # cold, in a fresh process
    out = subprocess.run([sys.executable, "-m", __spec__.name, "--once"] + (["--quick"] if args.quick else []),
                         capture_output=True, text=True, check=True, cwd=_bench.REPO)
    cold = json.loads(out.stdout.strip().splitlines()[-1])["stages"]
    # profiled cold computation here, then warm
    prof = cProfile.Profile()
    prof.enable()
    profiled, _, _ = compute(prbcas.Beam.ctr_inner_tube(), args.quick)
    prof.disable()
    beam = prbcas.Beam.ctr_inner_tube()
    compute(beam, args.quick)
    warm, models, errors = compute(beam, args.quick)

    buf = io.StringIO()
    ps = pstats.Stats(prof, stream=buf)
    ps.sort_stats("tottime").print_stats(20)
    buf.write("\n\n==== by cumulative time ====\n")
    ps.sort_stats("cumulative").print_stats(30)
    prof_text = buf.getvalue()
    C.atomic_write_text(res_dir / "table_iv_v_profile.txt", prof_text)
    top = _top_functions(prof, 12)

    stage_rows = [(k, cold[k], warm[k], profiled[k]) for k in warm]
    stage_rows.append(("total including `import prbcas`", cold["total_including_import"], float("nan"), float("nan")))
    model_rows = [(m.dof, m.stiffness[0] / 1000, m.stiffness[1] / 1000, *(e[k] for k in ERRORS))
                  for m, e in zip(models, errors)]
    n_loads = 682 if args.quick else 6820
    md = (f"### Table IV + V computation (CTR inner tube, {n_loads} loads, n = {', '.join(str(m.dof) for m in models)})"
          "\n\n"
          + _bench.table(["stage", "cold (fresh process) s", "warm s", "cold under cProfile s"], stage_rows)
          + f"\n**Wall time: {cold['total']:.2f} s cold ({cold['total_including_import']:.2f} s with the import), "
            f"{warm['total']:.2f} s warm.** Target: < 20 s.\n\n"
          + "Top functions by own time (cold run under cProfile; CasADi's C++ calls show up as "
            "`Function_call`):\n\n"
          + _bench.table(["function", "calls", "own s", "cumulative s"], top)
          + "\nFull profile: `studies/results/benchmarks/table_iv_v_profile.txt`.\n\n"
          + "Results of the run (k in N·m/rad, errors in %; the case study `studies/v_b_ctr.py` sets them "
            "against the paper):\n\n"
          + _bench.table(["n", "k1", "k2", *ERRORS], model_rows)
          + f"\nMachine: {_bench.machine()}\n")
    data = {"machine": _bench.machine(), "cold": cold, "warm": warm, "profiled": profiled,
            "top_functions": top,
            "models": [{"dof": m.dof, "k1_Nm_per_rad": m.stiffness[0] / 1000, "k2_Nm_per_rad": m.stiffness[1] / 1000,
                        **{k: e[k] for k in ERRORS}} for m, e in zip(models, errors)]}
    _bench.write(res_dir, "table_iv_v", data, md)
    _figure(cold, warm, fig_dir)


def _figure(cold, warm, fig_dir):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    def rank(k):  # pipeline order (the JSON keeps keys sorted)
        if k.startswith("continuum"):
            return (0, 0)
        if k.startswith("fit"):
            return (1, 0)
        return (2, int(k.rsplit("=", 1)[1]))

    stages = sorted((k for k in warm if k not in ("total", "total_including_import")), key=rank)
    y = np.arange(len(stages))
    fig, ax = plt.subplots(figsize=(9, 4))
    ax.barh(y - 0.2, [cold[k] for k in stages], height=0.4, label=f"cold, fresh process (total {cold['total']:.1f} s)")
    ax.barh(y + 0.2, [warm[k] for k in stages], height=0.4, label=f"warm (total {warm['total']:.1f} s)")
    ax.set_yticks(y, stages)
    ax.invert_yaxis()
    ax.set_xlabel("wall time (s)")
    ax.set_title("Table IV + V (CTR inner tube, 6820 loads): wall time by stage")
    ax.legend(loc="upper right", fontsize=9)
    ax.grid(True, axis="x", alpha=0.3)
    fig.tight_layout()
    path = C.save_figure(fig, _bench.figure_path(fig_dir, "table_iv_v"), dpi=120)
    print(f"figure: {path}")


def _top_functions(prof, n):
    st = pstats.Stats(prof)
    rows = []
    for (file, line, name), (_cc, nc, tt, ct, _) in st.stats.items():
        where = f"{Path(file).name}:{line}({name})" if file != "~" else name
        rows.append((where, nc, tt, ct))
    rows.sort(key=lambda r: -r[2])
    return rows[:n]


if __name__ == "__main__":
    main()
