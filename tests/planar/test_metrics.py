"""prbcas.planar.metrics.evaluate and the tip-pose wrench estimate (prbcas.planar.chain.tip_ik).

References: the model's own forward equilibrium (a tip pose the model produces under a known
wrench must give that wrench back), SciPy's SLSQP on the minimum-energy inverse problem, and
hand-made equilibria injected into evaluate for the left-out-load bookkeeping.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.optimize import minimize

import prbcas
from prbcas.planar.chain import Equilibrium
from prbcas.planar.chain.tip_ik import tip_inverse
from prbcas.planar.metrics import ERROR_KEYS, LeftOutLoadsWarning


@pytest.fixture(scope="module")
def ctr():
    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(f=(0, 0.0075, 3), psi=(0, 2 * np.pi, 7), m=(0, 0.2, 3))
    return beam, prbcas.solve_beams(beam, loads)


def _chain(n):
    rng = np.random.default_rng(n)
    return prbcas.PRBModel(np.full(n, 30.0 / n), rng.uniform(20, 60, n), rng.uniform(-0.1, 0.3, n), 0.05)


@pytest.mark.parametrize("n", [3, 5, 10])
def test_tip_returns_the_wrench_of_the_models_own_equilibrium(n):
    """Tip poses of the chain's forward equilibrium under w give back w to solver precision."""
    model = _chain(n)
    rng = np.random.default_rng(7)
    # tip rotations up to ~1 rad: one IK branch near the no-load pose (larger ones admit a second,
    # elbow-flipped stable branch with another wrench, which a tip pose alone cannot tell apart)
    W = np.column_stack([rng.uniform(-0.3, 0.3, 40), rng.uniform(-0.3, 0.3, 40), rng.uniform(-3, 3, 40)])
    eq = model.equilibrium(W)
    keep = eq.success & eq.stable
    assert keep.sum() >= 30 and np.abs(eq.tip[:, 2]).max() > 0.5
    phi, w_hat, ok = tip_inverse(model, eq.tip[keep])
    assert ok.all()
    # equilibrium residual 1e-10 and KKT residual 1e-9 (relative), amplified by J's conditioning (<1e3 here)
    assert np.abs(w_hat - W[keep]).max() <= 1e-6 * np.abs(W).max()
    assert np.abs(phi - eq.phi[keep]).max() <= 1e-6


def test_tip_matches_an_independent_minimum_energy_solve():
    """n = 5: φ from SciPy SLSQP on min ½ΔφᵀKΔφ s.t. p̂(φ) = p, then ŵ = J⁺ᵀKΔφ."""
    model = _chain(5)
    target = model.equilibrium(np.array([0.4, -0.6, 3.0])).tip
    K = model.stiffness

    res = minimize(lambda p: 0.5 * np.sum(K * (p - model.phi0) ** 2), model.phi0, method="SLSQP",
                   jac=lambda p: K * (p - model.phi0),
                   constraints=[{"type": "eq", "fun": lambda p: model.tip(p) - target, "jac": model.jacobian}],
                   options={"ftol": 1e-14, "maxiter": 500})
    assert res.success, res.message
    w_ref = model.estimate_wrench(res.x)
    phi, w_hat, ok = tip_inverse(model, target[None])
    assert ok[0]
    assert phi[0] == pytest.approx(res.x, abs=1e-6)  # SLSQP's ftol 1e-14 on an O(1) energy
    assert w_hat[0] == pytest.approx(w_ref, abs=1e-5 * np.abs(w_ref).max())


def test_tip_refuses_fewer_than_three_joints(ctr):
    beam, sol = ctr
    model = prbcas.fit_prb(beam, dof=2, solution=sol)
    with pytest.raises(ValueError, match="dof >= 3"):
        prbcas.evaluate(model, beam, solution=sol, wrench_estimate="tip")


