"""Honest estimates: nothing held, the rule of prbcas.estimation.prior (load range, prior, resolved).

References, all independent of the estimators' own Jacobians and formulas:

* Fisher information F = JᵀJ from central finite differences of ``prbcas.solve_beam`` shapes; the
  plain Cramér-Rao bound F⁻¹ and the posterior bound (F + diag(R)⁻²)⁻¹ (information form, where the
  estimators use an SVD of the stacked Jacobian or the Kalman covariance form);
* a seeded Monte-Carlo of 200 noisy estimates on the issue's case (straight catheter, 25 camera
  points, σ = 0.02 mm, w = (4 mN, 0.5 mN, 0), load range (4 mN, 4 mN, 0.25 N·mm));
* for the PRB estimator, finite differences of its data-only (maximum-likelihood) wrench and the
  Bayesian update in information form.
"""

from __future__ import annotations

import numpy as np
import pytest

from prbcas import Beam, Mesh, solve_beam
from prbcas.estimation import ContinuumEstimator, estimate_wrench_from_shape, observability
from prbcas.estimation.observations import Observations
from prbcas.estimation.prior import RESOLVED_FRACTION

CATHETER = Beam.catheter()
#: 8 intervals of degree 4: the shapes at the markers differ from the default mesh's by 1.4e-11 mm,
#: 1e-9 of σ; data and model share the mesh, so the estimator's statistics do not depend on it.
MESH = Mesh(intervals=8, degree=4)
S25 = np.arange(1, 26) * CATHETER.length / 25
SIGMA = 0.02
W_ISSUE = np.array([0.004, 0.0005, 0.0])
#: The paper's catheter range (V-A): |f| <= 4 mN, |m| <= 0.25 N·mm.
RANGE = np.array([0.004, 0.004, 0.25])


def _points(w, mesh=MESH):
    sh = solve_beam(CATHETER, w, mesh).shape(S25)
    return np.concatenate([sh[:, 0], sh[:, 1]])


