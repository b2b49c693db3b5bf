"""The batch Newton engine: many tip wrenches through one CasADi Function, no Python work per node.

The continuum equations are the stationarity conditions ∇Π_h(z; w) = 0 of the discrete energy of
:mod:`prbcas.collocation` (Eq. 3/9 transcribed by direct collocation). Their Jacobian, the Hessian
∇²Π_h, has the structure

    ∇²Π_h(z; w) = H0 + Bᵀ diag(c(z; w)) B,    c_j = ω_j·(fx cos θ_j + fy sin θ_j),   θ = B z,

with H0 = ∇²Π_h(·; 0) the constant strain-energy Hessian, B the map from nodal θ to θ at the Gauss
points and ω_j the quadrature weights; likewise ∇Π_h = H0 z + ∇Π_h(0; 0) + Bᵀ(ω·(fx sin θ − fy cos θ))
− m·e_N. This module reads H0, B and ω off the collocation (all sparse: B has one block per interval, and
the map M from c to the nonzeros of Bᵀdiag(c)B has (d+1)² entries per Gauss point, so the engine's
storage is O(K)), and checks the structure against CasADi's automatic derivatives at a random
point; if it does not hold, it uses those derivatives as they are. The Newton iteration on this
system is written as CasADi MX:

* one Newton iteration, as CasADi's 'newton' rootfinder does it: step with the rootfinder's
  backtracking line search (accept z − αΔz when ‖∇Π_h‖∞ drops to (1 − α/2) of its value, halve α
  otherwise; a full step that reaches ``abstol`` is accepted too, since near round-off the gradient
  need not halve any more), stop when ‖∇Π_h‖∞ <= ``abstol`` or ‖Δz‖∞ <= ``abstol_step``. A
  converged iterate is polished by one more step so that the result sits at round-off level: with
  the factorisation of the step that reached it (a chord step, whose error is O(‖Δz‖) times the
  already tiny one), or, for a guess that is within ``abstol`` already, with its own. An
  iteration is one Newton step with its factorisation; a chord polish belongs to the step it
  follows. The state carries z, ∇Π_h(z) and the load coefficients c(z), evaluated together at
  each new iterate (one sine-cosine pair per Gauss point serves both); ∇²Π_h is assembled from c
  and factorised by LDLᵀ without pivoting;
* the iteration loop: ``mapaccum`` stages (3, 5, then the rest of ``max_iter``) whose body is an
  ``if_else`` switch, so finished loads cost nothing more;
* the load sweep: a ``mapaccum`` over B consecutive loads of the continuation order, each starting
  from a secant prediction along the previous two results; it returns z, the iteration count, the
  relative residual ‖∇Π_h(z; w)‖∞ / (EI/S + (|fx| + |fy|)·S + |m|) of every load (the structured
  gradient, which is checked against the collocation's own gradient Function when the engine is
  built; single-load solves are accepted on the collocation's gradient itself), and what the
  a-posteriori checks need: the compression max(−c) of :meth:`Collocation.unstable` and the gap
  of :meth:`Collocation.resolution_gap`, the same formulas, so no second pass over the solutions.

Two graphs of the same iteration are built. The virtual machine's uses sparse MX products and
CasADi's sparse ``ldl`` (fastest to interpret). The one compiled to C, where a compiler is found
(a shared library kept in a cache directory, :mod:`prbcas.planar.compiled`), writes the gradient,
the load coefficients, the assembly and an envelope LDLᵀ out as scalar SX code with common
subexpressions merged; generic sparse-matrix loops cost most of the compiled time otherwise.
Every tolerance and budget comes from a :class:`prbcas.core.options.NewtonOptions` given to the engine.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import casadi as ca
import numpy as np

from ..core.options import NewtonOptions
from . import collocation as collocation_module
from . import compiled as compiled_module
from .collocation import Collocation, load_hessian_operator
from .compiled import compile_functions, load_compiled, recipe_library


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
    structured : bool
        Whether the structured Hessian (module notes) is used; False means CasADi's AD Hessian.
    compiled_path : pathlib.Path or None
        The shared library in use once :meth:`use_compiled` succeeded.
    """

    def __init__(self, col: Collocation, options: NewtonOptions | None = None):
        options = options or NewtonOptions()
        self.col, self.options = col, options
        self.block_sizes = tuple(2**i for i in range(int(np.log2(options.block)) + 1))
        S = col.beam.length
        self.g_scale = col.EI_scale / S
        self._grad, self._grad_curv, self._assemble, self._final, self.structured = self._system()
        # The virtual machine's graph: sparse MX products (fast to interpret); the compiled one is
        # built on first use (:meth:`use_compiled`), with scalar SX code inside.
        self._vm = self._build(ca.MX)
        self._blocks = dict(self._vm)
        self._for_c: dict | None = None
        self._recipe_digest: str | None = None
        self.compiled_path: Path | None = None
        self._buffers: dict = {}  # per Function: its CasADi buffer and NumPy arrays (see _evaluate)

    # -- the Newton system ---------------------------------------------------------------------
    def _system(self):
        """The builders of the engine's equations for symbols z, w (SX or MX), and whether they use
        the structure of the module notes (checked here against the collocation's AD derivatives).

        Returns ``(grad, grad_curv, assemble, final, structured)``: ``grad(z, w)`` is ∇Π_h;
        ``grad_curv(z, w)`` is (∇Π_h, h) at one point, sharing θ and one sine-cosine pair per Gauss
        point, where h is what the Hessian needs of z (the load coefficients c, one per Gauss point,
        or with no structure all nonzeros of ∇²Π_h); ``assemble(h)`` is the sparse ∇²Π_h;
        ``final(z, w)`` is (∇Π_h, compression, gap) of a converged z (:meth:`_checks`).
        """
        col = self.col
        n = col.n_unknowns
        B = col.theta_operator  # sparse: one block per interval, O(K) storage
        if B.shape == (col.quad_w.size, n + 1):
            Bd = B[:, 1:]
            omega = np.asarray(col.quad_w, dtype=float)
            Hsp = col.hessian.sparsity_out(0)
            H0_nz = np.asarray(col.hessian(np.zeros(n), np.zeros(3)).nonzeros())
            Md = load_hessian_operator(Bd, Hsp)
            e_N = np.zeros(n)
            e_N[-1] = 1.0
            # θ′ at the Gauss points from the nodal θ (the collocation's Lagrange basis), so that the
            # gradient is formed as the energy is, from the strain θ′ − κ0 (no cancellation in H0·z).
            dBd = col.dtheta_operator[:, 1:]
            stiff = omega * np.asarray(col.EI_quad, dtype=float)
            kappa = np.asarray(col.kappa_quad, dtype=float)

            # fx sin θ − fy cos θ = f sin(θ − ψ) and fx cos θ + fy sin θ = f cos(θ − ψ), f = |(fx, fy)|,
            # ψ = atan2(fy, fx): one trigonometric call per Gauss point and evaluation. θ and θ′ come
            # from one stacked operator [B; B′], and the gradient from its transpose (two sparse
            # products per gradient instead of four).
            stacked = ca.vertcat(Bd, dBd)
            stacked_T = stacked.T
            n_q = omega.size

            def shifted(zz, ww):  # f, θ − ψ and θ′ at the Gauss points
                f, psi = ca.norm_2(ww[:2]), ca.atan2(ww[1], ww[0])
                both = ca.mtimes(stacked, zz)
                return f, both[:n_q] - psi, both[n_q:]

            def grad_from(ww, f, dth, sin_t):
                return ca.mtimes(stacked_T, ca.vertcat((omega * f) * sin_t, stiff * (dth - kappa))) - ww[2] * e_N

            def grad(zz, ww):
                f, t, dth = shifted(zz, ww)
                return grad_from(ww, f, dth, ca.sin(t))

            def grad_curv(zz, ww):
                f, t, dth = shifted(zz, ww)
                return grad_from(ww, f, dth, ca.sin(t)), (omega * f) * ca.cos(t)

            def assemble(c):
                return type(c)(Hsp, H0_nz + ca.mtimes(Md, c))

            def grad_hess(zz, ww):
                g, c = grad_curv(zz, ww)
                return g, assemble(c)

            def final(zz, ww):  # cos θ, sin θ by rotating the gradient's pair: no second trigonometry
                f, t, dth = shifted(zz, ww)
                cos_t, sin_t = ca.cos(t), ca.sin(t)
                psi = ca.atan2(ww[1], ww[0])
                cos_th = cos_t * ca.cos(psi) - sin_t * ca.sin(psi)
                sin_th = sin_t * ca.cos(psi) + cos_t * ca.sin(psi)
                return (grad_from(ww, f, dth, sin_t),
                        *self._checks(zz, ww, (omega * f) * cos_t, cos_th, sin_th))

            # The structure must reproduce CasADi's derivatives of the collocation's energy.
            rng = np.random.default_rng(7)
            zt = col.z_unloaded + 0.3 * rng.standard_normal(n)
            S = col.beam.length
            wt = self.g_scale * np.array([0.7 / S, -0.4 / S, 0.5])
            fz, fw = ca.MX.sym("z", n), ca.MX.sym("w", 3)
            f = ca.Function("check", [fz, fw], [grad(fz, fw), *grad_hess(fz, fw)])
            g1, g1b, H1 = f(zt, wt)
            g2, H2 = col.gradient(zt, wt), col.hessian(zt, wt)
            scale = float(np.abs(np.asarray(H2.nonzeros())).max()) * (1.0 + np.abs(zt).max())
            err_g = max(float(np.abs(np.asarray(g - g2)).max()) for g in (g1, g1b))
            err_H = float(np.abs(np.asarray(ca.DM(H1 - H2).nonzeros())).max())
            if err_g <= 1e-12 * scale and err_H <= 1e-12 * scale:
                return grad, grad_curv, assemble, final, True
        Hsp = col.hessian.sparsity_out(0)
        return (col.gradient, lambda zz, ww: (col.gradient(zz, ww), col.hessian(zz, ww).nonzeros()),
                lambda h: type(h)(Hsp, h), lambda zz, ww: (col.gradient(zz, ww), *self._checks(zz, ww)), False)

    def _checks(self, zz, ww, c=None, cos_t=None, sin_t=None):
        """What the a-posteriori checks need of a converged z (SX or MX): the compression max(−c_j),
        c_j = ω_j (fx cos θ_j + fy sin θ_j) of :meth:`Collocation.unstable`, and the tip gap between
        the d-point and the finer Gauss rule of :meth:`Collocation.resolution_gap` (c and cos θ,
        sin θ at the Gauss points are computed here unless given)."""
        col = self.col
        theta_full = ca.vertcat(0, zz)
        omega = ca.DM(col.quad_w)
        if cos_t is None:
            th = ca.mtimes(col.theta_operator, theta_full)
            cos_t, sin_t = ca.cos(th), ca.sin(th)
            c = omega * (ww[0] * cos_t + ww[1] * sin_t)
        compression = ca.mmax(-c)
        th_hi = ca.mtimes(col.check_operator, theta_full)
        w_hi = ca.DM(col.check_weights)
        gap = ca.fmax(ca.fabs(ca.dot(omega, cos_t) - ca.dot(w_hi, ca.cos(th_hi))),
                      ca.fabs(ca.dot(omega, sin_t) - ca.dot(w_hi, ca.sin(th_hi))))
        return compression, gap

    def components(self, inner=ca.SX) -> dict[str, ca.Function]:
        """The Functions the Newton iteration is built from, with symbols of type ``inner``.

        ``ca.MX`` gives sparse matrix products (best in the virtual machine), ``ca.SX`` scalar
        straight-line code with common subexpressions merged (about twice as fast once compiled to
        C). Keys: ``gradient`` (z, w) → ∇Π_h; ``gradient_curv`` (z, w) → (∇Π_h, h); ``final``
        (z, w) → (∇Π_h, compression, gap); ``factor`` h → F, the factorisation of ∇²Π_h assembled
        from h (SX: the envelope LDLᵀ factors; MX: the nonzeros of ∇²Π_h, factorised by each solve
        with CasADi's sparse 'ldl'); ``solve`` (F, g) → ∇²Π_h⁻¹ g.
        """
        n = self.col.n_unknowns
        zi, wi = inner.sym("z", n), inner.sym("w", 3)
        g_i, h_i = self._grad_curv(zi, wi)
        h_i = ca.vertcat(*h_i) if isinstance(h_i, list) else h_i
        final_out = list(self._final(zi, wi))
        if inner is ca.SX:
            g_i, h_i = ca.cse(g_i), ca.cse(h_i)
            final_out = [ca.cse(e) for e in final_out]
        hs = inner.sym("h", h_i.numel())
        H_of = self._assemble(hs)
        if inner is ca.SX:
            factor_H, solve_F = _envelope_ldl(H_of.sparsity())
            factor = ca.Function("prbcas_factor", [hs], [ca.cse(factor_H(H_of))])
        else:
            factor = ca.Function("prbcas_factor", [hs], [H_of.nz[:]])
            Fm, gm = ca.MX.sym("F", H_of.nnz()), ca.MX.sym("g", n)
            solve_F = ca.Function("prbcas_solve", [Fm, gm], [ca.solve(ca.MX(H_of.sparsity(), Fm), gm, "ldl")])
        return {"gradient": ca.Function("prbcas_gradient", [zi, wi], [self._grad(zi, wi)]),
                "gradient_curv": ca.Function("prbcas_gradient_curv", [zi, wi], [g_i, h_i]),
                "final": ca.Function("prbcas_final", [zi, wi], final_out),
                "factor": factor, "solve": solve_F}

    def _build(self, inner) -> dict:
        """The Newton Functions, {1: one load, "sweep1": one load of a sweep}, on the
        :meth:`components` of symbol type ``inner``; the same iteration as CasADi's 'newton'
        rootfinder, with its line search (module notes). The iteration around the components is MX.
        """
        n = self.col.n_unknowns
        opts, col = self.options, self.col
        parts = self.components(inner)
        gfun, ghfun, final = parts["gradient"], parts["gradient_curv"], parts["final"]
        factor, solve_F = parts["factor"], parts["solve"]
        n_h, n_F = ghfun.nnz_out(1), factor.nnz_out(0)
        w = ca.MX.sym("w", 3)

        def abstol(ww):  # the problem's one residual scale (Collocation.residual_scale)
            return opts.abstol * col.residual_scale(ww[0], ww[1], ww[2])

        def sym(name, size=1):
            return ca.MX.sym(name, size)

        # Backtracking (rare: the full step is tried inside the iteration): halve α until
        # ‖∇Π_h(z − αΔz)‖∞ <= (1 − α/2)·‖∇Π_h(z)‖∞, give up when α‖Δz‖∞ <= abstol_step.
        za, dza, wa, g0 = sym("z", n), sym("dz", n), sym("w", 3), sym("g0")
        alpha, acc, fail = sym("alpha"), sym("acc"), sym("fail")
        ls_in = [alpha, acc, fail, za, dza, wa, g0]
        ok_t = ca.mmax(ca.fabs(gfun(za - alpha * dza, wa))) <= (1 - alpha / 2) * g0
        fail_t = ca.logic_and(ca.logic_not(ok_t), alpha * ca.mmax(ca.fabs(dza)) <= opts.abstol_step)
        trial = ca.Function("prbcas_ls_trial", ls_in,
                            [ca.if_else(ca.logic_or(ok_t, fail_t), alpha, alpha / 2), ok_t, fail_t])
        idle = ca.Function("prbcas_ls_idle", ls_in, [alpha, acc, fail])
        guarded = ca.Function.if_else("prbcas_ls_guard", idle, trial)
        body = ca.Function("prbcas_ls_body", ls_in, guarded(ca.logic_or(acc, fail), *ls_in))
        search = body.mapaccum("prbcas_ls_loop", 64, [0, 1, 2], [0, 1, 2])
        As, Cs, _ = search(0.5, 0, 0, za, dza, wa, g0)
        a_end, acc_end = As[-1], Cs[-1]
        z_bt = ca.if_else(acc_end, za - a_end * dza, za)
        backtrack = ca.Function("prbcas_backtrack", [za, dza, wa, g0], [z_bt, *ghfun(z_bt, wa), acc_end])

        # One Newton iteration on the state (z, g = ∇Π_h(z), h = what ∇²Π_h(z) needs, done,
        # iterations): the gradient and load coefficients of a new iterate are evaluated together
        # (one sine-cosine pair per Gauss point), since every iterate needs both.
        zz, gg, hh, ww = sym("z", n), sym("g", n), sym("h", n_h), sym("w", 3)
        g_inf = ca.mmax(ca.fabs(gg))
        conv = g_inf <= abstol(ww)
        F = factor(hh)
        dz = solve_F(F, gg)
        small = ca.mmax(ca.fabs(dz)) <= opts.abstol_step
        dz_sum = ca.sum1(ca.fabs(dz))
        dz_finite = ca.logic_and(dz_sum == dz_sum, dz_sum < np.inf)
        # Not converged: the full step if it halves ‖∇Π_h‖∞ (its gradient is carried to the next
        # iteration), else the backtracking search; converged (the guess itself): polish with the
        # factorised step; vanishing step: stay. Only the branch taken is evaluated.
        bt_z, bt_g, bt_h = sym("bz", n), sym("bg", n), sym("bh", n_h)
        bt_in = [za, dza, wa, g0, bt_z, bt_g, bt_h]
        keep_full = ca.Function("prbcas_keep_full", bt_in, [bt_z, bt_g, bt_h, 1])
        go_back = ca.Function("prbcas_go_back", bt_in, backtrack(za, dza, wa, g0))
        choose = ca.Function.if_else("prbcas_choose_step", keep_full, go_back)
        Fa = sym("F", n_F)
        z_full = za - dza
        g_full, h_full = ghfun(z_full, wa)
        # (also accepted when it reaches the tolerance: near round-off, |∇Π_h| need not halve any more)
        g_full_inf = ca.mmax(ca.fabs(g_full))
        accept_full = ca.logic_or(g_full_inf <= 0.5 * g0, g_full_inf <= abstol(wa))
        z_ls, g_ls, h_ls, ok_ls = choose(accept_full, za, dza, wa, g0, z_full, g_full, h_full)
        # A full step that reaches the tolerance is polished at once with the factorisation it was
        # taken with (a chord step: its error is O(‖Δz‖) times the already tiny one), instead of a
        # further iteration that would factorise again only to polish.
        pz, pg = sym("z", n), sym("g", n)
        delta = solve_F(Fa, pg)
        d_sum = ca.sum1(ca.fabs(delta))
        polished = ca.if_else(ca.logic_and(d_sum == d_sum, d_sum < np.inf), pz - delta, pz)
        polish = ca.Function.if_else("prbcas_polish",  # (if_else: the Function for true first)
                                     ca.Function("prbcas_chord_polish", [pz, pg, Fa], [polished]),
                                     ca.Function("prbcas_no_polish", [pz, pg, Fa], [pz]))
        converged_full = ca.logic_and(accept_full, g_full_inf <= abstol(wa))
        z_out = polish(converged_full, z_ls, g_ls, Fa)
        c_conv, c_fin, g_in, h_in = sym("conv"), sym("finite"), sym("g", n), sym("h", n_h)
        br_in = [za, dza, wa, g0, g_in, h_in, c_conv, c_fin, Fa]
        advance = ca.Function("prbcas_newton_advance", br_in,
                              [z_out, g_ls, h_ls, ca.logic_or(ca.logic_not(ok_ls), converged_full)])
        finish = ca.Function("prbcas_newton_finish", br_in,
                             [ca.if_else(ca.logic_and(c_conv, c_fin), za - dza, za), g_in, h_in, 1])
        branch = ca.Function.if_else("prbcas_newton_branch", finish, advance)
        z_next, g_next, h_next, stop = branch(ca.logic_or(conv, small), zz, dz, ww, g_inf, gg, hh, conv,
                                              dz_finite, F)
        step = ca.Function("prbcas_newton_step", [zz, gg, hh, ww], [z_next, g_next, h_next, stop])
        skip = ca.Function("prbcas_newton_idle", [zz, gg, hh, ww], [zz, gg, hh, 1])
        switch = ca.Function.if_else("prbcas_newton_switch", skip, step)
        done, it = sym("done"), sym("it")
        z_new, g_new, h_new, stop_new = switch(done, zz, gg, hh, ww)
        iteration = ca.Function("prbcas_newton_iteration", [zz, gg, hh, done, it, ww],
                                [z_new, g_new, h_new, ca.logic_or(done, stop_new), it + (1 - done)])
        # Iterations in stages (3 always, then 5 and the rest only while unfinished): finished loads
        # skip whole stages instead of running idle iterations one by one.
        z0 = sym("z0", n)
        state = [z0, *ghfun(z0, w), ca.MX(0), ca.MX(0)]
        for k, count in enumerate((3, 5, opts.max_iter - 8)):
            loop = iteration.mapaccum(f"prbcas_newton_loop{count}", count, [0, 1, 2, 3, 4], [0, 1, 2, 3, 4])
            s_in = [sym("z", n), sym("g", n), sym("h", n_h), sym("done"), sym("it"), w]
            outs = loop(*s_in[:5], ca.repmat(w, 1, count))
            last = [outs[0][:, -1], outs[1][:, -1], outs[2][:, -1], outs[3][-1], outs[4][-1]]
            stage = ca.Function(f"prbcas_newton_stage{k}", s_in, last)
            if k > 0:
                pass_on = ca.Function(f"prbcas_newton_pass{k}", s_in, s_in[:5])
                stage = ca.Function.if_else(f"prbcas_newton_guard{k}", pass_on, stage)
                state = stage(state[3], *state, w)
            else:
                state = stage(*state, w)
        z_end, Its = state[0], state[4]
        # (the structure was checked against the collocation's gradient at build)
        g_end, compression, gap = final(z_end, w)
        S = col.beam.length
        scale = col.residual_scale(w[0], w[1], w[2])
        g_sum = ca.sum1(ca.fabs(g_end))
        residual = ca.if_else(g_sum == g_sum, ca.mmax(ca.fabs(g_end)) / scale, np.inf)
        solve1 = ca.Function("prbcas_newton_solve", [z0, w], [z_end, Its, residual, compression, gap],
                             ["z0", "w"], ["z", "iterations", "residual", "compression", "gap"])
        # One load of a sweep: the guess is the secant predictor z1 + γ(z1 − z2) along the last two
        # solved loads (w1 → w), with γ the projection of the wrench step on the previous one
        # (forces scaled by S to moment units; γ = 0 when there is no previous step).
        z1, z2, w1, w2 = sym("z1", n), sym("z2", n), sym("w1", 3), sym("w2", 3)
        scale_w = ca.DM([S, S, 1.0])
        d1, d0 = (w - w1) * scale_w, (w1 - w2) * scale_w
        den = ca.dot(d0, d0)
        gamma = ca.if_else(den > 0, ca.fmin(ca.fmax(ca.dot(d1, d0) / ca.fmax(den, 1e-300), 0), 2), 0)
        gamma = gamma if opts.predict else ca.MX(0)
        z_s, it_s, res_s, comp_s, gap_s = solve1(z1 + gamma * (z1 - z2), w)
        step_load = ca.Function("prbcas_newton_sweep_step", [z1, z2, w1, w2, w],
                                [z_s, z1, w, w1, it_s, res_s, comp_s, gap_s])
        # The sweeps over 2, 4, … loads are built on first use (one solve_beam needs none of them).
        return {1: solve1, "sweep1": step_load}

    def _sweep_block(self, size: int) -> ca.Function:
        """The sweep Function over ``size`` loads (a power of two), built on first use."""
        f = self._blocks.get(size)
        if f is None:
            f = self._vm.get(size) or _sweep_of(self._vm["sweep1"], size)
            self._vm[size] = self._blocks[size] = f
        return f

    # -- evaluation ----------------------------------------------------------------------------
    def solve(self, z0: np.ndarray, w: np.ndarray):
        """One load from guess ``z0``: (z, iterations, relative residual)."""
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

        Returns True when the compiled engine is in use; False (and the virtual machine stays in
        use) when no compiler is found, ``build`` is False and no library of this engine's recipe
        (:meth:`_recipe`) is cached, or compiling or loading fails (:mod:`prbcas.planar.compiled`).
        """
        if self.compiled_path is not None:
            return True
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
                    graph[b] = _sweep_of(graph["sweep1"], b)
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
        """A digest of everything the compiled Functions are built from: this engine's and the
        collocation's code, CasADi's version, the options, and the collocation's data (operators,
        weights, stiffness and curvature at the Gauss points). Equal recipes give equal C code.
        Computed once per engine (about 0.6 ms)."""
        if self._recipe_digest is None:
            self._recipe_digest = self._digest()
        return self._recipe_digest

    def _digest(self) -> str:
        col = self.col
        h = hashlib.sha256(ca.__version__.encode())
        for module in (__file__, collocation_module.__file__, compiled_module.__file__):
            h.update(Path(module).read_bytes())
        h.update(repr((self.options, self.block_sizes, self.structured, col.n_unknowns, col.DENSE_LIMIT,
                       col.beam.length, col.EI_scale)).encode())
        for op in (col.theta_operator, col.dtheta_operator, col.check_operator):
            h.update(np.asarray(op.nonzeros()).tobytes())
            h.update(np.asarray(op.sparsity().colind() + op.sparsity().row()).tobytes())
        for a in (col.quad_w, col.EI_quad, col.kappa_quad, col.check_weights, col.z_unloaded):
            h.update(np.ascontiguousarray(a, dtype=float).tobytes())
        return h.hexdigest()[:32]

    def use_vm(self) -> None:
        """Switch back to CasADi's virtual machine."""
        self._blocks = dict(self._vm)
        self.compiled_path = None


