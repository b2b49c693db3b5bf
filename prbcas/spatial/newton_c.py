"""The rod's block Newton (:mod:`prbcas.spatial.newton`) as one compiled C function per load.

:class:`prbcas.spatial.newton.BlockNewton` spends most of a sweep in CasADi's virtual machine (G and
the Jacobian's nonzeros) and in NumPy calls on small arrays (the batched inverse, the recursion
along the rod). Here the same iteration is one C function around CasADi-generated scalar (SX) code of
G(z; w) and of the nonzeros of ∂G/∂z, compiled once and kept in the cache of
:mod:`prbcas.planar.compiled` (found by a recipe, no code generated on later runs):

* the nonzeros are scattered into the blocks M_k = [A_k | E_k | P_k] (the same index map as
  BlockNewton's); each A_k is factorised by Gaussian elimination with partial pivoting, applied to
  its 10 right-hand columns in the same pass (V_k, Q_k = A_k⁻¹ [E_k P_k]); the β recursion and the
  3 × 3 tip solve follow, as in :meth:`BlockNewton.factorise`;
* a step solves u_k = −A_k⁻¹ g_k from the factors, runs the α recursion α_k = u_k,end − V_k,end α_{k−1}
  and sets Δ_k = u_k − V_k (α_{k−1} + β_{k−1} t) − Q_k t (:meth:`BlockNewton.apply`);
* the iteration is :meth:`BlockNewton.solve` line by line: the kept (chord) factorisation while each
  step reduces ‖G‖∞ by ``chord_rate``, else a fresh Jacobian at the current iterate and the step redone;
  the stops ‖G‖∞ <= abstol, ‖Δ‖∞ <= abstol_step, ``max_iter`` steps; a zero pivot ends it, as
  NumPy's LinAlgError does there.

The factorisation is that of BlockNewton up to round-off (LU solves instead of an explicit inverse),
so the converged answers agree to round-off and the iteration takes the same path except where a
chord test sits at round-off from its threshold. The library also holds the tip of
:meth:`RodCollocation.resolution_gap` (the same quadrature, as SX), so the a-posteriori check costs no
NumPy work either.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
from pathlib import Path

import casadi as ca
import numpy as np

from ..planar.compiled import compile_functions, compiler, recipe_library, verified
from . import collocation as collocation_module
from . import rotations as rotations_module
from .collocation import N_STATE
from .newton import BlockNewton
from .rotations import quat_to_matrix

#: Prefix of the rod's Newton library in the cache (:mod:`prbcas.planar.compiled`).
LIBRARY = "prbcas_rod_newton"

_DRIVER = r"""
/* ---- the rod's block Newton of prbcas.spatial.newton_c ---- */
#pragma GCC optimize("O3")
#define RN_N %(n)d
#define RN_B %(B)d
#define RN_K %(K)d
#define RN_C (RN_B + 10)
#define RN_NNZ %(nnz)d
#define RN_MAXIT %(max_iter)d
#define RN_ABSTOL %(abstol)s
#define RN_ABSTOL_STEP %(abstol_step)s
#define RN_RATE %(rate)s
static const int rn_target[RN_NNZ] = {%(target)s};
static const int rn_order[RN_B] = {%(order)s}, rn_inv[RN_B] = {%(inverse)s};
typedef struct {
  const casadi_real* arg[%(sz_arg)d]; casadi_real* res[%(sz_res)d]; casadi_int iw[%(sz_iw)d]; casadi_real w[%(sz_w)d];
  casadi_real nz[RN_NNZ], g[RN_N], gn[RN_N], zn[RN_N], d[RN_N];
} rn_work;

