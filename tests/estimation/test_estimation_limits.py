"""Hostile input to the estimators: extreme noise levels, too many observations, provenance of every estimate.

References: the estimate at an ordinary σ (the least-squares solution does not depend on a common
scale of σ, and its covariance scales with σ²); the residual sum of squares of the fit with a given σ
for σ̂; wall-clock bounds for the refusals (nothing large is allocated before them).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

import prbcas
from prbcas import Beam, solve_beam
from prbcas.estimation import (
    PRBEstimator,
    SensorLayout,
    estimate_wrench_from_shape,
    estimate_wrench_from_tip,
    observability,
)
from prbcas.estimation.observations import MAX_SENSORS

CTR = Beam.ctr_inner_tube()
W_CTR = np.array([0.003, -0.005, 0.1])
S25 = np.arange(1, 26) * CTR.length / 25


@pytest.fixture(scope="module")
def clean():
    sol = solve_beam(CTR, W_CTR)
    return sol, CTR.curvature(S25) + sol.moment(S25) / CTR.EI(S25)


@pytest.mark.parametrize("sigma", [1e-300, 5e-324, 1e-101, 1e101, 1e300])
def test_extreme_sigma_is_refused_at_every_entry(clean, sigma):
    sol, kappa = clean
    with pytest.raises(ValueError, match="outside"):
        estimate_wrench_from_shape(CTR, curvatures=kappa, curvature_s=S25, sigma_curvature=sigma)
    with pytest.raises(ValueError, match="outside"):
        estimate_wrench_from_shape(CTR, sol.shape(S25)[:, :2], S25, sigma)
    with pytest.raises(ValueError, match="outside"):
        SensorLayout("points", sigma, 25)
    with np.errstate(over="ignore", under="ignore"):
        var = min(float(np.float64(sigma) ** 2), 1e308)
    if var > 0:  # the square of 1e-300 or 5e-324 is 0: not positive definite, refused as such
        with pytest.raises(ValueError, match="must lie in"):
            estimate_wrench_from_tip(CTR, sol.tip, np.full(3, var))
    else:
        with pytest.raises(ValueError, match="positive definite"):
            estimate_wrench_from_tip(CTR, sol.tip, np.full(3, var))


def test_sigma_at_the_ends_of_the_range_gives_the_right_answer(clean):
    """σ = 1e-90: the least-squares wrench of σ = 1e-4, std scaled by 1e-86, the misfit said;
    σ = 1e90: the data carry nothing, the posterior is the prior."""
    _, kappa = clean
    ref = estimate_wrench_from_shape(CTR, curvatures=kappa, curvature_s=S25, sigma_curvature=1e-4)
    assert ref.prior is None and ref.observable.all()
    tiny = estimate_wrench_from_shape(CTR, curvatures=kappa, curvature_s=S25, sigma_curvature=1e-90)
    assert tiny.success and tiny.prior is None
    np.testing.assert_allclose(tiny.wrench, ref.wrench, rtol=1e-9)
    np.testing.assert_allclose(tiny.std, ref.std * 1e-86, rtol=1e-6)
    assert np.isfinite(tiny.residual) and tiny.residual > 1e60 and "model misfit" in tiny.message
    assert np.all(np.isfinite(tiny.covariance)) and np.all(tiny.std > 0)
    huge = estimate_wrench_from_shape(CTR, curvatures=kappa, curvature_s=S25, sigma_curvature=1e90)
    assert huge.success and huge.prior is not None and not huge.observable.any()
    np.testing.assert_allclose(huge.std, huge.load_range, rtol=1e-12)
    assert np.all(np.abs(huge.wrench) <= 1e-60 * huge.load_range) and np.isfinite(huge.residual)


def test_too_many_observations_are_refused_before_allocating():
    big = 10**6
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match="limit of 10000"):
        estimate_wrench_from_shape(CTR, np.zeros((big, 2)), None, 0.02)
    with pytest.raises(ValueError, match="limit of 10000"):
        estimate_wrench_from_shape(CTR, curvatures=np.zeros(big), curvature_s=np.zeros(big), sigma_curvature=1e-4)
    with pytest.raises(ValueError, match="limit of 10000"):  # together over the limit
        estimate_wrench_from_shape(CTR, np.zeros((MAX_SENSORS, 2)), None, 0.02, curvatures=np.zeros(1),
                                   curvature_s=[1.0], sigma_curvature=1e-4)
    with pytest.raises(ValueError, match="limit of 10000"):
        observability(CTR, W_CTR, SensorLayout("points", 0.02, count=big))
    with pytest.raises(ValueError, match="limit of 10000"):
        SensorLayout("curvatures", 1e-4, 25).with_count(big)
    with pytest.raises(ValueError, match="limit of 10000"):
        observability(CTR, W_CTR, [SensorLayout("points", 0.02, count=MAX_SENSORS),
                                   SensorLayout("curvatures", 1e-4, count=1)])
    assert time.perf_counter() - t0 < 5.0


def test_many_points_cost_linear_memory():
    """2000 markers with unknown arc lengths: estimated in seconds (the dense quadrature was 4·10⁷ entries)."""
    beam = Beam.catheter()
    w = np.array([0.002, 0.003, -0.1])
    s = np.arange(1, 2001) * beam.length / 2000
    est = estimate_wrench_from_shape(beam, solve_beam(beam, w).shape(s)[:, :2], None, 0.02,
                                     mesh=prbcas.Mesh(intervals=8, degree=4))
    assert est.success and np.all(np.abs(est.wrench - w) <= 1e-8 * np.array([0.004, 0.004, 0.25]))


def _prb_model():
    loads = prbcas.LoadSet.polar(f=(0, 0.0075, 3), psi=(0, 2 * np.pi, 5), m=(0, 0.2, 3))
    return prbcas.fit_prb(CTR, loads, dof=3)


def test_provenance_has_the_same_shape_for_every_method(clean):
    """Every estimate says how it was made (method, estimate, prior, status, iterations, σ̂) with the same keys."""
    sol, kappa = clean
    rng = np.random.default_rng(5)
    pts = sol.shape(S25)[:, :2] + 0.02 * rng.standard_normal((25, 2))
    model = _prb_model()
    with pytest.raises(ValueError, match="outside"):
        PRBEstimator(model, S25, 1e-300)
    ests = [
        estimate_wrench_from_shape(CTR, pts, S25, None),
        estimate_wrench_from_shape(CTR, pts, S25, None, method="prb", model=model),
        estimate_wrench_from_shape(CTR, curvatures=kappa + 1e-4 * rng.standard_normal(25), curvature_s=S25),
        estimate_wrench_from_tip(CTR, sol.tip, np.diag([0.02, 0.02, 1e-3]) ** 2),
        estimate_wrench_from_tip(CTR, model.equilibrium(W_CTR).tip, np.diag([0.02, 0.02, 1e-3]) ** 2, method="prb",
                                 model=model),
    ]
    keys = set(ests[0].to_dict())
    assert {"method", "estimate", "prior", "load_range", "status", "iterations", "sigma_hat", "noise_estimated"} <= keys
    for e in ests:
        d = e.to_dict()
        assert set(d) == keys, e.method
        assert isinstance(d["iterations"], int) and d["iterations"] >= 1 and d["status"] == "success", e.method
        assert d["estimate"] in ("maximum likelihood", "MAP") and (d["prior"] is None) == (d["estimate"] != "MAP")
    for e in ests[:3]:  # no σ given: σ̂ reported, in the units of the observations
        assert e.noise_estimated and e.sigma_hat is not None and e.sigma_hat > 0
    assert ests[3].sigma_hat is None and ests[4].sigma_hat is None


def test_sigma_hat_of_the_continuum_estimator_is_the_residual_rms(clean):
    """σ̂² = RSS/(m − 3) with the RSS of the same fit at a given σ (both maximum likelihood here)."""
    _, kappa = clean
    noisy = kappa + 1e-4 * np.random.default_rng(11).standard_normal(25)
    given = estimate_wrench_from_shape(CTR, curvatures=noisy, curvature_s=S25, sigma_curvature=1e-4)
    free = estimate_wrench_from_shape(CTR, curvatures=noisy, curvature_s=S25)
    assert given.prior is None and free.prior is None
    rss = (given.residual * 1e-4) ** 2 * 25
    assert free.sigma_hat == pytest.approx(np.sqrt(rss / 22), rel=1e-8)
    assert free.to_dict()["sigma_hat"] == pytest.approx(free.sigma_hat)
