"""The PRB estimator and its exported C function follow the rule of prbcas.estimation.prior.

References: the data-only (maximum-likelihood) two-stage wrench of the same estimator with a load
range so wide that every component is resolved; its covariance by central finite differences of that
wrench in the observations (delta method, independent of the estimator's AD); the Bayesian update in
information form, C = (C0⁻¹ + diag(R)⁻²)⁻¹, ŵ = C C0⁻¹ ŵ0 (the estimator uses the covariance form).
"""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

import prbcas
from prbcas import Beam, solve_beam
from prbcas.estimation import PRBEstimator, estimate_wrench_from_shape, export_estimator
from prbcas.estimation.prior import RESOLVED_FRACTION

CTR = Beam.ctr_inner_tube()
W_CTR = np.array([0.003, -0.005, 0.1])
#: The paper's CTR range (V-B), as magnitudes.
CTR_RANGE = np.array([0.0075, 0.0075, 0.2])
WIDE = 1e6 * CTR_RANGE


@pytest.fixture(scope="module")
def model3():
    loads = prbcas.LoadSet.polar(f=(0, 0.0075, 4), psi=(0, 2 * np.pi, 7), m=(0, 0.2, 4))
    return prbcas.fit_prb(CTR, loads, dof=3)


def _y(s, noise=0.0, seed=0):
    sh = solve_beam(CTR, W_CTR).shape(s)[:, :2]
    y = np.concatenate([sh[:, 0], sh[:, 1]])
    return y + noise * np.random.default_rng(seed).standard_normal(y.size)


def _fd_data_covariance(est_wide, y, sigma, h=1e-7):
    G = np.zeros((3, y.size))
    for i in range(y.size):
        e = np.zeros(y.size)
        e[i] = h
        G[:, i] = (est_wide.estimate(y + e).wrench - est_wide.estimate(y - e).wrench) / (2 * h)
    return sigma**2 * G @ G.T


@pytest.mark.parametrize("count", [3, 6])  # at the joints (closed-form IK), and the chain fit
def test_prb_map_is_the_bayesian_update_of_the_data_estimate(model3, count):
    s = np.arange(1, count + 1) * CTR.length / count
    sigma = 0.05
    y = _y(s, sigma, seed=count)
    wide = PRBEstimator(model3, s, sigma, load_range=WIDE).estimate(y)
    assert wide.prior is None and wide.observable.all()
    C0 = _fd_data_covariance(PRBEstimator(model3, s, sigma, load_range=WIDE), y, sigma)
    np.testing.assert_allclose(wide.covariance, C0, rtol=1e-5)
    est = PRBEstimator(model3, s, sigma, load_range=CTR_RANGE).estimate(y)
    assert est.prior is not None and "MAP" in est.message and est.success
    P = np.diag(CTR_RANGE**-2.0)
    C = np.linalg.inv(np.linalg.inv(C0) + P)
    np.testing.assert_allclose(est.covariance, C, rtol=1e-5, atol=1e-9 * np.abs(C).max())
    np.testing.assert_allclose(est.wrench, C @ np.linalg.solve(C0, wide.wrench), rtol=1e-5,
                               atol=1e-9 * CTR_RANGE.max())
    assert est.observable.tolist() == (np.sqrt(np.diag(C)) <= RESOLVED_FRACTION * CTR_RANGE).tolist()
    # the same through the public entry
    pub = estimate_wrench_from_shape(CTR, np.column_stack([y[:count], y[count:]]), s, sigma, method="prb",
                                     model=model3, load_range=CTR_RANGE)
    np.testing.assert_allclose(pub.wrench, est.wrench, rtol=0, atol=1e-15)


def test_prb_resolved_is_the_plain_two_stage_estimate(model3):
    s = np.arange(1, 7) * CTR.length / 6
    y = _y(s)
    a = PRBEstimator(model3, s, 1e-4, load_range=CTR_RANGE).estimate(y)
    assert a.prior is None and a.observable.all()
    np.testing.assert_allclose(a.wrench, PRBEstimator(model3, s, 1e-4, load_range=WIDE).estimate(y).wrench,
                               rtol=0, atol=1e-15)


