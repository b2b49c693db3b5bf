"""Where the compiled Newton engine's work per load goes: operations counted, not seconds.

The engine's compiled graph (:mod:`prbcas.planar.newton`) is built from a few scalar (SX)
Functions: the gradient with the load coefficients at an iterate, the assembly and envelope LDLᵀ
factorisation of ∇²Π_h, a solve with the factors, and the final residual with the a-posteriori
checks. Their operation counts are exact (CasADi's ``n_instructions``, trigonometric calls counted
apart); how often each runs per load follows from the iteration counts of a real sweep (682 CTR
loads of V-B, continuation order; ``--quick``: 69 loads). The product is a machine-independent
profile of one load.

Then seconds, on the default mesh, all in one run: CPU time of this process (``time.process_time``:
on a shared machine the wall time also counts the other processes' turns), medians of alternating
repeats, the load average recorded: each compiled part alone, called on 2000 points in one
call (so no per-call overhead), times its calls per load: the arithmetic floor; the compiled
engine alone (its block sweeps chained along the continuation order, no checks), as the MX graph
(``PRBCAS_ENGINE=graph``) and as the C loop of :mod:`prbcas.planar.newton_cloop`; and the whole
``solve_beams`` (ordering, chunks, acceptance, stability and resolution checks) with the virtual
machine, the graph and the loop; and scipy's ``solve_bvp`` (tol 1e-8, warm-started along the same
continuation order, as in ``continuum_throughput.py``) on the same loads, once. The engine's time
less the floor is the control flow's; the whole call less the engine's is Python's.

Run: ``python -m studies.benchmarks.engine_profile [--quick] [--out DIR]`` →
``studies/results/benchmarks/engine_profile.{json,md}``.
"""

from __future__ import annotations

import os
import time

import casadi as ca
import numpy as np

import prbcas
from prbcas.planar.collocation import Mesh, discretise
from prbcas.planar.compiled import compile_functions, load_compiled
from prbcas.planar.solvers import solvers_for, unloaded_outcome
from prbcas.planar.sweep import continuation_order
from studies import _common as C
from studies.benchmarks import _bench

TRIG = {ca.OP_SIN, ca.OP_COS, ca.OP_TAN, ca.OP_ATAN2}


def _counts(f: ca.Function) -> dict:
    """Instructions of an SX Function: all, arithmetic (no inputs, outputs or constants), trigonometric."""
    ops = [f.instruction_id(k) for k in range(f.n_instructions())]
    skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER}
    return {"instructions": len(ops), "arithmetic": sum(op not in skip for op in ops),
            "trigonometric": sum(op in TRIG for op in ops)}


PARTS = {"gradient_curv": "gradient and load coefficients at an iterate",
         "factor": "assembly and LDLᵀ factorisation of ∇²Π_h",
         "solve": "solve with the factors",
         "final": "final residual, compression and resolution gap"}


