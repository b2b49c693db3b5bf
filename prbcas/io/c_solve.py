"""The C parts of an export beyond CasADi's Functions: size macros, a Newton solve of the equilibrium,
and generated code that compiles without warnings.

CasADi's ``rootfinder`` with the ``newton`` plugin cannot be code-generated (CasADi 3.8: "cannot be
code generated"), so the forward statics w → q of a chain is written out here: a damped Newton
iteration on the kind's generated residual r(q, w) = K(q − q0) − J(q)ᵀw (paper Eq. 7, 9) and its
Jacobian ∂r/∂q (generated from the residual by CasADi's AD, :func:`solve_functions`), with a dense LU
factorisation with partial pivoting and a backtracking line search on ‖r‖₂ (:func:`solve_source`).
When Newton from the given start fails, the load is applied in steps λ·w from the unloaded q0
(λ: 0 → 1, adaptive steps as the Python chain's continuation, :data:`RAMP_FIRST` ...), each step
a Newton solve from the last.
The C function of a kind with prefix ``prb`` is::

    int prb_equilibrium_solve(const casadi_real* wrench, casadi_real* q, casadi_real* work, int* iterations);

``q`` holds the start on entry (``PRB_MODEL_Q0``, or the previous solution in a control loop) and the
solution on return; ``work`` has ``PRB_MODEL_SOLVE_SZ_W`` reals. It returns 0 when
‖r‖∞ <= ``PRB_MODEL_NEWTON_TOL``, 1 when neither Newton (``PRB_MODEL_NEWTON_MAX_ITER`` steps per
solve) nor the continuation reached it, 2 at a singular Jacobian, 3 if a generated Function failed;
``*iterations`` counts the Newton steps taken. It does not check stability (:meth:`prbcas.PRBModel.equilibrium`
does): from the unloaded pose, or from a previous solution of a slowly varying load, it finds the
equilibrium the Python solve finds (tested to 1e-10 rad).

CasADi's generated functions leave some parameters unused (``iw``, ``w``, ``mem``: 16 warnings under
``gcc -Wall -Wextra`` for a 3-DoF planar export); :func:`mark_unused_parameters` adds a ``(void)name;``
for each such parameter after the function's declarations, so that the file compiles cleanly with
``-Wall -Wextra -Werror`` (C89 placement, no pragma, no change of behaviour).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import casadi as ca

#: Newton iterations of the C solve.
NEWTON_MAX_ITER = 50
#: The C solve stops when ‖r‖∞ <= NEWTON_RTOL · max(k) · (1 + ‖q‖∞): the residual of the stiffest spring
#: turned by NEWTON_RTOL rad, some 1000 times the round-off of r.
NEWTON_RTOL = 1e-12
#: Largest Newton step (rad per coordinate); a longer one is scaled down.
NEWTON_MAX_STEP = 0.5
#: The continuation of the C solve when Newton from the start fails: first load step, growth after a
#: success, smallest step, most steps (those of the Python chain, prbcas.planar.chain.newton.CHAIN_RAMP).
RAMP_FIRST, RAMP_GROW, RAMP_MIN, RAMP_MAX_STEPS = 0.25, 1.5, 1e-5, 400


@dataclass(frozen=True)
class CSolve:
    """What the C equilibrium solve of one kind needs (given by the kind, :class:`prbcas.io.kinds.ModelKind`).

    Attributes
    ----------
    prefix : str
        C prefix of the kind's Functions (``"prb"``, ``"sprb"``); the solve is ``<prefix>_equilibrium_solve``.
    macro : str
        Prefix of the header's macros (``"PRB_MODEL"``, ``"SPRB_MODEL"``).
    residual : str
        Name of the exported residual Function r(q, w).
    start : sequence of float
        The unloaded coordinates q0 (the macro ``<macro>_Q0``, an initialiser list).
    stiffness_scale : float
        Largest joint stiffness (N·mm/rad): the scale of the stopping test.
    macros : dict
        Further integer macros (``DOF``, ``N_WRENCH``, ...), named without the prefix.
    """

    prefix: str
    macro: str
    residual: str
    start: tuple
    stiffness_scale: float
    macros: dict = field(default_factory=dict)

    @property
    def solve_name(self) -> str:
        return f"{self.prefix}_equilibrium_solve"

    @property
    def jacobian_name(self) -> str:
        return f"{self.prefix}_equilibrium_jacobian"


def solve_functions(spec: CSolve, fns: dict) -> dict:
    """The C-only Function of the solve: ``<prefix>_equilibrium_jacobian`` (q, w) → ∂r/∂q (dense, column-major),
    by CasADi's AD of the exported residual (never by hand)."""
    f = fns[spec.residual]
    q = ca.SX.sym("q", f.size1_in(0))
    w = ca.SX.sym("w", f.size1_in(1))
    H = ca.densify(ca.jacobian(f(q, w), q))
    return {spec.jacobian_name: ca.Function(spec.jacobian_name, [q, w], [H], ["q", "w"], ["dr_dq"])}


