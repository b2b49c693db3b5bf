"""The C source of the rod's compiled block Newton (:mod:`prbcas.spatial.newton_c`), one template.

Appended by :func:`prbcas.spatial.newton_c.compiled_block_newton` to the CasADi-generated code of G (``prbcas_rod_G``),
of the Jacobian's nonzeros (``prbcas_rod_jac``) and of the resolution gap's tip (``prbcas_rod_gap_tip``);
the ``%(name)s`` fields are the collocation's sizes, the engine's tolerances and the index maps of
:func:`prbcas.spatial.newton_c._driver`. Exports ``prbcas_rod_solve`` (:meth:`BlockNewton.solve`),
``prbcas_rod_residual`` and ``prbcas_rod_gap``.
"""

DRIVER = r"""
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
static const int rn_rhs_at[RN_K + 1] = {%(rhs_at)s}, rn_rhs_rc[%(n_rhs)d] = {%(rhs_rc)s};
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
/* The factors of a block packed in the order of their pattern ix: the diagonal of U, the strict upper
   part's nonzeros, then the strict lower part's (at most B² values), so that a solve streams through them */
static void rn_pack(const casadi_real* M, const int* ix, casadi_real* v) {
  const int *up = ix + RN_B + 1, *lo = up + ix[RN_B];
  casadi_real *uv = v + RN_B, *lv = uv + ix[RN_B];
  int i, e, m;
  for (i = 0; i < RN_B; ++i) v[i] = M[i * RN_C + i];
  for (i = 0; i < RN_B; ++i) for (e = ix[i]; e < ix[i + 1]; ++e) uv[e] = M[i * RN_C + up[e]];
  for (i = 0; i < RN_B; ++i) for (m = *lo++, e = 0; e < m; ++e, ++lo) *lv++ = M[i * RN_C + *lo];
}
/* x = A_k^{-1} x from the packed factors v (x in the order rn_order) */
static void rn_lu_solve(const casadi_real* v, const int* piv, const int* ix, casadi_real* x) {
  int i, e, m;
  const int *up = ix + RN_B + 1, *lo = up + ix[RN_B];
  const casadi_real *uv = v + RN_B, *lv = uv + ix[RN_B];
  for (i = 0; i < RN_B; ++i) { casadi_real t = x[i]; x[i] = x[piv[i]]; x[piv[i]] = t; }
  for (i = 0; i < RN_B; ++i) {
    casadi_real s = x[i];
    for (m = *lo++, e = 0; e < m; ++e, ++lo) s -= *lv++ * x[*lo];
    x[i] = s;
  }
  for (i = RN_B - 1; i >= 0; --i) {
    casadi_real s = x[i];
    for (e = ix[i]; e < ix[i + 1]; ++e) s -= uv[e] * x[up[e]];
    x[i] = s / v[i];
  }
}
#define RN_EP(k, r, c) (fac[((k) * RN_B + (r)) * RN_C + RN_B + (c)])
#define RN_BT (RN_K * RN_B * RN_C)
#define RN_VAL(b) (fac + RN_BT + RN_K * RN_B * 3 + 9 + (b) * RN_B * RN_B)
/* y = -(E_k x7 + P_k x3) for the block's right-hand columns [E_k P_k] (kept beside its factors), over their
   structural nonzeros (rn_rhs_at: block starts; rn_rhs_rc: row * 10 + column) */
static void rn_rhs(const casadi_real* fac, int b, const casadi_real* x7, const casadi_real* x3, casadi_real* y) {
  int e, r;
  const casadi_real* M = fac + b * RN_B * RN_C + RN_B;
  for (r = 0; r < RN_B; ++r) y[r] = 0;
  for (e = rn_rhs_at[b]; e < rn_rhs_at[b + 1]; ++e) {
    int row = rn_rhs_rc[e] / 10, c = rn_rhs_rc[e] %% 10;
    if (c < 7) y[row] -= M[row * RN_C + c] * x7[c];
    else if (x3) y[row] -= M[row * RN_C + c] * x3[c - 7];
  }
}
/* The factorisation of BlockNewton.factorise at (z, w), into fac: the blocks (LU of A_k in the first RN_B
   columns, [E_k P_k] in the last 10), then b_k = A_k^{-1}(-P_k - E_k beta_{k-1}) (K x B x 3, rows in
   rn_order; beta_k its end rows, so that e_k = alpha_k + beta_k t), then (I - beta_{K-1,p})^{-1} (3 x 3),
   then the packed factors (rn_pack, B² per block). */
static int rn_factorise(rn_work* k, const casadi_real* z, const casadi_real* w, casadi_real* fac, int* piv, int* ix) {
  int i, b, r, c;
  casadi_real *bt = fac + RN_BT, *tip = bt + RN_K * RN_B * 3, beta[21], x[RN_B], a[9], det;
  rn_eval(prbcas_rod_jac, k, z, w, k->nz);
  for (i = 0; i < RN_BT; ++i) fac[i] = 0;
  for (i = 0; i < RN_NNZ; ++i) fac[rn_target[i]] = k->nz[i];
  for (i = 0; i < 21; ++i) beta[i] = 0;
  for (b = 0; b < RN_K; ++b) {
    if (!rn_lu(fac + b * RN_B * RN_C, piv + b * RN_B, ix + b * RN_IX)) return 0;
    rn_pack(fac + b * RN_B * RN_C, ix + b * RN_IX, RN_VAL(b));
    for (c = 0; c < 3; ++c) {
      casadi_real bc[7], unit[3] = {0, 0, 0};
      unit[c] = 1;
      for (r = 0; r < 7; ++r) bc[r] = beta[r * 3 + c];
      rn_rhs(fac, b, bc, unit, x);
      rn_lu_solve(RN_VAL(b), piv + b * RN_B, ix + b * RN_IX, x);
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
    rn_lu_solve(RN_VAL(b), piv + b * RN_B, ix + b * RN_IX, xb);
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
  for (i = 0; i < RN_N; ++i) if (!(fabs(z[i]) < INFINITY)) r = INFINITY;  /* RodSolvers.residual's test */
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