static void rn_eval(int (*f)(const casadi_real**, casadi_real**, casadi_int*, casadi_real*, int), rn_work* k,
                    const casadi_real* a0, const casadi_real* a1, casadi_real* r0) {
  k->arg[0] = a0; k->arg[1] = a1; k->res[0] = r0;
  f(k->arg, k->res, k->iw, k->w, 0);
}
/* max|x| if every entry is finite, else INFINITY (BlockNewton's residual norm) */
static casadi_real rn_norm(const casadi_real* x, int n) {
  casadi_real s = 0, m = 0; int i;
  for (i = 0; i < n; ++i) { casadi_real a = fabs(x[i]); s += a; if (a > m) m = a; }
  return (s == s && s < INFINITY) ? m : INFINITY;
}
/* max|x| with NaN propagated (NumPy's max) */
static casadi_real rn_maxabs(const casadi_real* x, int n) {
  casadi_real m = 0; int i;
  for (i = 0; i < n; ++i) { casadi_real a = fabs(x[i]); if (a != a) return a; if (a > m) m = a; }
  return m;
}
/* LU with partial pivoting of A_k (the first RN_B columns of the RN_B x RN_C block, rows and unknowns in
   the order rn_order), applied to all RN_C columns, each update over the nonzeros of the pivot row only;
   then back substitution of the 10 right-hand columns. The factors' nonzero pattern goes to ix for the
   solves: ix[0..B] the offsets of the strict upper part's rows (columns listed from ix + B + 1), then the
   strict lower part's rows in order, each list after its count. 0 on a zero pivot. */
#define RN_IX (RN_B * RN_B + 2 * RN_B + 2)
static int rn_lu(casadi_real* M, int* piv, int* ix) {
  int i, j, c, p, n, e, idx[RN_B], *up = ix + RN_B + 1, nu = 0, *lo;
  for (j = 0; j < RN_B; ++j) {
    casadi_real best = fabs(M[j * RN_C + j]), pj;
    const casadi_real* rj;
    p = j;
    for (i = j + 1; i < RN_B; ++i) if (fabs(M[i * RN_C + j]) > best) { best = fabs(M[i * RN_C + j]); p = i; }
    piv[j] = p;
    if (M[p * RN_C + j] == 0) return 0;
    if (p != j) for (c = 0; c < RN_B; ++c) { casadi_real t = M[j * RN_C + c]; M[j * RN_C + c] = M[p * RN_C + c];
                                             M[p * RN_C + c] = t; }
    rj = M + j * RN_C; pj = rj[j];
    for (n = 0, c = j + 1; c < RN_B; ++c) if (rj[c] != 0) idx[n++] = c;
    ix[j] = nu;
    for (e = 0; e < n; ++e) up[nu++] = idx[e];
    for (i = j + 1; i < RN_B; ++i) {
      casadi_real* ri = M + i * RN_C;
      casadi_real l = ri[j] / pj;
      ri[j] = l;
      if (l != 0) for (e = 0; e < n; ++e) ri[idx[e]] -= l * rj[idx[e]];
    }
  }
  ix[RN_B] = nu;
  lo = up + nu;
  for (i = 0; i < RN_B; ++i) {
    int at = 0, *list = lo++;
    for (j = 0; j < i; ++j) if (M[i * RN_C + j] != 0) lo[at++] = j;
    *list = at; lo += at;
  }
  return 1;
}
/* x = A_k^{-1} b from the factors (over their nonzeros; b and x in the order rn_order) */
static void rn_lu_solve(const casadi_real* M, const int* piv, const int* ix, casadi_real* x) {
  int i, e, m;
  const int *up = ix + RN_B + 1, *lo = up + ix[RN_B];
  for (i = 0; i < RN_B; ++i) { casadi_real t = x[i]; x[i] = x[piv[i]]; x[piv[i]] = t; }
  for (i = 0; i < RN_B; ++i) {
    casadi_real s = x[i];
    const casadi_real* r = M + i * RN_C;
    for (m = *lo++, e = 0; e < m; ++e, ++lo) s -= r[*lo] * x[*lo];
    x[i] = s;
  }
  for (i = RN_B - 1; i >= 0; --i) {
    casadi_real s = x[i];
    const casadi_real* r = M + i * RN_C;
    for (e = ix[i]; e < ix[i + 1]; ++e) s -= r[up[e]] * x[up[e]];
    x[i] = s / r[i];
  }
}
#define RN_EP(k, r, c) (fac[((k) * RN_B + (r)) * RN_C + RN_B + (c)])
#define RN_BT (RN_K * RN_B * RN_C)
/* y = -(E_k x7 + P_k x3) for the block's right-hand columns [E_k P_k] (kept beside its factors) */
static void rn_rhs(const casadi_real* fac, int b, const casadi_real* x7, const casadi_real* x3, casadi_real* y) {
  int r, c;
  for (r = 0; r < RN_B; ++r) {
    casadi_real s = 0;
    for (c = 0; c < 7; ++c) s -= RN_EP(b, r, c) * x7[c];
    if (x3) for (c = 0; c < 3; ++c) s -= RN_EP(b, r, 7 + c) * x3[c];
    y[r] = s;
  }
}
/* The factorisation of BlockNewton.factorise at (z, w), into fac: the blocks (LU of A_k in the first RN_B
   columns, [E_k P_k] in the last 10), then b_k = A_k^{-1}(-P_k - E_k beta_{k-1}) (K x B x 3, rows in
   rn_order; beta_k its end rows, so that e_k = alpha_k + beta_k t), then (I - beta_{K-1,p})^{-1} (3 x 3). */
