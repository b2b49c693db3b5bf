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


def catheter_monte_carlo(w=W_ISSUE, load_range=RANGE, trials=200, seed=20260225):
    """Seeded noisy estimates of the catheter case, half from the unloaded start and half from the truth.

    Returns a dict: the noise-free estimate ``e0``, the normalised errors ``E`` (trials×3), estimates
    ``W``, reported stds ``SD``, resolved flags ``OB``, and the independent FD references: ``F``
    (Fisher information at w), ``C_post`` = (F + P)⁻¹, ``C_plain`` = F⁻¹, ``C_at`` (the posterior
    bound at the noise-free estimate) and ``pred``, the linear-Gaussian mean square of the
    normalised errors ((CFC)_jj + (C P w)_j²)/C_jj, ``bias`` = −C P w.
    """
    est = ContinuumEstimator(CATHETER, MESH)
    clean = _points(w)
    P = np.diag(np.asarray(load_range, float) ** -2.0)
    F = _fd_fisher(w)
    C_post = np.linalg.inv(F + P)
    e0 = est.fit(_obs(clean), np.zeros(3), load_range=load_range)
    C_at = np.linalg.inv(_fd_fisher(e0.wrench) + P) if e0.prior is not None else np.linalg.inv(_fd_fisher(e0.wrench))
    rng = np.random.default_rng(seed)
    E, W, SD, OB, same_start = [], [], [], [], []
    for k in range(trials):
        y = clean + SIGMA * rng.standard_normal(clean.size)
        fit = est.fit(_obs(y), w if k % 2 else np.zeros(3), load_range=load_range)
        assert fit.success, fit.message
        if k < 3:  # the other start gives the same estimate
            other = est.fit(_obs(y), np.zeros(3) if k % 2 else w, load_range=load_range)
            same_start.append(float(np.max(np.abs(other.wrench - fit.wrench) / fit.std)))
        E.append((fit.wrench - w) / fit.std)
        W.append(fit.wrench)
        SD.append(fit.std)
        OB.append(fit.observable)
    bias = -C_post @ P @ w if e0.prior is not None else np.zeros(3)
    C = C_post if e0.prior is not None else np.linalg.inv(F)
    pred = (np.diag(C @ F @ C) + bias**2) / np.diag(C)
    return dict(e0=e0, E=np.array(E), W=np.array(W), SD=np.array(SD), OB=np.array(OB), F=F, C_post=C_post,
                C_plain=np.linalg.inv(F), C_at=C_at, pred=pred, bias=bias, same_start=same_start)


def test_monte_carlo_straight_catheter_camera_points():
    """The issue's case: fx not resolved, (fy, m) resolved with normalised errors averaging 1.

    Every trial: all three components estimated (none held), the MAP estimate with the prior over the
    load range; 200 seeded trials, half from the unloaded start and half from the truth.
    """
    T = 200
    mc = catheter_monte_carlo(trials=T)
    e0, E, W, SD = mc["e0"], mc["E"], mc["W"], mc["SD"]
    # noise-free: recovered within the reported spread; the covariance is the FD posterior bound at ŵ
    assert e0.success and e0.prior is not None and e0.observable.tolist() == [False, True, True]
    assert np.all(np.abs(e0.wrench - W_ISSUE) <= e0.std), (e0.wrench - W_ISSUE) / e0.std
    np.testing.assert_allclose(e0.covariance, mc["C_at"], rtol=1e-4, atol=1e-6 * np.abs(mc["C_at"]).max())
    # fy's reported std lies between the fx-held bound (what the issue found, 11x below the plain bound)
    # and the prior-free one: the prior's information on fx, not a held fx, is what narrows it
    held = np.sqrt(np.linalg.inv(mc["F"][1:, 1:])[0, 0])
    assert 1.5 * held < e0.std[1] < np.sqrt(mc["C_plain"][1, 1]) / 5
    assert mc["OB"].tolist() == [[False, True, True]] * T and max(mc["same_start"]) <= 1e-6
    msq = (E**2).mean(axis=0)
    tol = 3 * np.sqrt(2 / T)
    assert np.all(np.abs(msq[1:] - 1) <= tol), msq  # resolved: fy, m
    # the reported std is the posterior bound (F + P)⁻¹ where the estimates lie (F at the noise-free
    # estimate; at the truth, fx = 4 mN instead of ~0, m's bound is 3 % larger)
    np.testing.assert_allclose(SD.mean(axis=0), np.sqrt(np.diag(mc["C_at"])), rtol=0.01)
    np.testing.assert_allclose(SD.mean(axis=0), np.sqrt(np.diag(mc["C_post"])), rtol=0.05)
    # the linear-Gaussian prediction of the mean square and of the bias, from F and P alone
    assert np.all(np.abs(msq - mc["pred"]) <= tol), (msq, mc["pred"])
    assert np.all(np.abs(W.mean(axis=0) - W_ISSUE - mc["bias"]) <= 4 * W.std(axis=0) / np.sqrt(T))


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


