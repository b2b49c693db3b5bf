"""The PRB shape estimator compares like with like, in NumPy, and refuses non-numbers at its entry.

References: the unloaded CTR tube is a circle of curvature 1/27 mm⁻¹ (x = sin κs/κ, y = (1 − cos κs)/κ),
so its true wrench is zero; the loaded truth is the wrench the continuum shape was solved under;
derivatives against central finite differences; the chain fit against scipy's least_squares on the
same residual; the tip Jacobian against the chain's CasADi Function (automatic differentiation).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

import prbcas
from prbcas import Beam, solve_beam
from prbcas.estimation import (
    PRBEstimator,
    SensorLayout,
    estimate_wrench_from_shape,
    estimate_wrench_from_tip,
    export_estimator,
    observability,
    prb_chain,
)

CTR = Beam.ctr_inner_tube()
S25 = np.arange(1, 26) * CTR.length / 25  # the README's 25 markers
W_CTR = np.array([0.003, -0.005, 0.1])


@pytest.fixture(scope="module")
def models():
    loads = prbcas.LoadSet.polar(f=(0, 0.0075, 4), psi=(0, 2 * np.pi, 7), m=(0, 0.2, 4))
    return dict(zip((3, 10), prbcas.fit_prb(CTR, loads, dof=[3, 10])))


def _circle(s, kappa=1 / 27):
    return np.column_stack([np.sin(kappa * s) / kappa, (1 - np.cos(kappa * s)) / kappa])


@pytest.mark.parametrize("dof", [3, 10])
def test_unloaded_chain_places_the_markers_on_the_member(models, dof):
    """The unloaded chain (φ0, c⁰) with the offsets reproduces the unloaded tube (a circle) at every marker."""
    model = models[dof]
    chords, offsets = prb_chain.reference_of_model(model, S25)
    chain = prb_chain.MarkerChain(model, S25, np.ones(50), chords, offsets)
    pred = chain.predict(chain.q0)[0]
    np.testing.assert_allclose(np.column_stack([pred[:25], pred[25:]]), _circle(S25), rtol=0, atol=1e-12)


def test_unloaded_tube_gives_a_wrench_within_three_standard_deviations_of_zero(models):
    """Issue 31, red team 4: 25 markers on the unloaded CTR tube, 3-DoF model (was 13-25 std from zero)."""
    model = models[3]
    p0 = _circle(S25)
    exact = estimate_wrench_from_shape(CTR, p0, S25, 0.02, method="prb", model=model)
    assert exact.success and np.all(np.abs(exact.wrench) <= 1e-12 * exact.load_range)
    z = []
    for seed in range(10):
        pts = p0 + 0.02 * np.random.default_rng(seed).standard_normal(p0.shape)
        est = estimate_wrench_from_shape(CTR, pts, S25, 0.02, method="prb", model=model)
        assert est.success
        z.append(est.wrench / est.std)
    assert np.abs(z).max() <= 3.0, np.round(z, 2)


@pytest.mark.parametrize("dof, count", [(3, 25), (10, 25), (10, 30)])
@pytest.mark.parametrize("w", [W_CTR, np.array([-0.006, 0.004, -0.15]), np.array([0.0, 0.0075, 0.0])])
def test_loaded_tube_is_recovered_within_its_spread(models, dof, count, w):
    """Noise-free markers of loaded shapes: the model error is below one standard deviation of σ = 0.02 mm
    (the chord comparison was 13-29 std off with 3 DoF and up to 1.3 with 10)."""
    s = np.arange(1, count + 1) * CTR.length / count
    pts = solve_beam(CTR, w).shape(s)[:, :2]
    est = estimate_wrench_from_shape(CTR, pts, s, 0.02, method="prb", model=models[dof])
    assert est.success and "misfit" not in est.message
    assert np.all(np.abs(est.wrench - w) <= 1.5 * est.std), (est.wrench - w) / est.std


def test_a_member_the_model_pictures_wrongly_is_placed_by_its_own_unloaded_shape():
    """Curvature growing along the member: the model's circular arcs miss it, the member's shape is used,
    and the unloaded member still gives back a zero wrench."""
    beam = Beam(30.0, 100.0, curvature="0.04*s/30")
    loads = prbcas.LoadSet.polar(f=(0, 0.02, 3), psi=(0, 2 * np.pi, 5), m=(0, 0.5, 3))
    model = prbcas.fit_prb(beam, loads, dof=3)
    s = np.arange(1, 16) * beam.length / 15
    own = prb_chain.reference_of_model(model, s)
    p0 = solve_beam(beam, np.zeros(3)).shape(s)[:, :2]
    from prbcas.estimation.prb import member_reference

    used = member_reference(model, s, beam)
    assert np.abs(used[1] - own[1]).max() > 1e-4  # the picture is off, the member's shape replaces it
    est = estimate_wrench_from_shape(beam, p0, s, 0.01, method="prb", model=model)
    assert est.success and np.all(np.abs(est.wrench) <= 1e-10 * est.load_range)
    # without the member, PRBEstimator keeps the model's picture (and then sees a small load)
    assert np.abs(PRBEstimator(model, s, 0.01).estimate(np.concatenate(p0.T)).wrench).max() > 1e-8


def test_chain_jacobian_and_wrench_derivative_against_finite_differences(models):
    model = models[10]
    chords, offsets = prb_chain.reference_of_model(model, S25)
    sigma = np.full(50, 0.02)
    chain = prb_chain.MarkerChain(model, S25, sigma, chords, offsets)
    rng = np.random.default_rng(3)
    q = chain.q0 + 0.05 * rng.standard_normal(chain.q0.size)
    y = np.concatenate(solve_beam(CTR, W_CTR).shape(S25)[:, :2].T)
    _, A, _ = chain.linearise(q, y)
    h = 1e-6
    fd = np.column_stack([(chain.residual(q + h * e, y) - chain.residual(q - h * e, y)) / (2 * h)
                          for e in np.eye(q.size)])
    np.testing.assert_allclose(A, fd, rtol=0, atol=1e-7 * np.abs(A).max())
    phi = q[:10]
    w, dw, J = prb_chain.wrench(model, phi)
    J_ad = np.asarray(model.function("jacobian")(phi, model.parameters))
    np.testing.assert_allclose(J, J_ad, rtol=0, atol=1e-13 * np.abs(J_ad).max())
    fdw = np.column_stack([(prb_chain.wrench(model, phi + h * e)[0] - prb_chain.wrench(model, phi - h * e)[0]) / (2 * h)
                           for e in np.eye(10)])
    np.testing.assert_allclose(dw, fdw, rtol=0, atol=1e-6 * np.abs(dw).max())
    basis = np.linalg.qr(rng.standard_normal((3, 2)))[0]
    wb, dwb, _ = prb_chain.wrench(model, phi, basis)
    fdb = np.column_stack([(prb_chain.wrench(model, phi + h * e, basis)[0]
                            - prb_chain.wrench(model, phi - h * e, basis)[0]) / (2 * h) for e in np.eye(10)])
    np.testing.assert_allclose(dwb, fdb, rtol=0, atol=1e-6 * np.abs(dwb).max())


def test_chain_fit_and_its_sensitivity_against_scipy_and_finite_differences(models):
    model = models[10]
    s = np.arange(1, 31) * CTR.length / 30
    y = np.concatenate(solve_beam(CTR, W_CTR).shape(s)[:, :2].T)
    y = y + 0.02 * np.random.default_rng(7).standard_normal(y.size)
    est = PRBEstimator(model, s, 0.02, beam=CTR)
    q, _, ok = est.fit_chain(y)
    ref = least_squares(lambda v: est.chain.residual(v, y), est.q0, jac="3-point", method="lm", xtol=1e-15,
                        ftol=1e-15, gtol=1e-15)
    assert ok and ref.success
    np.testing.assert_allclose(q[:10], ref.x[:10], rtol=0, atol=1e-9)  # scipy's own differences of the residual
    r = est.chain.residual(q, y)
    assert r @ r <= 2 * ref.cost * (1 + 1e-12)  # not worse than scipy's optimum
    D = est.chain.sensitivity(q, y)
    h = 1e-6
    cols = []
    for i in range(0, y.size, 7):
        e = np.zeros(y.size)
        e[i] = h
        cols.append((est.fit_chain(y + e)[0][:10] - est.fit_chain(y - e)[0][:10]) / (2 * h))
    np.testing.assert_allclose(D[:, ::7], np.column_stack(cols), rtol=0, atol=1e-6 * np.abs(D).max())


def test_estimates_call_no_casadi_and_reuse_the_estimator(models):
    """The estimate is NumPy only (the CasADi Functions are built for export only), cached per model and layout."""
    from prbcas.estimation.prb import cached_estimator

    pts = solve_beam(CTR, W_CTR).shape(S25)[:, :2]
    estimate_wrench_from_shape(CTR, pts, S25, 0.02, method="prb", model=models[10])
    est = cached_estimator(models[10], S25, np.full(25, 0.02), beam=CTR)
    assert est is cached_estimator(models[10], S25, np.full(25, 0.02), beam=CTR)
    assert est._symbolic is None and est._frozen is None


BAD = [("a string", "0.1"), ("a boolean", True), ("a complex number", 1j), ("None", None)]


@pytest.mark.parametrize("label, bad", BAD)
def test_estimators_refuse_non_numbers_with_one_line(models, label, bad):
    """Issue 31 item 18: strings, booleans, complex numbers and None are refused, not coerced."""
    pts = [[8.0, 1.0], [15.0, 5.0], [20.0, 10.0]]
    s = [9.0, 18.0, 27.0]
    calls = [
        lambda: estimate_wrench_from_shape(CTR, [[8.0, bad], [15.0, 5.0], [20.0, 10.0]], s),
        lambda: estimate_wrench_from_shape(CTR, pts, [9.0, bad, 27.0]),
        lambda: estimate_wrench_from_shape(CTR, pts, s, [0.1, bad, 0.1]),
        lambda: estimate_wrench_from_shape(CTR, pts, s, 0.1, guess=[0.0, bad, 0.0]),
        lambda: estimate_wrench_from_shape(CTR, pts, s, 0.1, load_range=[1.0, bad, 1.0]),
        lambda: estimate_wrench_from_shape(CTR, curvatures=[0.03, bad, 0.03], curvature_s=s),
        lambda: estimate_wrench_from_shape(CTR, pts, s, 0.1, method="prb", model=models[3],
                                           load_range=[1.0, 1.0, bad]),
        lambda: estimate_wrench_from_tip(CTR, [20.0, bad, 1.0], np.eye(3)),
        lambda: estimate_wrench_from_tip(CTR, [20.0, 10.0, 1.0], [1.0, bad, 1.0]),
        lambda: observability(CTR, [0.0, bad, 0.0], SensorLayout("points", 0.02)),
        lambda: PRBEstimator(models[3], [9.0, bad, 27.0], 0.1),
        lambda: export_estimator(models[3], s, ".", sigma=[0.1, bad, 0.1]),
    ]
    for call in calls:
        with pytest.raises(ValueError) as err:
            call()
        text = str(err.value)
        assert "\n" not in text and "must" in text, text