static int rn_factorise(rn_work* k, const casadi_real* z, const casadi_real* w, casadi_real* fac, int* piv, int* ix) {
  int i, b, r, c;
  casadi_real *bt = fac + RN_BT, *tip = bt + RN_K * RN_B * 3, beta[21], x[RN_B], a[9], det;
  rn_eval(prbcas_rod_jac, k, z, w, k->nz);
  for (i = 0; i < RN_BT; ++i) fac[i] = 0;
  for (i = 0; i < RN_NNZ; ++i) fac[rn_target[i]] = k->nz[i];
  for (i = 0; i < 21; ++i) beta[i] = 0;
  for (b = 0; b < RN_K; ++b) {
    if (!rn_lu(fac + b * RN_B * RN_C, piv + b * RN_B, ix + b * RN_IX)) return 0;
    for (c = 0; c < 3; ++c) {
      casadi_real bc[7], unit[3] = {0, 0, 0};
      unit[c] = 1;
      for (r = 0; r < 7; ++r) bc[r] = beta[r * 3 + c];
      rn_rhs(fac, b, bc, unit, x);
      rn_lu_solve(fac + b * RN_B * RN_C, piv + b * RN_B, ix + b * RN_IX, x);
      for (r = 0; r < RN_B; ++r) bt[(b * RN_B + r) * 3 + c] = x[r];
    }
    for (r = 0; r < 7; ++r) for (c = 0; c < 3; ++c) beta[r * 3 + c] = bt[(b * RN_B + rn_inv[RN_B - 7 + r]) * 3 + c];
  }
  for (r = 0; r < 3; ++r) for (c = 0; c < 3; ++c) a[r * 3 + c] = (r == c) - beta[(4 + r) * 3 + c];
  det = a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6]) + a[2] * (a[3] * a[7] - a[4] * a[6]);
  if (det == 0) return 0;
  tip[0] = (a[4] * a[8] - a[5] * a[7]) / det; tip[1] = (a[2] * a[7] - a[1] * a[8]) / det;
  tip[2] = (a[1] * a[5] - a[2] * a[4]) / det; tip[3] = (a[5] * a[6] - a[3] * a[8]) / det;
  tip[4] = (a[0] * a[8] - a[2] * a[6]) / det; tip[5] = (a[2] * a[3] - a[0] * a[5]) / det;
  tip[6] = (a[3] * a[7] - a[4] * a[6]) / det; tip[7] = (a[1] * a[6] - a[0] * a[7]) / det;
  tip[8] = (a[0] * a[4] - a[1] * a[3]) / det;
  return 1;
}
/* BlockNewton.apply: d solving J d = -g with the factors: a_k = A_k^{-1}(-g_k - E_k alpha_{k-1}),
   alpha_k its end rows, t = (I - beta_p)^{-1} alpha_{K-1,p}, d_k = a_k + b_k t */