_C_MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
#include "est.h"
int main(int argc, char** argv) {
  casadi_real y[256], wr[3], phi[64], step, cov[9], obs[3], prior, w0[3];
  for (int i = 1; i < argc; ++i) y[i - 1] = strtod(argv[i], NULL);
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  est_full_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  const casadi_real** arg = calloc(sz_arg > 1 ? sz_arg : 1, sizeof(casadi_real*));
  casadi_real** res = calloc(sz_res > 7 ? sz_res : 7, sizeof(casadi_real*));
  casadi_int* iw = malloc(sizeof(casadi_int) * (sz_iw > 0 ? sz_iw : 1));
  casadi_real* w = malloc(sizeof(casadi_real) * (sz_w > 0 ? sz_w : 1));
  arg[0] = y; res[0] = wr; res[1] = phi; res[2] = &step; res[3] = cov; res[4] = obs; res[5] = &prior; res[6] = w0;
  int mem = est_full_checkout();
  if (est_full(arg, res, iw, w, mem)) return 3;
  est_full_release(mem);
  for (int i = 0; i < 3; ++i) printf("%.17g ", wr[i]);
  for (int i = 0; i < 9; ++i) printf("%.17g ", cov[i]);
  for (int i = 0; i < 3; ++i) printf("%.17g ", obs[i]);
  printf("%.17g\n", prior);
  return 0;
}
"""


@pytest.mark.parametrize("count, sigma, rng_", [(3, 0.05, CTR_RANGE), (6, 0.05, CTR_RANGE), (6, 1e-4, CTR_RANGE),
                                                (12, None, CTR_RANGE)])
def test_exported_c_estimator_applies_the_same_rule(tmp_path, model3, count, sigma, rng_):
    """C output (wrench, covariance, resolved flags, prior flag) = PRBEstimator.estimate, MAP and ML alike."""
    s = np.arange(1, count + 1) * CTR.length / count
    y = _y(s, 0.05, seed=10 + count)
    est = PRBEstimator(model3, s, sigma, load_range=rng_)
    ref = est.estimate(y)
    full = [np.asarray(v).ravel() for v in est.function_full(y)]
    assert full[2][0] < 1e-10  # the unrolled chain fit converged
    np.testing.assert_allclose(full[0], ref.wrench, rtol=1e-9, atol=1e-12 * CTR_RANGE.max())
    np.testing.assert_allclose(full[3].reshape(3, 3), ref.covariance, rtol=1e-8)
    assert full[4].astype(bool).tolist() == ref.observable.tolist()
    assert bool(full[5][0]) == (ref.prior is not None)
    paths = export_estimator(model3, s, tmp_path, sigma=sigma, name="est", load_range=rng_)
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    (tmp_path / "main.c").write_text(_C_MAIN)
    exe = tmp_path / "prog"
    proc = subprocess.run([cc, "-O1", "-std=c99", "-o", str(exe), "main.c", paths["c"], "-lm"],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = subprocess.run([str(exe), *[repr(float(v)) for v in y]], capture_output=True, text=True, check=True)
    got = np.array([float(v) for v in out.stdout.split()])
    np.testing.assert_allclose(got[:3], ref.wrench, rtol=1e-9, atol=1e-12 * CTR_RANGE.max())
    np.testing.assert_allclose(got[3:12].reshape(3, 3), ref.covariance, rtol=1e-8)  # symmetric: order-free
    assert got[12:15].astype(bool).tolist() == ref.observable.tolist() and bool(got[15]) == (ref.prior is not None)


def test_prb_sigma_hat_and_unknown_noise(model3):
    """σ not given: σ̂ from the chain fit's residual; with one marker per segment nothing to estimate it from."""
    s = np.arange(1, 13) * CTR.length / 12
    y = _y(s, 0.05, seed=4)
    free = PRBEstimator(model3, s, None, load_range=CTR_RANGE).estimate(y)
    given = PRBEstimator(model3, s, 1.0, load_range=CTR_RANGE).estimate(y)  # unit weights: residual = RSS
    dof = 24 - 6
    assert free.sigma_hat == pytest.approx(given.residual * np.sqrt(24 / dof), rel=1e-12)
    assert free.noise_estimated and free.to_dict()["sigma_hat"] == pytest.approx(free.sigma_hat)
    s3 = np.arange(1, 4) * CTR.length / 3
    exact = PRBEstimator(model3, s3, None).estimate(_y(s3, 0.05))
    assert exact.sigma_hat is None and not exact.observable.any() and np.isinf(exact.std).all()
    assert "no redundant marker" in exact.message