def main(argv=None):
    args = C.parser(__doc__, __spec__).parse_args(argv)
    res_dir, _ = _bench.output_dirs(args)
    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(**_bench.CTR_LOADS)
    sub = loads.subset(np.arange(0, len(loads), 100 if args.quick else 10))
    data = {"machine": _bench.machine(), "meshes": {}}
    md = [f"### The compiled engine's operations per load ({len(sub)} CTR loads of V-B)\n"]
    for mesh in (Mesh(16, 5), Mesh(3, 5)):
        sol = prbcas.solve_beams(beam, sub, mesh=mesh, compiled=False)
        assert sol.success.all()
        steps = float(sol.iterations.mean())
        eng = prbcas.planar.solvers.solvers_for(discretise(beam, mesh)).engine
        parts = {PARTS[key]: f for key, f in eng.components(ca.SX).items() if key in PARTS}
        # per load: the guess's gradient and coefficients, then per Newton step one factorisation,
        # one solve and the full step's gradient and coefficients; one chord polish (a solve);
        # the final check. Not counted: backtracking line-search trials (a gradient each), which
        # only loads whose full Newton step fails to halve the residual need.
        per_load = {"gradient and load coefficients at an iterate": 1 + steps,
                    "assembly and LDLᵀ factorisation of ∇²Π_h": steps,
                    "solve with the factors": steps + 1,
                    "final residual, compression and resolution gap": 1.0}
        rows, total, trig = [], 0.0, 0.0
        for name, f in parts.items():
            c = _counts(f)
            calls = per_load[name]
            total += calls * c["arithmetic"]
            trig += calls * c["trigonometric"]
            rows.append((name, c["arithmetic"], c["trigonometric"], f"{calls:.2f}", f"{calls * c['arithmetic']:.0f}"))
        data["meshes"][f"{mesh.intervals}x{mesh.degree}"] = {
            "unknowns": mesh.intervals * mesh.degree, "newton_steps_per_load": steps,
            "operations_per_load": total, "trigonometric_per_load": trig,
            "parts": {r[0]: {"arithmetic": r[1], "trigonometric": r[2], "calls_per_load": float(r[3])} for r in rows}}
        md.append(f"\n#### Mesh({mesh.intervals}, {mesh.degree}): {mesh.intervals * mesh.degree} unknowns, "
                  f"{steps:.2f} Newton steps per load\n\n")
        md.append(_bench.table(["part", "operations per call", "of them sin/cos/atan2", "calls per load",
                                "operations per load"], rows))
        md.append(f"\n**{total:.0f} operations per load, {trig:.0f} of them trigonometric** (each of those costs "
                  "tens of the others: a sine-cosine pair is one library call of ~15 ns).\n")
    md.append("\nCalls per load follow from the mean Newton steps s of the sweep: the guess's gradient (1), per "
              "step a factorisation, a solve and the new iterate's gradient (s each), one polish solve (1), one "
              "final check (1); a guess already converged and backtracking trials make a load deviate from this "
              "model.\n")
    md.append("\nOperations are CasADi SX instructions after common-subexpression elimination (inputs, outputs and "
              "constants not counted); the C compiler fuses each sine and cosine of one argument into one sincos call. "
              "The MX control flow around these Functions (if_else, mapaccum) adds copies of the state.\n")
    timing, md_t = _timings(beam, sub, 3 if args.quick else 7)
    data["seconds"] = timing
    _bench.write(res_dir, "engine_profile", data, "".join(md) + md_t)


def _median_us(run, repeats: int, per: int) -> float:
    """Median over ``repeats`` of the CPU time of ``run()``, in µs per one of ``per`` items."""
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        run()
        times.append(time.process_time() - t0)
    return float(np.median(times)) / per * 1e6


def _part_floor(eng, calls: dict, repeats: int) -> dict:
    """µs per call of each compiled SX part, mapped over 2000 points in one call (no call overhead)."""
    N = 2000
    parts = eng.components(ca.SX)
    keys = ("gradient_curv", "factor", "solve", "final")
    mapped = []
    for key in keys:
        m = parts[key].map(N)
        ins = m.mx_in()
        mapped.append(ca.Function(f"prbcas_profile_{key}", ins, m.call(ins)))
    path, ready = compile_functions(mapped, "prbcas_profile_parts")
    ext = load_compiled({f.name(): f.name() for f in mapped}, path) if ready else None
    if ext is None:
        return {}
    rng = np.random.default_rng(0)
    out = {}
    for key, f in zip(keys, mapped):
        e = ext[f.name()]
        buf, run = e.buffer()  # NumPy arrays read and written in place: no conversion per call
        ins = [0.1 * rng.standard_normal(e.nnz_in(i)) for i in range(e.n_in())]
        outs = [np.zeros(e.nnz_out(i)) for i in range(e.n_out())]
        for i, a in enumerate(ins):
            buf.set_arg(i, memoryview(a))
        for i, o in enumerate(outs):
            buf.set_res(i, memoryview(o))
        out[key] = {"us_per_call": _median_us(run, 3 * repeats, N), "calls_per_load": calls[key]}
    return out


