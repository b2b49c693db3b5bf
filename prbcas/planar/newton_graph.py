"""The CasADi graph of the batch Newton engine: one iteration, the staged loop, one load of a sweep.

Built on the :func:`prbcas.planar.newton_system.components` of one collocation (gradient, gradient
with load coefficients, factorisation, solve, final checks), as CasADi's 'newton' rootfinder does
it:

* one Newton iteration (:func:`_step`): the step Δz = ∇²Π_h⁻¹∇Π_h, accepted in full when ‖∇Π_h‖∞
  drops to half its value or reaches ``abstol``, else the rootfinder's backtracking line search
  (:func:`_backtracking`: accept z − αΔz when ‖∇Π_h‖∞ drops to (1 − α/2) of its value, halve α
  otherwise); stop when ‖∇Π_h‖∞ <= ``abstol`` or ‖Δz‖∞ <= ``abstol_step``. A converged iterate is
  polished by one more step (:func:`_chord_polish`, with the factorisation of the step that reached
  it, or for a guess within ``abstol`` already, with its own). The state carries z, ∇Π_h(z) and h,
  what ∇²Π_h(z) needs, evaluated together at each new iterate;
* the iteration loop (:func:`_solve_one`): ``mapaccum`` stages (3, 5, then the rest of
  ``max_iter``) whose body is an ``if_else`` switch, so finished loads cost nothing more; then
  the relative residual ‖∇Π_h‖∞ / :meth:`~prbcas.planar.collocation.Collocation.residual_scale`,
  the compression and the resolution gap of the converged z;
* one load of a sweep (:func:`_sweep_step`), from the secant prediction along the previous two
  results, and the sweep over B loads (:func:`sweep_of`), a ``mapaccum`` of it.

The iteration around the components is MX whatever the components' symbol type.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..core.options import NewtonOptions
from .collocation import Collocation


def _sym(name: str, size: int = 1) -> ca.MX:
    return ca.MX.sym(name, size)


def build_newton(parts: dict[str, ca.Function], col: Collocation, options: NewtonOptions) -> dict:
    """The Newton Functions {1: one load, "sweep1": one load of a sweep} on ``parts``
    (:func:`prbcas.planar.newton_system.components`) of the collocation ``col``."""
    n, n_h = col.n_unknowns, parts["gradient_curv"].nnz_out(1)
    iteration = _iteration(_step(parts, col, options), n, n_h, col.n_params)
    solve1 = _solve_one(iteration, parts, col, options)
    # The sweeps over 2, 4, … loads are built on first use (one solve_beam needs none of them).
    return {1: solve1, "sweep1": _sweep_step(solve1, n, col, options)}


def _iteration(step: ca.Function, n: int, n_h: int, n_w: int = 3) -> ca.Function:
    """(z, g, h, done, it, w) → the same after one :func:`_step`, or unchanged once done (w: n_w parameters)."""
    zz, gg, hh, ww = _sym("z", n), _sym("g", n), _sym("h", n_h), _sym("w", n_w)
    skip = ca.Function("prbcas_newton_idle", [zz, gg, hh, ww], [zz, gg, hh, 1])
    switch = ca.Function.if_else("prbcas_newton_switch", skip, step)
    done, it = _sym("done"), _sym("it")
    z_new, g_new, h_new, stop_new = switch(done, zz, gg, hh, ww)
    return ca.Function("prbcas_newton_iteration", [zz, gg, hh, done, it, ww],
                       [z_new, g_new, h_new, ca.logic_or(done, stop_new), it + (1 - done)])


def _backtracking(parts: dict[str, ca.Function], za, dza, wa, g0, opts: NewtonOptions) -> list:
    """The rootfinder's line search from z = ``za`` along Δz = ``dza`` under w = ``wa``, with
    ``g0`` = ‖∇Π_h(z)‖∞ (MX symbols): the expressions [z − αΔz, its ∇Π_h and h, accepted].

    Rare (the full step is tried inside the iteration): halve α from 1/2 until
    ‖∇Π_h(z − αΔz)‖∞ <= (1 − α/2)·‖∇Π_h(z)‖∞, give up when α‖Δz‖∞ <= abstol_step.
    """
    gfun, ghfun = parts["gradient"], parts["gradient_curv"]
    alpha, acc, fail = _sym("alpha"), _sym("acc"), _sym("fail")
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
    return [z_bt, *ghfun(z_bt, wa), acc_end]


def _chord_polish(solve_F: ca.Function, n: int, n_F: int) -> ca.Function:
    """(flag, z, g, F) → z − F⁻¹g if flag (and the step is finite), else z.

    A full step that reaches the tolerance is polished at once with the factorisation it was
    taken with (a chord step: its error is O(‖Δz‖) times the already tiny one), instead of a
    further iteration that would factorise again only to polish.
    """
    pz, pg, Fa = _sym("z", n), _sym("g", n), _sym("F", n_F)
    delta = solve_F(Fa, pg)
    d_sum = ca.sum1(ca.fabs(delta))
    polished = ca.if_else(ca.logic_and(d_sum == d_sum, d_sum < np.inf), pz - delta, pz)
    return ca.Function.if_else("prbcas_polish",  # (if_else: the Function for true first)
                               ca.Function("prbcas_chord_polish", [pz, pg, Fa], [polished]),
                               ca.Function("prbcas_no_polish", [pz, pg, Fa], [pz]))


def _step(parts: dict[str, ca.Function], col: Collocation, opts: NewtonOptions) -> ca.Function:
    """One Newton iteration on the state (z, g = ∇Π_h(z), h = what ∇²Π_h(z) needs, w) →
    (z, g, h, stop).

    The gradient and load coefficients of a new iterate are evaluated together (one sine-cosine
    pair per Gauss point), since every iterate needs both.
    """
    n, n_w = col.n_unknowns, col.n_params
    ghfun, factor, solve_F = parts["gradient_curv"], parts["factor"], parts["solve"]
    n_h, n_F = ghfun.nnz_out(1), factor.nnz_out(0)

    def abstol(ww):  # the problem's one residual scale (Collocation.residual_scale)
        return opts.abstol * col.parameter_scale(ww)

    zz, gg, hh, ww = _sym("z", n), _sym("g", n), _sym("h", n_h), _sym("w", n_w)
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
    za, dza, wa, g0 = _sym("z", n), _sym("dz", n), _sym("w", n_w), _sym("g0")
    bt_z, bt_g, bt_h = _sym("bz", n), _sym("bg", n), _sym("bh", n_h)
    bt_in = [za, dza, wa, g0, bt_z, bt_g, bt_h]
    keep_full = ca.Function("prbcas_keep_full", bt_in, [bt_z, bt_g, bt_h, 1])
    go_back = ca.Function("prbcas_go_back", bt_in, _backtracking(parts, za, dza, wa, g0, opts))
    choose = ca.Function.if_else("prbcas_choose_step", keep_full, go_back)
    Fa = _sym("F", n_F)
    z_full = za - dza
    g_full, h_full = ghfun(z_full, wa)
    # (also accepted when it reaches the tolerance: near round-off, |∇Π_h| need not halve any more)
    g_full_inf = ca.mmax(ca.fabs(g_full))
    accept_full = ca.logic_or(g_full_inf <= 0.5 * g0, g_full_inf <= abstol(wa))
    z_ls, g_ls, h_ls, ok_ls = choose(accept_full, za, dza, wa, g0, z_full, g_full, h_full)
    converged_full = ca.logic_and(accept_full, g_full_inf <= abstol(wa))
    z_out = _chord_polish(solve_F, n, n_F)(converged_full, z_ls, g_ls, Fa)
    c_conv, c_fin, g_in, h_in = _sym("conv"), _sym("finite"), _sym("g", n), _sym("h", n_h)
    br_in = [za, dza, wa, g0, g_in, h_in, c_conv, c_fin, Fa]
    advance = ca.Function("prbcas_newton_advance", br_in,
                          [z_out, g_ls, h_ls, ca.logic_or(ca.logic_not(ok_ls), converged_full)])
    finish = ca.Function("prbcas_newton_finish", br_in,
                         [ca.if_else(ca.logic_and(c_conv, c_fin), za - dza, za), g_in, h_in, 1])
    branch = ca.Function.if_else("prbcas_newton_branch", finish, advance)
    z_next, g_next, h_next, stop = branch(ca.logic_or(conv, small), zz, dz, ww, g_inf, gg, hh, conv,
                                          dz_finite, F)
    return ca.Function("prbcas_newton_step", [zz, gg, hh, ww], [z_next, g_next, h_next, stop])


def _solve_one(iteration: ca.Function, parts: dict[str, ca.Function], col: Collocation,
               opts: NewtonOptions) -> ca.Function:
    """(z0, w) → (z, iterations, residual, compression, gap): the iterations in stages (3 always,
    then 5 and the rest only while unfinished), so finished loads skip whole stages instead of
    running idle iterations one by one; then the checks of the converged z."""
    n, n_h = col.n_unknowns, parts["gradient_curv"].nnz_out(1)
    w, z0 = _sym("w", col.n_params), _sym("z0", n)
    state = [z0, *parts["gradient_curv"](z0, w), ca.MX(0), ca.MX(0)]
    for k, count in enumerate((3, 5, opts.max_iter - 8)):
        loop = iteration.mapaccum(f"prbcas_newton_loop{count}", count, [0, 1, 2, 3, 4], [0, 1, 2, 3, 4])
        s_in = [_sym("z", n), _sym("g", n), _sym("h", n_h), _sym("done"), _sym("it"), w]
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
    g_end, compression, gap = parts["final"](z_end, w)
    scale = col.parameter_scale(w)
    g_sum = ca.sum1(ca.fabs(g_end))
    residual = ca.if_else(g_sum == g_sum, ca.mmax(ca.fabs(g_end)) / scale, np.inf)
    return ca.Function("prbcas_newton_solve", [z0, w], [z_end, Its, residual, compression, gap],
                       ["z0", "w"], ["z", "iterations", "residual", "compression", "gap"])


def _sweep_step(solve1: ca.Function, n: int, col: Collocation, opts: NewtonOptions) -> ca.Function:
    """One load of a sweep, (z1, z2, w1, w2, w) → (z, z1, w, w1, iterations, residual,
    compression, gap): the guess is the secant predictor z1 + γ(z1 − z2) along the last two solved
    loads (w1 → w), with γ the projection of the wrench step on the previous one (forces scaled by
    S to moment units, :meth:`Collocation.parameter_weights`; γ = 0 when there is no previous step)."""
    n_w = col.n_params
    z1, z2, w1, w2, w = _sym("z1", n), _sym("z2", n), _sym("w1", n_w), _sym("w2", n_w), _sym("w", n_w)
    scale_w = ca.DM(col.parameter_weights())
    d1, d0 = (w - w1) * scale_w, (w1 - w2) * scale_w
    den = ca.dot(d0, d0)
    gamma = ca.if_else(den > 0, ca.fmin(ca.fmax(ca.dot(d1, d0) / ca.fmax(den, 1e-300), 0), 2), 0)
    gamma = gamma if opts.predict else ca.MX(0)
    z_s, it_s, res_s, comp_s, gap_s = solve1(z1 + gamma * (z1 - z2), w)
    return ca.Function("prbcas_newton_sweep_step", [z1, z2, w1, w2, w],
                       [z_s, z1, w, w1, it_s, res_s, comp_s, gap_s])


def sweep_of(step_load: ca.Function, size: int) -> ca.Function:
    """The sweep over ``size`` consecutive loads: ``step_load`` accumulated along them."""
    return step_load.mapaccum(f"prbcas_newton_sweep{size}", size, [0, 1, 2, 3], [0, 1, 2, 3])