static void rn_apply(const casadi_real* fac, const int* piv, const int* ix, const casadi_real* g, casadi_real* d) {
  const casadi_real *bt = fac + RN_BT, *tip = bt + RN_K * RN_B * 3;
  casadi_real alpha[7] = {0, 0, 0, 0, 0, 0, 0}, t[3], x[RN_K * RN_B];
  int b, i, r;
  for (b = 0; b < RN_K; ++b) {
    casadi_real* xb = x + b * RN_B;
    rn_rhs(fac, b, alpha, 0, xb);
    for (i = 0; i < RN_B; ++i) xb[i] -= g[b * RN_B + rn_order[i]];
    rn_lu_solve(fac + b * RN_B * RN_C, piv + b * RN_B, ix + b * RN_IX, xb);
    for (r = 0; r < 7; ++r) alpha[r] = xb[rn_inv[RN_B - 7 + r]];
  }
  for (r = 0; r < 3; ++r) t[r] = tip[r * 3] * alpha[4] + tip[r * 3 + 1] * alpha[5] + tip[r * 3 + 2] * alpha[6];
  for (b = 0; b < RN_K; ++b)
    for (r = 0; r < RN_B; ++r) {
      const casadi_real* br = bt + (b * RN_B + r) * 3;
      d[b * RN_B + rn_order[r]] = x[b * RN_B + r] + br[0] * t[0] + br[1] * t[1] + br[2] * t[2];
    }
}
/* BlockNewton.solve from z (in place) under w; fac, piv, have: the kept factorisation.
   out: steps, factorisations, ||G(z)||_inf (inf if not finite). */
CASADI_SYMBOL_EXPORT int prbcas_rod_solve(casadi_real* z, const casadi_real* w, casadi_real* fac, int* piv,
                                          int* have, casadi_real* out) {
  rn_work* k = (rn_work*) malloc(sizeof(rn_work));
  int steps = 0, facts = 0, fresh = 0, i;
  casadi_real r, rn;
  if (!k) return 1;
  rn_eval(prbcas_rod_G, k, z, w, k->g);
  r = rn_norm(k->g, RN_N);
  while (r < INFINITY && r > RN_ABSTOL && steps < RN_MAXIT) {
    if (!*have) {
      if (!rn_factorise(k, z, w, fac, piv, piv + RN_K * RN_B)) break;
      *have = 1; facts += 1; fresh = 1;
    }
    rn_apply(fac, piv, piv + RN_K * RN_B, k->g, k->d);
    for (i = 0; i < RN_N; ++i) k->zn[i] = z[i] + k->d[i];
    rn_eval(prbcas_rod_G, k, k->zn, w, k->gn);
    rn = rn_norm(k->gn, RN_N);
    if (!fresh && !(rn <= RN_RATE * r)) { *have = 0; continue; }
    steps += 1;
    for (i = 0; i < RN_N; ++i) { z[i] = k->zn[i]; k->g[i] = k->gn[i]; }
    r = rn; fresh = 0;
    if (rn_maxabs(k->d, RN_N) <= RN_ABSTOL_STEP) break;
  }
  out[0] = steps; out[1] = facts; out[2] = r;
  free(k);
  return 0;
}
/* G(z; w) and ||G||_inf (inf if not finite) */
CASADI_SYMBOL_EXPORT int prbcas_rod_residual(const casadi_real* z, const casadi_real* w, casadi_real* g,
                                             casadi_real* out) {
  rn_work* k = (rn_work*) malloc(sizeof(rn_work));
  if (!k) return 1;
  rn_eval(prbcas_rod_G, k, z, w, g);
  out[0] = rn_norm(g, RN_N);
  free(k);
  return 0;
}
/* the resolution gap: max |tip of the finer rule - p(S)| */
CASADI_SYMBOL_EXPORT int prbcas_rod_gap(const casadi_real* z, casadi_real* gap) {
  rn_work* k = (rn_work*) malloc(sizeof(rn_work));
  casadi_real tip[3];
  int i;
  if (!k) return 1;
  rn_eval(prbcas_rod_gap_tip, k, z, 0, tip);
  *gap = 0;
  for (i = 0; i < 3; ++i) { casadi_real a = fabs(tip[i] - z[RN_N - 3 + i]); *gap = (a > *gap || a != a) ? a : *gap; }
  free(k);
  return 0;
}
"""


def gap_tip_function(col) -> ca.Function:
    """z → the tip of :meth:`RodCollocation.resolution_gap`'s finer rule, as SX (the same sums)."""
    z = ca.SX.sym("z", col.n_unknowns)
    X = ca.reshape(z, N_STATE, -1)
    full = ca.horzcat(ca.DM(col.x_start), X)
    L, weights = col._gap_basis, col._gap_weights
    tip = ca.SX.zeros(3)
    for cols in col._gap_cols:
        for g in range(L.shape[0]):
            q = sum(L[g, r] * full[0:4, int(c)] for r, c in enumerate(cols))
            tip += weights[g] * quat_to_matrix(q)[:, 2]
    return ca.Function("prbcas_rod_gap_tip", [z, ca.SX.sym("w", 6)], [tip])