def test_noise_level_unknown_with_a_component_not_resolved():
    """σ not given, fx not resolved: σ̂² = RSS/(m − 3) at the reported estimate (RSS from solve_beam there),
    the same estimate as with σ = σ̂ given, from either start (an unweighted first fit used to wander)."""
    y = _points(W_ISSUE) + SIGMA * np.random.default_rng(8).standard_normal(50)
    pts = np.column_stack([y[:25], y[25:]])
    ests = [estimate_wrench_from_shape(CATHETER, pts, S25, None, mesh=MESH, load_range=RANGE, guess=g)
            for g in (None, W_ISSUE)]
    for est in ests:
        assert est.success and est.prior is not None and est.observable.tolist() == [False, True, True]
        rss = float(np.sum((y - _points(est.wrench)) ** 2))
        assert est.sigma_hat == pytest.approx(np.sqrt(rss / 47), rel=1e-5)
    assert np.all(np.abs(ests[1].wrench - ests[0].wrench) <= 1e-5 * ests[0].std)
    assert 0.7 < ests[0].sigma_hat / SIGMA < 1.3
    given = estimate_wrench_from_shape(CATHETER, pts, S25, ests[0].sigma_hat, mesh=MESH, load_range=RANGE)
    assert np.all(np.abs(given.wrench - ests[0].wrench) <= 1e-5 * given.std)
    np.testing.assert_allclose(given.std, ests[0].std, rtol=1e-5)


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


def plain_monte_carlo(w=W_ISSUE, trials=200, seed=20260225):
    """Normalised errors of the plain maximum-likelihood fit (no prior, nothing held) with its (JᵀJ)⁻¹."""
    from prbcas.estimation.gauss_newton import MAX_ITER, gauss_newton
    from prbcas.estimation.prior import covariance
    from prbcas.estimation.shape import _Problem

    est = ContinuumEstimator(CATHETER, MESH)
    clean = _points(w)
    rng = np.random.default_rng(seed)
    E, W = [], []
    for _ in range(trials):
        fit = gauss_newton(_Problem(est, _obs(clean + SIGMA * rng.standard_normal(clean.size))), np.zeros(3),
                           MAX_ITER)
        E.append((fit.w - w) / np.sqrt(np.diag(covariance(fit.J, est.scales))))
        W.append(fit.w)
    return np.array(E), np.array(W)


if __name__ == "__main__":  # the measured numbers: python tests/test_estimation_rule.py [trials]
    import sys

    T = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    E, W = plain_monte_carlo(trials=T)
    print(f"plain maximum likelihood, no prior, w = {W_ISSUE}: mean e^2 {np.round((E**2).mean(axis=0), 2)}; "
          f"fx from {W[:, 0].min():.3g} to {W[:, 0].max():.3g} N, fy from {W[:, 1].min():.3g} to {W[:, 1].max():.3g} N")
    for w in (W_ISSUE, np.array([0.0, 0.0005, 0.0]), np.array([-0.004, 0.0005, 0.0]),
              np.array([0.002, 0.003, -0.1]), np.array([0.008, 0.0005, 0.0]), RANGE.copy()):
        mc = catheter_monte_carlo(w, trials=T)
        e0, msq = mc["e0"], (mc["E"] ** 2).mean(axis=0)
        print(f"w = {w} N, N, N*mm; load range {RANGE}; {T} trials; estimate: "
              f"{'MAP' if e0.prior is not None else 'maximum likelihood'}; resolved {mc['OB'].mean(axis=0)}")
        print(f"  mean e^2 {np.round(msq, 3)} (predicted {np.round(mc['pred'], 3)}, 1 +- {3 * np.sqrt(2 / T):.2f})")
        print(f"  mean e {np.round(mc['E'].mean(axis=0), 3)}; noise-free (w_hat - w)/std "
              f"{np.round((e0.wrench - w) / e0.std, 3)}")
        print(f"  bias {mc['W'].mean(axis=0) - w} (predicted {mc['bias']})")
        print(f"  mean reported std {mc['SD'].mean(axis=0)}; posterior bound at w {np.sqrt(np.diag(mc['C_post']))}; "
              f"plain CRB at w {np.sqrt(np.diag(mc['C_plain']))}; "
              f"fx-held std of fy {np.sqrt(np.linalg.inv(mc['F'][1:, 1:])[0, 0]):.3g}")
        print(f"  sample std {mc['W'].std(axis=0, ddof=1)}")
