"""The tared tip protocol, the ``only`` restriction and round-off wrench components of prbcas.evaluate.

References: a model whose only error is a known constant tip offset (its base shifted by δ along x,
which translates every tip pose by (δ, 0, 0)); the no-load poses of the grid, where a tared tip
inverse must read ŵ = 0; evaluation on an explicitly built subset of loads; the cos/sin round-off
of the polar grid (|sin 2π| ≈ 2.4e-16) against a genuinely small component.
"""

from __future__ import annotations

import types
import warnings

import numpy as np
import pytest

import prbcas
from prbcas.planar.chain import UnobservableWrenchWarning
from prbcas.planar.chain.tip_ik import RESIDUAL_TOL, tip_inverse
from prbcas.planar.metrics import ROUND_OFF_REL, LeftOutLoadsWarning, tip_offset


@pytest.fixture(scope="module")
def ctr():
    beam = prbcas.Beam.ctr_inner_tube()
    grid = prbcas.LoadSet.polar(f=(0, 0.0075, 11), psi=(0, 2 * np.pi, 31), m=(0, 0.2, 20))
    idx = np.sort(np.random.default_rng(0).choice(len(grid), 60, replace=False))
    idx = np.union1d(idx, np.flatnonzero(np.all(grid.wrenches == 0, axis=1))[:2])  # two no-load wrenches
    sol = prbcas.solve_beams(beam, grid.subset(idx))
    return beam, sol, prbcas.fit_prb(beam, dof=3, solution=sol)


def _evaluate(*args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LeftOutLoadsWarning)
        warnings.simplefilter("ignore", UnobservableWrenchWarning)  # a straight catheter chain: fx unobservable
        return prbcas.evaluate(*args, **kw)


def test_tared_tip_protocol_beats_untared_for_algorithm_2_on_the_ctr_tube(ctr):
    """Algorithm 2, n = 3: its unloaded tip misses the tube's by ~(0.1, 0.06) mm; taring that offset
    must lower e_fx (the issue measured 7238 % → 1725 % at N = 341)."""
    beam, sol, model = ctr
    raw = _evaluate(model, beam, solution=sol, wrench_estimate="tip")
    tared = _evaluate(model, beam, solution=sol, wrench_estimate="tip", tare=True, details=True)
    d = np.asarray(tared["tip_offset"])
    np.testing.assert_allclose(d, model.tip(model.phi0) - sol.unloaded.tip, rtol=0, atol=1e-15)
    assert 0.05 < np.hypot(d[0], d[1]) < 0.5 and raw["tip_offset"] == [0.0, 0.0, 0.0]
    assert tared["e_fx"] < 0.5 * raw["e_fx"] and tared["e_fy"] < raw["e_fy"]
    # the position errors are forward predictions, not tared
    assert (tared["e_x"], tared["e_y"], tared["e_theta"]) == (raw["e_x"], raw["e_y"], raw["e_theta"])
    # at no load the tared measured tip is the model's own unloaded tip: ŵ = 0 (KKT residual 1e-9)
    pl = tared["per_load"]
    zero = np.flatnonzero(np.all(pl["wrench"] == 0, axis=1))
    assert zero.size >= 2 and pl["wrench_estimate_ok"][zero].all()
    assert np.abs(pl["wrench_estimate"][zero]).max() < 1e-6 * np.abs(pl["wrench"]).max()


def test_a_constant_tip_offset_is_all_that_taring_removes():
    """Independent construction: model B is model A with its base 0.3 mm longer, so every tip pose of
    B is A's plus (0.3, 0, 0). Tip poses of A's equilibria read through B: untared the wrench is far
    off, tared it comes back to the tip inverse's precision."""
    rng = np.random.default_rng(3)
    a = prbcas.PRBModel(np.full(3, 10.0), rng.uniform(20, 60, 3), rng.uniform(-0.1, 0.3, 3), 0.05, base_length=1.0)
    b = prbcas.PRBModel(a.lengths, a.stiffness, a.phi0, a.tip_offset, base_length=a.base_length + 0.3)
    np.testing.assert_allclose(b.tip(b.phi0) - a.tip(a.phi0), [0.3, 0.0, 0.0], atol=1e-12)
    W = np.column_stack([rng.uniform(-0.3, 0.3, 30), rng.uniform(-0.3, 0.3, 30), rng.uniform(-3, 3, 30)])
    eq = a.equilibrium(W)
    keep = eq.success & eq.stable
    assert keep.sum() >= 20
    measured = types.SimpleNamespace(unloaded=types.SimpleNamespace(tip=a.tip(a.phi0)))
    d = tip_offset(b, measured)
    np.testing.assert_allclose(d, [0.3, 0.0, 0.0], atol=1e-12)
    _, w_raw, ok_raw = tip_inverse(b, eq.tip[keep])
    _, w_tared, ok = tip_inverse(b, eq.tip[keep] + d)
    assert ok.all()
    scale = np.abs(W).max()
    # KKT residual <= 1e-9 relative, amplified by J's conditioning (< 1e3 here)
    assert np.abs(w_tared - W[keep]).max() <= 1e3 * RESIDUAL_TOL * scale
    assert np.abs(w_raw - W[keep])[ok_raw].max() > 1e-2 * scale