def _fd_fisher(w, mesh=MESH, h=(1e-6, 1e-6, 1e-5)):
    """F = JᵀJ/σ² with J the central differences of solve_beam points at w."""
    sol = solve_beam(CATHETER, w, mesh)
    J = np.zeros((2 * S25.size, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h[j]
        plus = solve_beam(CATHETER, w + e, mesh, guess=sol.z).shape(S25)
        minus = solve_beam(CATHETER, w - e, mesh, guess=sol.z).shape(S25)
        d = plus[:, :2] - minus[:, :2]
        J[:, j] = np.concatenate([d[:, 0], d[:, 1]]) / (2 * h[j])
    return J.T @ J / SIGMA**2


def _obs(y):
    return Observations.build(CATHETER.length, np.column_stack([y[:25], y[25:]]), S25, SIGMA)


def test_monte_carlo_straight_catheter_camera_points():
    """The issue's case: fx not resolved, (fy, m) resolved with normalised errors averaging 1.

    Every trial: all three components estimated (none held), the MAP estimate with the prior over the
    load range; 200 seeded trials, half from the unloaded start and half from the truth.
    """
    T = 200
    est = ContinuumEstimator(CATHETER, MESH)
    clean = _points(W_ISSUE)
    P = np.diag(RANGE**-2.0)
    F = _fd_fisher(W_ISSUE)
    C_post, C_plain = np.linalg.inv(F + P), np.linalg.inv(F)
    # noise-free: recovered within the reported spread; the covariance is the FD posterior bound at ŵ
    e0 = est.fit(_obs(clean), np.zeros(3), load_range=RANGE)
    assert e0.success and e0.prior is not None and e0.observable.tolist() == [False, True, True]
    assert np.all(np.abs(e0.wrench - W_ISSUE) <= e0.std), (e0.wrench - W_ISSUE) / e0.std
    C_at = np.linalg.inv(_fd_fisher(e0.wrench) + P)
    np.testing.assert_allclose(e0.covariance, C_at, rtol=1e-4, atol=1e-6 * np.abs(C_at).max())
    # fy's reported std lies between the prior-free and the fx-held bounds (the issue's 11x was the held one)
    assert np.sqrt(1.0 / F[1, 1]) < e0.std[1] < np.sqrt(C_plain[1, 1])
    rng = np.random.default_rng(20260225)
    E, W, SD = [], [], []
    for k in range(T):
        y = clean + SIGMA * rng.standard_normal(clean.size)
        fit = est.fit(_obs(y), W_ISSUE if k % 2 else np.zeros(3), load_range=RANGE)
        assert fit.success and fit.prior is not None, fit.message
        assert fit.observable.tolist() == [False, True, True], fit.std / RANGE
        if k < 3:  # the other start gives the same estimate
            other = est.fit(_obs(y), np.zeros(3) if k % 2 else W_ISSUE, load_range=RANGE)
            assert np.all(np.abs(other.wrench - fit.wrench) <= 1e-6 * fit.std)
        E.append((fit.wrench - W_ISSUE) / fit.std)
        W.append(fit.wrench)
        SD.append(fit.std)
    E, W, SD = np.array(E), np.array(W), np.array(SD)
    msq = (E**2).mean(axis=0)
    tol = 3 * np.sqrt(2 / T)
    assert np.all(np.abs(msq[1:] - 1) <= tol), msq  # resolved: fy, m
    # the reported std is the posterior bound (F + P)⁻¹ where the estimates lie (F at the noise-free
    # estimate; at the truth, fx = 4 mN instead of ~0, m's bound is 3 % larger)
    np.testing.assert_allclose(SD.mean(axis=0), np.sqrt(np.diag(C_at)), rtol=0.01)
    np.testing.assert_allclose(SD.mean(axis=0), np.sqrt(np.diag(C_post)), rtol=0.05)
    # linear-Gaussian prediction of the mean square, from F and P alone: ((CFC)_jj + (CPw)_j²)/C_jj
    bias = -C_post @ P @ W_ISSUE
    pred = (np.diag(C_post @ F @ C_post) + bias**2) / np.diag(C_post)
    assert np.all(np.abs(msq - pred) <= tol), (msq, pred)
    assert np.all(np.abs(W.mean(axis=0) - W_ISSUE - bias) <= 4 * W.std(axis=0) / np.sqrt(T))


def test_resolved_everywhere_is_maximum_likelihood_with_the_plain_bound():
    """A large deflection (4, 4 mN, 0.25 N·mm): every component resolved, no prior, exact round trip."""
    w = RANGE.copy()
    est = estimate_wrench_from_shape(CATHETER, np.column_stack([_points(w)[:25], _points(w)[25:]]), S25, SIGMA,
                                     mesh=MESH, load_range=RANGE)
    assert est.success and est.prior is None and est.observable.all()
    assert "maximum likelihood" in est.message and est.to_dict()["estimate"] == "maximum likelihood"
    assert np.all(np.abs(est.wrench - w) <= 1e-8 * RANGE)
    crb = np.linalg.inv(_fd_fisher(w))
    np.testing.assert_allclose(est.covariance, crb, rtol=1e-4, atol=1e-6 * np.abs(crb).max())
    assert np.all(est.std <= RESOLVED_FRACTION * RANGE)
    ob = observability(CATHETER, w, prbcas_layout(), MESH)
    np.testing.assert_allclose(ob.covariance, crb, rtol=1e-4, atol=1e-6 * np.abs(crb).max())


def prbcas_layout():
    from prbcas.estimation import SensorLayout

    return SensorLayout("points", SIGMA, s=tuple(S25))


def test_load_range_is_checked_and_recorded():
    y = _points(W_ISSUE)
    pts = np.column_stack([y[:25], y[25:]])
    for bad in ([1.0, 2.0], [1.0, -1.0, 1.0], [1.0, np.inf, 1.0], "wide"):
        with pytest.raises(ValueError, match="load_range"):
            estimate_wrench_from_shape(CATHETER, pts, S25, SIGMA, load_range=bad, mesh=MESH)
    est = estimate_wrench_from_shape(CATHETER, pts, S25, SIGMA, load_range=RANGE, mesh=MESH)
    d = est.to_dict()
    assert d["estimate"] == "MAP" and d["prior"]["std"] == pytest.approx(RANGE.tolist())
    assert d["load_range"] == pytest.approx(RANGE.tolist()) and d["observable"] == {"fx": False, "fy": True, "m": True}
    # a wider range: the prior is weaker, fx's posterior std grows with it and fy's with it
    wide = estimate_wrench_from_shape(CATHETER, pts, S25, SIGMA, load_range=4 * RANGE, mesh=MESH)
    assert wide.std[0] > 3 * est.std[0] and wide.std[1] > est.std[1]