def _functions(engine: BlockNewton) -> list[ca.Function]:
    col = engine.col
    z, w, G = col.z_sym, col.w_sym, col.G_sym
    J = ca.jacobian(G, z)
    return [ca.Function("prbcas_rod_G", [z, w], [G]), ca.Function("prbcas_rod_jac", [z, w], [J.nz[:]]),
            gap_tip_function(col)]


def elimination_order(B: int) -> np.ndarray:
    """The order of a block's rows and unknowns in the elimination: the interval's end state (its
    continuity rows, an identity in it), the positions at the collocation points (their rows' own block
    is constant, (C ⊗ I3)/h), then the quaternions: a third less fill than the natural order."""
    d = B // N_STATE - 1
    return np.concatenate([np.arange(B - N_STATE, B), [N_STATE * j + 4 + i for j in range(d) for i in range(3)],
                           [N_STATE * j + i for j in range(d) for i in range(4)]]).astype(int)


def permuted_target(engine: BlockNewton, order: np.ndarray) -> np.ndarray:
    """BlockNewton's map of the Jacobian's nonzeros into the blocks, with rows and unknowns in ``order``."""
    B, C = engine.B, engine.B + N_STATE + 3
    inverse = np.argsort(order)
    block_row, col = np.divmod(engine._target, C)
    k, row = np.divmod(block_row, B)
    col = np.where(col < B, inverse[np.minimum(col, B - 1)], col)
    return (k * B + inverse[row]) * C + col


def _driver(engine: BlockNewton, functions) -> str:
    size = {key: max(int(getattr(f, f"sz_{key}")()) for f in functions) + 1 for key in ("arg", "res", "iw", "w")}
    order = elimination_order(engine.B)
    text = lambda a: ",".join(str(int(v)) for v in a)  # noqa: E731
    return _DRIVER % dict(n=engine.col.n_unknowns, B=engine.B, K=engine.K, nnz=engine._target.size,
                          max_iter=engine.max_iter, abstol=repr(float(engine.abstol)),
                          abstol_step=repr(float(engine.abstol_step)), rate=repr(float(engine.chord_rate)),
                          target=text(permuted_target(engine, order)), order=text(order),
                          inverse=text(np.argsort(order)), sz_arg=size["arg"], sz_res=size["res"], sz_iw=size["iw"],
                          sz_w=size["w"])


def recipe(engine: BlockNewton) -> str:
    """A digest of everything the library is built from: this module's and the transcription's code,
    CasADi's version, the engine's tolerances, and the collocation's data (mesh, length, stiffness and
    curvature at the collocation points, base state)."""
    col = engine.col
    h = hashlib.sha256(ca.__version__.encode())
    for module in (__file__, collocation_module.__file__, rotations_module.__file__):
        h.update(Path(module).read_bytes())
    h.update(repr((engine.abstol, engine.abstol_step, engine.max_iter, engine.chord_rate, col.mesh.intervals,
                   col.mesh.degree, float(col.rod.length))).encode())
    s = ((np.arange(col.mesh.intervals)[:, None] + col.tau[None, :]) * col.h).ravel()
    for a in (col.rod.stiffness(s), col.rod.curvature(s), col.x_start, engine._target):
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    return h.hexdigest()[:32]