def test_tip_protocol_on_a_fitted_model(ctr):
    """The continuum tip is not the chain's: 'tip' and 'ik' differ, position errors are shared."""
    beam, sol = ctr
    model = prbcas.fit_prb(beam, dof=3, solution=sol)
    ik = prbcas.evaluate(model, beam, solution=sol, wrench_estimate="ik")
    tip = prbcas.evaluate(model, beam, solution=sol, wrench_estimate="tip", details=True)
    assert tip["n_failed_tip"] == 0 and tip["n_used_force"] == len(sol)
    for key in ("e_x", "e_y", "e_theta"):
        assert tip[key] == ik[key]
    # the tip protocol's estimate reproduces the continuum tip through the chain (the definition)
    phi, w_hat, _ = tip_inverse(model, sol.tips)
    assert np.abs(model.tip(phi) - sol.tips).max() < 1e-8
    assert tip["per_load"]["wrench_estimate"] == pytest.approx(w_hat, abs=1e-12)


def test_results_are_plain_python_numbers(ctr):
    beam, sol = ctr
    e = prbcas.evaluate(prbcas.fit_prb(beam, dof=3, solution=sol), beam, solution=sol)

    def walk(v):
        if isinstance(v, dict):
            for x in v.values():
                walk(x)
        elif isinstance(v, (list, tuple)):
            for x in v:
                walk(x)
        else:
            assert v is None or type(v) in (float, int, str, bool), (v, type(v))

    walk(e)


def test_component_absent_from_the_loads_is_not_applicable():
    """No moment in the load set: e_m is None, never normalised by a made-up 1 N·mm."""
    beam = prbcas.Beam.catheter()
    loads = prbcas.LoadSet.grid(fx=(-0.004, 0.004, 3), fy=(-0.004, 0.004, 5), m=(0.0, 0.0, 1))
    sol = prbcas.solve_beams(beam, loads)
    e = prbcas.evaluate(prbcas.fit_prb(beam, dof=3, solution=sol), beam, solution=sol)
    assert e["e_m"] is None and e["normalisers"]["m"] is None and "e_m" in e["not_applicable"]
    assert e["e_fx"] is not None and e["e_fy"] is not None
    assert e["absolute_errors"]["m"] >= 0.0  # the estimate's moment is still reported, in N·mm


def _with_equilibrium(model, success, stable):
    """The model with its equilibrium replaced: the real one, with the flags given (injection)."""
    real = model.equilibrium

    def patched(W, guess=None, options=None):
        eq = real(W, guess=guess, options=options)
        return Equilibrium(eq.phi, eq.success & success, eq.residual, eq.tip, eq.stable & stable)

    model.equilibrium = patched
    return model


def test_unstable_equilibria_are_left_out_counted_and_warned(ctr):
    beam, sol = ctr
    N = len(sol)
    stable = np.ones(N, dtype=bool)
    stable[[2, 5, 11]] = False
    model = _with_equilibrium(prbcas.fit_prb(beam, dof=3, solution=sol), np.ones(N, dtype=bool), stable)
    with pytest.warns(LeftOutLoadsWarning, match="3 chain equilibrium failed or unstable"):
        e = prbcas.evaluate(model, beam, solution=sol, details=True)
    assert e["n_used"] == N - 3 and e["n_failed_equilibrium"] == 3 and e["n_unstable_equilibrium"] == 3
    # the means are over the stable loads only
    pl = e["per_load"]
    keep = stable
    assert e["e_x"] == pytest.approx(100 * np.abs(pl["tip"][keep, 0] - pl["prb_tip"][keep, 0]).mean() / beam.length,
                                     rel=1e-12)


def test_no_warning_when_nothing_is_left_out(ctr):
    beam, sol = ctr
    model = prbcas.fit_prb(beam, dof=3, solution=sol)
    with warnings.catch_warnings():
        warnings.simplefilter("error", LeftOutLoadsWarning)
        e = prbcas.evaluate(model, beam, solution=sol)
    assert e["n_used"] == len(sol) and all(e[k] is not None for k in ERROR_KEYS)


def test_evaluates_an_algorithm1_model_at_its_own_joints(ctr):
    """An Algorithm 1 model is evaluated at its joint arc lengths σ; its own equilibrium gives ŵ = w."""
    beam, sol = ctr
    m1 = prbcas.fit_prb_coupled(beam, dof=3, solution=sol, hessian="gauss-newton")
    e = prbcas.evaluate(m1, beam, solution=sol, wrench_estimate="equilibrium")
    assert max(e[k] for k in ("e_fx", "e_fy", "e_m")) < 1e-6  # percent
    assert e["n_used"] == len(sol)