def _work(fns: dict) -> tuple[int, int, int, int]:
    """(sz_arg, sz_res, sz_iw, sz_w) enough for every Function of ``fns``."""
    return (max(f.sz_arg() for f in fns.values()), max(f.sz_res() for f in fns.values()),
            max(f.sz_iw() for f in fns.values()), max(f.sz_w() for f in fns.values()))


def header_macros(spec: CSolve, fns: dict) -> str:
    """The ``#define`` block of the header: sizes, the unloaded coordinates, the solve's settings."""
    f = fns[spec.residual]
    nq, nw = f.size1_in(0), f.size1_in(1)
    m = spec.macro
    values = {"DOF": spec.macros["DOF"], "N_Q": nq, "N_WRENCH": nw, **spec.macros}
    lines = ["/* prbcas: this model's sizes and the settings of its equilibrium solve (compile-time constants). */",
             f"#ifndef {m}_DOF"]
    lines += [f"#define {m}_{k} {int(v)}" for k, v in values.items()]
    start = ", ".join(repr(float(x)) for x in spec.start)
    lines += [f"#define {m}_Q0 {{{start}}}",
              f"#define {m}_NEWTON_MAX_ITER {NEWTON_MAX_ITER}",
              f"#define {m}_NEWTON_TOL {NEWTON_RTOL * float(spec.stiffness_scale)!r}",
              f"#define {m}_SOLVE_SZ_W {solve_work_size(spec, fns)}",
              "#endif", ""]
    return "\n".join(lines) + "\n"


def solve_work_size(spec: CSolve, fns: dict) -> int:
    """Reals of the ``work`` array of the solve: r, H, step, trial, trial residual, start, saved q and
    CasADi's work."""
    nq = fns[spec.residual].size1_in(0)
    return nq * nq + 6 * nq + max(1, _work(fns)[3])


def header_declaration(spec: CSolve) -> str:
    """The solve's prototype for the header, with its contract."""
    m = spec.macro
    return (f"/* Newton solve of the equilibrium r(q, w) = 0 at wrench w[{m}_N_WRENCH]; q[{m}_N_Q]:\n"
            f" * start on entry ({m}_Q0 or the last solution), solution on return; work[{m}_SOLVE_SZ_W].\n"
            " * Newton from the start, else a continuation from the unloaded q0 along lam*w. Returns 0 (converged),\n"
            " * 1 (not reached), 2 (singular Jacobian), 3 (evaluation failed); *iterations: Newton steps. No\n"
            " * stability check. */\n"
            f"int {spec.solve_name}(const casadi_real* wrench, casadi_real* q, casadi_real* work, int* iterations);\n")