class CompiledBlockNewton(BlockNewton):
    """:class:`BlockNewton` with :meth:`solve` and :meth:`residual` in the compiled library.

    Build it with :func:`compiled_block_newton`, which returns None where no library can be had.
    """

    def __init__(self, base: BlockNewton, library: Path):  # noqa: D107 - takes over base's Functions
        self.__dict__.update(base.__dict__)
        self.library = library
        col = base.col
        lib = ctypes.CDLL(str(library))
        self._solve_c, self._residual_c, self._gap_c = lib.prbcas_rod_solve, lib.prbcas_rod_residual, lib.prbcas_rod_gap
        for fn, n_args in ((self._solve_c, 6), (self._residual_c, 4), (self._gap_c, 2)):
            fn.restype = ctypes.c_int
            fn.argtypes = [ctypes.c_void_p] * n_args
        n = col.n_unknowns
        self._n_fac = self.K * self.B * (self.B + 10) + self.K * self.B * 3 + 9
        self._zc, self._wc, self._gc, self._out = np.zeros(n), np.zeros(6), np.zeros(n), np.zeros(4)
        self._ptr = [a.ctypes.data for a in (self._zc, self._wc, self._gc, self._out)]
        self._scratch = self._memory()

    def _memory(self) -> tuple:
        B, K = self.B, self.K  # pivots, then the factors' patterns (B² + 2B + 2 per block)
        fac, piv, have = np.zeros(self._n_fac), np.zeros(K * (B + B * B + 2 * B + 2), dtype=np.intc), np.zeros(1, np.intc)
        return fac, piv, have, (fac.ctypes.data, piv.ctypes.data, have.ctypes.data)

    def residual(self, z, w) -> np.ndarray:
        """G(z; w) (a view, overwritten by the next call)."""
        self.evaluate(z, w)
        return self._gc

    def evaluate(self, z, w) -> float:
        """‖G(z; w)‖∞, inf where not finite (G itself in :meth:`residual`'s array)."""
        self._zc[:], self._wc[:] = z, w
        if self._residual_c(*self._ptr) != 0:
            raise MemoryError("the rod's Newton library could not allocate its work arrays")
        return float(self._out[0])

    def resolution_gap(self, z) -> float:
        """:meth:`RodCollocation.resolution_gap` of one solution ``z``, compiled (the same sums)."""
        self._zc[:] = z
        if self._gap_c(self._ptr[0], self._ptr[3]) != 0:
            raise MemoryError("the rod's Newton library could not allocate its work arrays")
        return float(self._out[0])

    def solve(self, z0, w, memo: dict | None = None):
        """:meth:`BlockNewton.solve` in C: (z, iterations, factorisations); the kept factorisation
        lives in ``memo`` (under its own key)."""
        if memo is None:
            mem = self._scratch
            mem[2][0] = 0
        else:
            mem = memo.get("compiled")
            if mem is None:
                mem = memo["compiled"] = self._memory()
        z = np.array(z0, dtype=float)
        self._wc[:] = w
        if self._solve_c(z.ctypes.data, self._ptr[1], *mem[3], self._ptr[3]) != 0:
            raise MemoryError("the rod's Newton library could not allocate its work arrays")
        self.last_residual = float(self._out[2])
        return z, int(self._out[0]), int(self._out[1])


def compiled_block_newton(engine: BlockNewton, build: bool):
    """The :class:`CompiledBlockNewton` of ``engine`` from the cached library (by :func:`recipe`, no code
    generated) or, with ``build`` and a C compiler, compiled now; None where neither can be had (the
    caller keeps ``engine``)."""
    key = recipe(engine)
    target = recipe_library(LIBRARY, key)
    if target is None:
        if not build or compiler() is None:
            return None
        functions = _functions(engine)
        target, ready = compile_functions(functions, LIBRARY, recipe=key, extra_source=_driver(engine, functions))
        if not ready or target is None:
            return None
    if not verified(target):
        return None
    try:
        return CompiledBlockNewton(engine, target)
    except OSError:
        return None


def compile_policy(compiled) -> bool | None:
    """``compiled`` (True, False or None) with ``PRBCAS_COMPILE`` (``1``/``0``) deciding a None."""
    if compiled is None:
        env = os.environ.get("PRBCAS_COMPILE", "").strip().lower()
        if env in ("1", "true", "yes", "on"):
            return True
        if env in ("0", "false", "no", "off"):
            return False
    return compiled
