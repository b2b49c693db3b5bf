"""Where the compiled Newton engine's work per load goes: operations counted, not seconds.

The engine's compiled graph (:mod:`prbcas.planar.newton`) is built from a few scalar (SX)
Functions: the gradient with the load coefficients at an iterate, the assembly and envelope LDLᵀ
factorisation of ∇²Π_h, a solve with the factors, and the final residual with the a-posteriori
checks. Their operation counts are exact (CasADi's ``n_instructions``, trigonometric calls counted
apart); how often each runs per load follows from the iteration counts of a real sweep (682 CTR
loads of V-B, continuation order; ``--quick``: 69 loads). The product is a machine-independent
profile of one load; seconds on this machine are in ``round_two.md`` and ``work_precision.md``.

Run: ``python -m studies.benchmarks.engine_profile [--quick] [--out DIR]`` →
``studies/results/benchmarks/engine_profile.{json,md}``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

import prbcas
from prbcas.planar.collocation import Mesh, discretise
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
    _bench.write(res_dir, "engine_profile", data, "".join(md))


if __name__ == "__main__":
    main()