_TEMPLATE = r"""
/* prbcas: Newton solve of the equilibrium r(q, w) = K(q - q0) - J(q)^T w = 0 (see the header). */
typedef int (*@S@_fn)(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);

static int @S@_eval(@S@_fn f, const casadi_real* q, const casadi_real* wrench, casadi_real* out,
                    casadi_int* iw, casadi_real* cw) {
  const casadi_real* arg[@SZ_ARG@];
  casadi_real* res[@SZ_RES@];
  casadi_int i;
  for (i = 0; i < @SZ_ARG@; ++i) arg[i] = 0;
  for (i = 0; i < @SZ_RES@; ++i) res[i] = 0;
  arg[0] = q;
  arg[1] = wrench;
  res[0] = out;
  return f(arg, res, iw, cw, 0);
}

static casadi_real @S@_sumsq(const casadi_real* r) {
  casadi_real s = 0;
  casadi_int i;
  for (i = 0; i < @NQ@; ++i) s += r[i] * r[i];
  return s;
}

static casadi_real @S@_maxabs(const casadi_real* r) {
  casadi_real s = 0;
  casadi_int i;
  for (i = 0; i < @NQ@; ++i) s = fabs(r[i]) > s ? fabs(r[i]) : s;
  return s;
}

/* Solve H x = b in place (H column-major, overwritten; b becomes x); 1 if singular. */
static int @S@_lu_solve(casadi_real* H, casadi_real* b) {
  casadi_int i, j, k, p;
  casadi_real t, big = 0;
  for (i = 0; i < @NQ@ * @NQ@; ++i) big = fabs(H[i]) > big ? fabs(H[i]) : big;
  for (k = 0; k < @NQ@; ++k) {
    p = k;
    for (i = k + 1; i < @NQ@; ++i) if (fabs(H[i + k * @NQ@]) > fabs(H[p + k * @NQ@])) p = i;
    if (!(fabs(H[p + k * @NQ@]) > 1e-14 * big)) return 1;
    if (p != k) {
      for (j = 0; j < @NQ@; ++j) {
        t = H[k + j * @NQ@]; H[k + j * @NQ@] = H[p + j * @NQ@]; H[p + j * @NQ@] = t;
      }
      t = b[k]; b[k] = b[p]; b[p] = t;
    }
    for (i = k + 1; i < @NQ@; ++i) {
      t = H[i + k * @NQ@] / H[k + k * @NQ@];
      for (j = k + 1; j < @NQ@; ++j) H[i + j * @NQ@] -= t * H[k + j * @NQ@];
      b[i] -= t * b[k];
    }
  }
  for (k = @NQ@ - 1; k >= 0; --k) {
    t = b[k];
    for (j = k + 1; j < @NQ@; ++j) t -= H[k + j * @NQ@] * b[j];
    b[k] = t / H[k + k * @NQ@];
  }
  return 0;
}

/* Damped Newton from q at wrench w; status as the solve's; *count += the steps taken. */
static int @S@_newton(const casadi_real* wrench, casadi_real* q, casadi_real* work, int* count) {
  casadi_real *r = work, *H = r + @NQ@, *dq = H + @NQ@ * @NQ@, *trial = dq + @NQ@, *rt = trial + @NQ@;
  casadi_real *cw = rt + 3 * @NQ@;
  casadi_int iw[@SZ_IW@];
  casadi_int i;
  casadi_real f0, ft, t, big;
  int it;
  if (@S@_eval(@RES@, q, wrench, r, iw, cw)) return 3;
  for (it = 0; ; ++it) {
    if (@S@_maxabs(r) <= @M@_NEWTON_TOL * (1 + @S@_maxabs(q))) return 0;
    if (it >= @M@_NEWTON_MAX_ITER) return 1;
    if (@S@_eval(@JAC@, q, wrench, H, iw, cw)) return 3;
    for (i = 0; i < @NQ@; ++i) dq[i] = -r[i];
    if (@S@_lu_solve(H, dq)) return 2;
    big = @S@_maxabs(dq);
    t = big > @MAX_STEP@ ? @MAX_STEP@ / big : 1.0;
    f0 = @S@_sumsq(r);
    for (;;) {  /* backtracking: Armijo on |r|^2 along the Newton direction */
      for (i = 0; i < @NQ@; ++i) trial[i] = q[i] + t * dq[i];
      if (@S@_eval(@RES@, trial, wrench, rt, iw, cw)) return 3;
      ft = @S@_sumsq(rt);
      if (ft <= (1 - 1e-4 * t) * f0 || t < 1e-12) break;
      t *= 0.5;
    }
    if (!(ft < f0)) return 1;  /* stalled */
    for (i = 0; i < @NQ@; ++i) { q[i] = trial[i]; r[i] = rt[i]; }
    ++*count;
  }
}

CASADI_SYMBOL_EXPORT int @SOLVE@(const casadi_real* wrench, casadi_real* q, casadi_real* work, int* iterations) {
  static const casadi_real q0[@NQ@] = @M@_Q0;
  casadi_real *start = work + 4 * @NQ@ + @NQ@ * @NQ@, *saved = start + @NQ@;
  casadi_real wl[@NW@], lam = 0, dl = @RAMP_FIRST@, next;
  casadi_int i;
  int count = 0, status, steps = 0;
  for (i = 0; i < @NQ@; ++i) start[i] = q[i];
  status = @S@_newton(wrench, q, work, &count);
  if (status != 0 && status != 3) {  /* continuation from q0 along lam*w, lam: 0 -> 1, adaptive steps */
    for (i = 0; i < @NQ@; ++i) q[i] = q0[i];
    status = 0;
    while (lam < 1 && status == 0) {
      next = lam + dl > 1 ? 1 : lam + dl;
      for (i = 0; i < @NW@; ++i) wl[i] = next * wrench[i];
      for (i = 0; i < @NQ@; ++i) saved[i] = q[i];
      status = @S@_newton(wl, q, work, &count);
      if (status == 0) {
        lam = next;
        dl *= @RAMP_GROW@;
      } else if (status != 3) {
        for (i = 0; i < @NQ@; ++i) q[i] = saved[i];
        dl *= 0.5;
        status = dl < @RAMP_MIN@ ? 1 : 0;
      }
      if (++steps > @RAMP_MAX_STEPS@ && lam < 1) status = 1;
    }
  }
  if (iterations) *iterations = count;
  return status;
}
"""