def _envelope_ldl(h_sp: ca.Sparsity) -> tuple[ca.Function, ca.Function]:
    """LDLᵀ without pivoting on the envelope of H, written out as scalar (SX) code: the Functions
    H → F (the factors L and D as one vector) and (F, g) → H⁻¹g.

    Row i of the collocation Hessian is nonzero from the first node of its interval on, and LDLᵀ
    fills in nothing outside that envelope, so the factorisation costs Σᵢ (i − firstᵢ)² ≈ K·d³/3
    operations: straight-line code several times faster, once compiled, than a general sparse
    LDLᵀ. Like CasADi's 'ldl' it does not pivot: a zero pivot gives a non-finite step, which the
    iteration treats as a failure.
    """
    n = h_sp.size1()
    rows, cols = (np.asarray(v) for v in h_sp.get_triplet())
    first = np.arange(n)
    np.minimum.at(first, np.maximum(rows, cols), np.minimum(rows, cols))
    first = np.minimum.accumulate(first[::-1])[::-1]  # an envelope: first is non-decreasing
    entries = [(i, j) for i in range(n) for j in range(first[i], i)]  # L below the diagonal
    H = ca.SX.sym("H", h_sp)
    lower = {(int(r), int(c)): H[int(r), int(c)] for r, c in zip(rows, cols) if r >= c}
    L, D = {}, [None] * n
    for i in range(n):
        for j in range(first[i], i):
            acc = lower.get((i, j), 0)
            for k in range(max(first[i], first[j]), j):
                acc -= L[i, k] * L[j, k] * D[k]
            L[i, j] = acc / D[j]
        acc = lower.get((i, i), 0)
        for k in range(first[i], i):
            acc -= L[i, k] * L[i, k] * D[k]
        D[i] = acc
    factor = ca.Function("prbcas_ldl_factor", [H], [ca.vertcat(*[L[e] for e in entries], *D)])

    F, g = ca.SX.sym("F", len(entries) + n), ca.SX.sym("g", n)
    Ls = {e: F[q] for q, e in enumerate(entries)}
    Ds = [F[len(entries) + i] for i in range(n)]
    y = [None] * n
    for i in range(n):  # L y = g
        acc = g[i]
        for k in range(first[i], i):
            acc -= Ls[i, k] * y[k]
        y[i] = acc
    below = [[] for _ in range(n)]  # rows j > i of column i inside the envelope
    for (i, j) in entries:
        below[j].append(i)
    x = [None] * n
    for i in reversed(range(n)):  # D Lᵀ x = y
        acc = y[i] / Ds[i]
        for j in below[i]:
            acc -= Ls[j, i] * x[j]
        x[i] = acc
    return factor, ca.Function("prbcas_ldl_solve", [F, g], [ca.vertcat(*x)])


def _sweep_of(step_load: ca.Function, size: int) -> ca.Function:
    """The sweep over ``size`` consecutive loads: ``step_load`` accumulated along them."""
    return step_load.mapaccum(f"prbcas_newton_sweep{size}", size, [0, 1, 2, 3], [0, 1, 2, 3])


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
