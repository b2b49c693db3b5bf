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
from . import newton_c_source
from . import rotations as rotations_module
from .collocation import N_STATE
from .newton import BlockNewton
from .newton_c_source import DRIVER
from .rotations import quat_to_matrix

#: Prefix of the rod's Newton library in the cache (:mod:`prbcas.planar.compiled`).
LIBRARY = "prbcas_rod_newton"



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
    B, C = engine.B, engine.B + N_STATE + 3
    block_row, col = np.divmod(permuted_target(engine, order), C)
    k, row = np.divmod(block_row, B)
    rhs = np.unique(k[col >= B] * B * 10 + row[col >= B] * 10 + col[col >= B] - B)  # sorted by block, row
    at = np.searchsorted(rhs // (B * 10), np.arange(engine.K + 1))
    return DRIVER % dict(n=engine.col.n_unknowns, B=engine.B, K=engine.K, nnz=engine._target.size,
                          max_iter=engine.max_iter, abstol=repr(float(engine.abstol)),
                          abstol_step=repr(float(engine.abstol_step)), rate=repr(float(engine.chord_rate)),
                          target=text(permuted_target(engine, order)), order=text(order),
                          inverse=text(np.argsort(order)), rhs_at=text(at), n_rhs=max(rhs.size, 1),
                          rhs_rc=text(rhs % (B * 10)) or "0", sz_arg=size["arg"], sz_res=size["res"], sz_iw=size["iw"],
                          sz_w=size["w"])


def recipe(engine: BlockNewton) -> str:
    """A digest of everything the library is built from: this module's and the transcription's code,
    CasADi's version, the engine's tolerances, and the collocation's data (mesh, length, stiffness and
    curvature at the collocation points, base state)."""
    col = engine.col
    h = hashlib.sha256(ca.__version__.encode())
    for module in (__file__, newton_c_source.__file__, collocation_module.__file__, rotations_module.__file__):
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
        self._n_fac = self.K * self.B * (self.B + 10) + self.K * self.B * 3 + 9 + self.K * self.B * self.B
        self._zc, self._wc, self._gc, self._out = np.zeros(n), np.zeros(6), np.zeros(n), np.zeros(4)
        self._ptr = [a.ctypes.data for a in (self._zc, self._wc, self._gc, self._out)]
        self._scratch = self._memory()

    def _memory(self) -> tuple:
        B, K = self.B, self.K  # pivots, then the factors' patterns (B² + 2B + 2 per block)
        fac, have = np.zeros(self._n_fac), np.zeros(1, np.intc)
        piv = np.zeros(K * (B + B * B + 2 * B + 2), dtype=np.intc)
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