def solve_source(spec: CSolve, fns: dict) -> str:
    """The C code of the solve, to append to the generated file (``fns`` includes :func:`solve_functions`)."""
    sz_arg, sz_res, sz_iw, _ = _work(fns)
    subs = {"@S@": spec.solve_name, "@SOLVE@": spec.solve_name, "@M@": spec.macro, "@RES@": spec.residual,
            "@JAC@": spec.jacobian_name, "@NQ@": str(fns[spec.residual].size1_in(0)),
            "@SZ_ARG@": str(max(2, sz_arg)), "@SZ_RES@": str(max(1, sz_res)), "@SZ_IW@": str(max(1, sz_iw)),
            "@MAX_STEP@": repr(NEWTON_MAX_STEP), "@NW@": str(fns[spec.residual].size1_in(1)),
            "@RAMP_FIRST@": repr(RAMP_FIRST), "@RAMP_GROW@": repr(RAMP_GROW), "@RAMP_MIN@": repr(RAMP_MIN),
            "@RAMP_MAX_STEPS@": str(RAMP_MAX_STEPS)}
    text = _TEMPLATE
    for key, value in subs.items():
        text = text.replace(key, value)
    return text


_DEFINITION = re.compile(r"^(?:static |CASADI_SYMBOL_EXPORT )[^;{}\n]*\(([^()\n]*)\) \{\n", re.M)
_DECLARATION = re.compile(r"^\s+(?:const\s+)?(?:casadi_real|casadi_int|int|double)\b[^;{}]*;\s*$")


def mark_unused_parameters(c_text: str) -> str:
    """``c_text`` with ``(void)name;`` after the declarations of each function whose parameter ``name``
    the body does not use (a function ends at the first ``}`` in column 0, as CasADi writes them)."""
    out, pos = [], 0
    for match in _DEFINITION.finditer(c_text):
        end = c_text.find("\n}", match.end() - 1)
        if end < 0:
            continue
        body = c_text[match.end():end + 1]
        names = [p.strip().split()[-1].lstrip("*") for p in match.group(1).split(",") if p.strip() not in ("", "void")]
        unused = [n for n in names if not re.search(rf"\b{re.escape(n)}\b", body)]
        if not unused:
            continue
        lines = body.split("\n")
        k = 0
        while k < len(lines) and _DECLARATION.match(lines[k]):
            k += 1
        lines.insert(k, "  " + " ".join(f"(void){n};" for n in unused))
        out.append(c_text[pos:match.end()])
        out.append("\n".join(lines))
        pos = end + 1
    out.append(c_text[pos:])
    return "".join(out)