def test_only_is_evaluation_on_that_subset(ctr):
    beam, sol, model = ctr
    mask = np.zeros(len(sol), dtype=bool)
    mask[::3] = True
    sub = prbcas.solve_beams(beam, sol.loads.subset(np.flatnonzero(mask)))
    for kw in ({"wrench_estimate": "ik"}, {"wrench_estimate": "tip", "tare": True}):
        a = _evaluate(model, beam, solution=sol, only=mask, **kw)
        b = _evaluate(model, beam, solution=sub, **kw)
        assert a["n_loads"] == b["n_loads"] == int(mask.sum())
        for key in ("e_x", "e_y", "e_theta", "e_fx", "e_fy", "e_m"):
            assert a[key] == pytest.approx(b[key], rel=1e-9, abs=1e-12), key


@pytest.mark.parametrize("only, match", [([True, False], "boolean mask"), ("all", "boolean mask"),
                                         (None, None)])
def test_only_and_tare_are_checked(ctr, only, match):
    beam, sol, model = ctr
    if match is None:
        with pytest.raises(ValueError, match="applies to wrench_estimate='tip'"):
            prbcas.evaluate(model, beam, solution=sol, tare=True)
        with pytest.raises(ValueError, match="selects no load"):
            prbcas.evaluate(model, beam, solution=sol, only=np.zeros(len(sol), dtype=bool))
        with pytest.raises(ValueError, match="tare must be"):
            prbcas.evaluate(model, beam, solution=sol, wrench_estimate="tip", tare="yes")
        return
    with pytest.raises(ValueError, match=match):
        prbcas.evaluate(model, beam, solution=sol, only=np.asarray(only))


@pytest.mark.parametrize("theta_scale", [np.inf, -np.inf, np.nan, -1.0, 0.0, True, "1"])
def test_theta_scale_must_be_a_positive_finite_angle(ctr, theta_scale):
    beam, sol, model = ctr
    with pytest.raises(ValueError, match="theta_scale must be a positive finite angle"):
        prbcas.evaluate(model, beam, solution=sol, theta_scale=theta_scale)


@pytest.fixture(scope="module")
def catheter():
    beam = prbcas.Beam.catheter()
    return beam, prbcas.fit_prb(beam, dof=3, loads=prbcas.LoadSet.grid(fx=(-0.004, 0.004, 3), fy=(-0.004, 0.004, 3)))


@pytest.mark.parametrize("psi, round_off", [((0.0, 2 * np.pi, 3), "e_fy"), ((0.0, np.pi, 2), "e_fy"),
                                            ((np.pi / 2, 3 * np.pi / 2, 2), "e_fx"),
                                            ((-np.pi / 2, np.pi / 2, 2), "e_fx")])
def test_a_cos_sin_round_off_component_is_not_applicable(catheter, psi, round_off):
    """Polar grids whose fx or fy is f·cos/sin of a multiple of π/2: |that component| ~ 1e-16·f, the
    round-off of the other; its error must be None (not a 1e14 % error), the other's a number."""
    beam, model = catheter
    loads = prbcas.LoadSet.polar(f=(0.001, 0.004, 2), psi=psi, m=(0.0, 0.1, 2))
    W = loads.wrenches
    col = {"e_fx": 0, "e_fy": 1}[round_off]
    assert 0 < np.abs(W[:, col]).max() < 1e-15 * np.abs(W[:, 1 - col]).max()  # the grid is what it claims
    for normaliser in ("max", "range"):
        e = _evaluate(model, beam, loads, force_normaliser=normaliser)
        assert e[round_off] is None and round_off in e["not_applicable"]
        assert e["normalisers"][round_off[2:]] is None
        other = "e_fy" if round_off == "e_fx" else "e_fx"
        assert isinstance(e[other], float) and isinstance(e["e_m"], float)
        assert e["absolute_errors"][round_off[2:]] is not None


def test_a_small_but_real_component_stays_applicable(catheter):
    """fy = 1e-9·fx is small, but 1e3 above ROUND_OFF_REL: a load, kept."""
    beam, model = catheter
    fx = np.array([0.001, 0.002, 0.004])
    loads = prbcas.LoadSet(np.column_stack([fx, 1e-9 * fx, np.zeros(3)]))
    e = _evaluate(model, beam, loads)
    assert 1e-9 > ROUND_OFF_REL * 1e2
    assert isinstance(e["e_fy"], float) and e["e_m"] is None
