"""The batch Newton engine: many tip wrenches through one CasADi Function, no Python work per node.

The continuum equations are the stationarity conditions ∇Π_h(z; w) = 0 of the discrete energy of
:mod:`prbcas.planar.collocation` (Eq. 3/9 transcribed by direct collocation). The engine is built
from three parts:

* the equations (:mod:`prbcas.planar.newton_system`): ∇Π_h and its Hessian in the structured form
  ∇²Π_h = H0 + Bᵀ diag(c(z; w)) B read off the collocation's sparse operators (O(K) storage),
  checked against CasADi's automatic derivatives at a random point (used as they are if the
  structure does not hold);
* the iteration (:mod:`prbcas.planar.newton_graph`): CasADi's 'newton' rootfinder with its
  backtracking line search and a chord polish, written as MX, in ``mapaccum`` stages (3, 5, then the
  rest of ``max_iter``) whose body is an ``if_else`` switch, so finished loads cost nothing more;
* the load sweep (:meth:`NewtonEngine.sweep`): a ``mapaccum`` over B consecutive loads of the
  continuation order, each starting from a secant prediction along the previous two results; it
  returns z, the iteration count, the relative residual ‖∇Π_h(z; w)‖∞ / (EI/S + (|fx| + |fy|)·S + |m|)
  of every load (the structured gradient, which is checked against the collocation's own gradient
  Function when the engine is built; single-load solves are accepted on the collocation's gradient
  itself), and what the a-posteriori checks need: the compression max(−c) of
  :meth:`Collocation.unstable` and the gap of :meth:`Collocation.resolution_gap`, the same formulas,
  so no second pass over the solutions.

Two graphs of the same iteration are built. The virtual machine's uses sparse MX products and
CasADi's sparse ``ldl`` (fastest to interpret). The one compiled to C, where a compiler is found
(a shared library kept in a cache directory, :mod:`prbcas.planar.compiled`), writes the gradient,
the load coefficients, the assembly and an envelope LDLᵀ (:mod:`prbcas.planar.envelope_ldl`) out
as scalar SX code with common subexpressions merged; generic sparse-matrix loops cost most of the
compiled time otherwise. Where those scalar components exist, the compiled engine is instead a plain C
loop over the loads of a block around them (:mod:`prbcas.planar.newton_cloop`, the same iteration
without the graph's control flow; ``PRBCAS_ENGINE=graph`` keeps the compiled graph). Every
tolerance and budget comes from a :class:`prbcas.core.options.NewtonOptions` given to the engine.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import casadi as ca
import numpy as np

from ..core.options import NewtonOptions
from . import collocation as collocation_module
from . import (
    collocation_checks,
    collocation_loads,
    collocation_shape,
    envelope_ldl,
    lagrange,
    newton_cloop,
    newton_graph,
    newton_loads,
)
from . import compiled as compiled_module
from . import newton_system as newton_system_module
from .collocation import Collocation
from .compiled import compile_functions, load_compiled, recipe_library
from .newton_graph import build_newton, sweep_of
from .newton_system import components, newton_system

#: The modules whose code the engine's Functions are built from: part of the compiled recipe.
CODE_MODULES = (newton_graph, newton_system_module, envelope_ldl, collocation_module, lagrange, collocation_shape,
                collocation_checks, compiled_module, collocation_loads, newton_loads, newton_cloop)


class NewtonEngine:
    """Newton Functions of one collocation (one beam and mesh), built once and cached with it.

    Parameters
    ----------
    col : Collocation
    options : NewtonOptions
        Tolerances, iteration budget, predictor and block size, baked into the Functions built here
        (the engine is cached per options, :func:`prbcas.planar.solvers.solvers_for`).

    Attributes
    ----------
    system : prbcas.planar.newton_system.NewtonSystem
        The builders of the equations (:func:`prbcas.planar.newton_system.newton_system`).
    structured : bool
        Whether the structured Hessian (:mod:`prbcas.planar.newton_system`) is used; False means CasADi's AD Hessian.
    compiled_path : pathlib.Path or None
        The shared library in use once :meth:`use_compiled` succeeded.
    """

    def __init__(self, col: Collocation, options: NewtonOptions | None = None):
        options = options or NewtonOptions()
        self.col, self.options = col, options
        self.block_sizes = tuple(2**i for i in range(int(np.log2(options.block)) + 1))
        S = col.beam.length
        self.g_scale = col.EI_scale / S
        self.system = newton_system(col, self.g_scale)
        self.structured = self.system.structured
        # The virtual machine's graph: sparse MX products (fast to interpret); the compiled one is
        # built on first use (:meth:`use_compiled`), with scalar SX code inside.
        self._vm = self._build(ca.MX)
        self._blocks = dict(self._vm)
        self._for_c: dict | None = None
        self._recipe_digest: str | None = None
        self.compiled_path: Path | None = None
        self._loop: newton_cloop.LoopSweep | None = None  # the compiled C loop, when in use
        self._buffers: dict = {}  # per Function: its CasADi buffer and NumPy arrays (see _evaluate)

    # -- the Newton Functions -----------------------------------------------------------------
    def components(self, inner=ca.SX) -> dict[str, ca.Function]:
        """The Functions the Newton iteration is built from, with symbols of type ``inner``
        (:func:`prbcas.planar.newton_system.components`)."""
        return components(self.system, self.col.n_unknowns, inner, self.col.n_params)

    def _build(self, inner) -> dict:
        """The Newton Functions, {1: one load, "sweep1": one load of a sweep}, on the
        :meth:`components` of symbol type ``inner`` (:func:`prbcas.planar.newton_graph.build_newton`)."""
        return build_newton(self.components(inner), self.col, self.options)

    def _sweep_block(self, size: int) -> ca.Function:
        """The sweep Function over ``size`` loads (a power of two), built on first use."""
        f = self._blocks.get(size)
        if f is None:
            f = self._vm.get(size) or sweep_of(self._vm["sweep1"], size)
            self._vm[size] = self._blocks[size] = f
        return f

    # -- evaluation ----------------------------------------------------------------------------
    def solve(self, z0: np.ndarray, w: np.ndarray):
        """One load from guess ``z0``: (z, iterations, relative residual)."""
        if self._loop is not None:  # a sweep of one load without history starts from z0 itself
            w = np.asarray(w, dtype=float).ravel()
            Z, It, R, _, _ = self._loop.sweep(z0, z0, w, w, w[None, :])
            return Z[0], int(It[0]), float(R[0])
        z, it, res, _, _ = self._blocks[1](z0, w)
        return z.full().ravel(), int(it), float(res)

    def sweep(self, z0: np.ndarray, W: np.ndarray, history=None):
        """Consecutive loads W (B×3), each from a secant prediction along the previous two results.

        Parameters
        ----------
        z0 : ndarray (n,)
            Solution of the load before W[0] (or the unloaded shape).
        W : ndarray (B×3), B <= ``options.block``
        history : (w0, z_prev, w_prev), optional
            The wrench solved by ``z0`` and the solved load before it (z, w): with them the first
            load of W is predicted too. Without, the first load starts from ``z0`` itself.

        Returns
        -------
        Z (B×n), iterations (B,), residual (B,), compression (B,), gap (B,)
            The last two are what :meth:`Collocation.unstable` and :meth:`Collocation.resolution_gap`
            would compute from Z and W (same formulas, evaluated in the graph: no second pass).
        """
        B = W.shape[0]
        block = self.options.block
        size = next(b for b in self.block_sizes if b >= B) if B <= block else block
        if B > size:
            raise ValueError(f"a sweep takes at most {block} loads, got {B}")
        Wp = W if B == size else np.vstack([W, np.repeat(W[-1:], size - B, axis=0)])
        if history is None:
            w0, z_prev, w_prev = W[0], z0, W[0]
        else:
            w0, z_prev, w_prev = history
        if self._loop is not None:
            return self._loop.sweep(z0, z_prev, w0, w_prev, W)
        f = self._sweep_block(size) if size > 1 else self._sweep_single()
        Z, _, _, _, It, R, C, G = self._evaluate(f, (z0, z_prev, w0, w_prev, Wp.T))
        n = self.col.n_unknowns
        return Z.reshape(size, n)[:B], It[:B].astype(int), R[:B], C[:B], G[:B]

    def _evaluate(self, f: ca.Function, inputs) -> list[np.ndarray]:
        """Outputs of ``f`` as flat NumPy arrays (column-major), through a CasADi function buffer.

        The buffer reads and writes NumPy arrays kept per Function, so no DM is built for the inputs
        or the outputs (about a fifth of a sweep's time in the VM).
        """
        entry = self._buffers.get(id(f))
        if entry is None or entry[0] is not f:
            dense = all(f.sparsity_in(i).is_dense() for i in range(f.n_in())) and all(
                f.sparsity_out(i).is_dense() for i in range(f.n_out()))
            if not dense:
                return [np.asarray(ca.DM(v).full()).ravel(order="F") for v in f(*inputs)]
            buf, run = f.buffer()
            ins = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
            outs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
            for i, a in enumerate(ins):
                buf.set_arg(i, memoryview(a))
            for i, o in enumerate(outs):
                buf.set_res(i, memoryview(o))
            entry = self._buffers[id(f)] = (f, buf, run, ins, outs)
        _, _, run, ins, outs = entry
        for a, x in zip(ins, inputs):
            a[:] = np.ravel(np.asarray(x, dtype=float), order="F")
        run()
        return [o.copy() for o in outs]

    def _sweep_single(self):
        return self._blocks["sweep1"]

    # -- compilation ---------------------------------------------------------------------------
    def use_compiled(self, build: bool = True) -> bool:
        """Switch to the compiled Functions: load them from the cache, or (``build``) compile them.

        Where it applies (:func:`prbcas.planar.newton_cloop.applicable`) the compiled engine is the C
        loop of :mod:`prbcas.planar.newton_cloop`; ``PRBCAS_ENGINE=graph`` selects the compiled MX
        graph instead (the engine before the loop, kept for comparison).

        Returns True when the compiled engine is in use; False (and the virtual machine stays in
        use) when no compiler is found, ``build`` is False and no library of this engine's recipe
        (:meth:`_recipe`) is cached, or compiling or loading fails (:mod:`prbcas.planar.compiled`).
        """
        want_loop = newton_cloop.applicable(self) and os.environ.get("PRBCAS_ENGINE", "").strip().lower() != "graph"
        if self.compiled_path is not None and (self._loop is not None) == want_loop:
            return True
        self.use_vm()
        if want_loop:  # the C loop over the loads of a block (newton_cloop); else the compiled graph
            loop = newton_cloop.load_loop(self, build)
            if loop is not None:
                self._loop, self.compiled_path = loop, loop.library
                return True
            if build:  # it could not be built (reported once): no second attempt with the graph
                return False
        recipe = self._recipe()
        target = recipe_library("prbcas_engine", recipe)  # built before: no code generated at all
        if target is None:
            if not build:
                return False
            if self._for_c is None:
                # Scalar gradient and Hessian where their SX graphs stay small; the library holds
                # every sweep size.
                small = self.structured and self.col.n_unknowns <= self.col.DENSE_LIMIT
                graph = self._build(ca.SX) if small else {key: self._vm[key] for key in (1, "sweep1")}
                for b in self.block_sizes[1:]:
                    graph[b] = sweep_of(graph["sweep1"], b)
                self._for_c = graph
            target, ready = compile_functions(list(self._for_c.values()), "prbcas_engine", recipe=recipe)
            if not ready:
                return False
        names = {1: "prbcas_newton_solve", "sweep1": "prbcas_newton_sweep_step",
                 **{b: f"prbcas_newton_sweep{b}" for b in self.block_sizes[1:]}}
        blocks = load_compiled(names, target)
        if blocks is None:
            return False
        self._blocks = blocks
        self.compiled_path = target
        return True

    def _recipe(self) -> str:
        """A digest of everything the compiled Functions are built from: the code of this
        module and of :data:`CODE_MODULES`, CasADi's version, the options, and the collocation's data (operators,
        weights, stiffness and curvature at the Gauss points). Equal recipes give equal C code.
        Computed once per engine (about 0.6 ms)."""
        if self._recipe_digest is None:
            self._recipe_digest = self._digest()
        return self._recipe_digest

    def _digest(self) -> str:
        col = self.col
        h = hashlib.sha256(ca.__version__.encode())
        for module in (__file__, *(m.__file__ for m in CODE_MODULES)):
            h.update(Path(module).read_bytes())
        h.update(repr((self.options, self.block_sizes, self.structured, col.n_unknowns, col.DENSE_LIMIT,
                       col.beam.length, col.EI_scale)).encode())
        for op in (col.theta_operator, col.dtheta_operator, col.check_operator):
            h.update(np.asarray(op.nonzeros()).tobytes())
            h.update(np.asarray(op.sparsity().colind() + op.sparsity().row()).tobytes())
        arrays = (col.quad_w, col.EI_quad, col.kappa_quad, col.check_weights, col.z_unloaded)
        if col.layout is not None:  # loads along the member: the force and moment operators too
            arrays += (col.force_x, col.force_y, col.moment_map, np.asarray(col.parameter_weights()))
        for a in arrays:
            h.update(np.ascontiguousarray(a, dtype=float).tobytes())
        return h.hexdigest()[:32]

    def use_vm(self) -> None:
        """Switch back to CasADi's virtual machine."""
        self._blocks = dict(self._vm)
        self.compiled_path = None
        self._loop = None




def choose_compiled(eng: NewtonEngine, n_loads: int, compiled: bool | None) -> None:
    """Apply the compile policy: True compiles (if it can), False keeps the VM, None decides.

    With None (auto) the environment variable ``PRBCAS_COMPILE`` (``1``/``0``) decides if set;
    otherwise a cached library is used when present (found by its recipe, without generating
    code), and one is built when ``n_loads`` is at least ``options.compile_from_loads``. Measured on
    the CTR tube's default mesh: compiling takes about 3.6 s and saves about 30 µs per load (the VM
    costs about 2.5 times as much), so one compile pays from some 100 000 loads of one beam, or from
    the second run that finds it in the cache.
    """
    if compiled is None:
        env = os.environ.get("PRBCAS_COMPILE", "").strip().lower()
        if env in ("1", "true", "yes", "on"):
            compiled = True
        elif env in ("0", "false", "no", "off"):
            compiled = False
    if compiled is False:
        eng.use_vm()
    elif compiled is True:
        eng.use_compiled(build=True)
    else:
        eng.use_compiled(build=n_loads >= eng.options.compile_from_loads)