def _engine_only(eng, W: np.ndarray, z0: np.ndarray, repeats: int) -> float:
    """µs per load of the engine's block sweeps chained along W (continuation order), nothing else."""
    block = eng.options.block

    def run():
        guess, hist = z0, None
        for i in range(0, len(W), block):
            Z = eng.sweep(guess, W[i:i + block], hist)[0]
            hist = (W[i + len(Z) - 1], Z[-2] if len(Z) > 1 else guess, W[i + len(Z) - 2] if len(Z) > 1 else W[i])
            guess = Z[-1]
    return _median_us(run, repeats, len(W))


def _timings(beam, loads, repeats: int) -> tuple[dict, str]:
    """Seconds of the default mesh's parts, engines and whole solves (module notes), one run."""
    col = discretise(beam)
    sv = solvers_for(col)
    eng = sv.engine
    sol = prbcas.solve_beams(beam, loads, compiled=False)
    steps = float(sol.iterations.mean())
    calls = {"gradient_curv": 1 + steps, "factor": steps, "solve": steps + 1, "final": 1.0}
    floor = _part_floor(eng, calls, repeats)
    W = loads.wrenches[continuation_order(loads.wrenches)]
    z0 = unloaded_outcome(sv).z
    env = os.environ.get("PRBCAS_ENGINE")
    modes = {"virtual machine": ("graph", False), "compiled MX graph": ("graph", True), "compiled C loop": ("", True)}
    engines, whole = ({k: [] for k in modes} for _ in range(2))
    try:
        for _ in range(repeats):  # alternating, so that a change of the machine's load hits all alike
            for name, (mode, compiled) in modes.items():
                os.environ["PRBCAS_ENGINE"] = mode
                prbcas.solve_beams(beam, loads.subset(np.arange(2)), compiled=compiled)  # switch (built once)
                engines[name].append(_engine_only(eng, W, z0, 1))
                whole[name].append(_median_us(lambda c=compiled: prbcas.solve_beams(beam, loads, compiled=c), 1,
                                              len(W)))
    finally:
        os.environ.pop("PRBCAS_ENGINE", None) if env is None else os.environ.__setitem__("PRBCAS_ENGINE", env)
    engines = {k: float(np.median(v)) for k, v in engines.items()}
    whole = {k: float(np.median(v)) for k, v in whole.items()}
    from studies.benchmarks.continuum_throughput import run_solve_bvp

    bvp = _median_us(lambda: run_solve_bvp(W, float(beam.EI(0.0)), float(beam.curvature(0.0)), beam.length, 1e-8),
                     1, len(W))
    arith = sum(p["us_per_call"] * p["calls_per_load"] for p in floor.values())
    rows = [(k, p["us_per_call"], p["calls_per_load"], p["us_per_call"] * p["calls_per_load"])
            for k, p in floor.items()]
    md = [f"\n### Seconds per load, default mesh ({len(W)} CTR loads, median of {repeats}; load average "
          f"{_bench.machine()['load_average']})\n\n",
          _bench.table(["compiled part (2000 in one call)", "µs per call", "calls per load", "µs per load"], rows),
          f"\nArithmetic floor: **{arith:.1f} µs per load**.\n\n",
          _bench.table(["engine", "engine alone, µs/load", "of it control flow (engine − floor)",
                        "solve_beams, µs/load", "of it Python (solve_beams − engine)", "solve_bvp / solve_beams"],
                       [(k, engines[k], engines[k] - arith, whole[k], whole[k] - engines[k], bvp / whole[k])
                        for k in engines]),
          f"\nscipy solve_bvp (tol 1e-8, warm-started, same loads): {bvp:.0f} µs per load.\n"]
    return {"parts": floor, "arithmetic_floor_us": arith, "engine_us": engines, "solve_beams_us": whole,
            "solve_bvp_us": bvp, "clock": "process_time"}, "".join(md)


if __name__ == "__main__":
    main()
