"""Monte-Carlo of the contact estimator with noise, against the Cramér-Rao bound computed here.

The catheter of issue 25 (S = 50 mm, EI = 17.185 N·mm²), 25 camera points at known arcs, σ = 0.02 mm,
one contact f = (−5, 20) mN at s = 30 mm (the tip deflected 20 mm: every unknown resolved, so the
estimate is the maximum-likelihood one). The reference shapes come from the scipy shooting of
``test_contact_forces_reference`` (not prbcas's solvers); the Fisher information F = JᵀJ/σ² from
central finite differences of that shooting (steps 1e-3 of each unknown's size: truncation ~1e-6
relative, rounding ~1e-13/1e-3). Seeded; T trials.

What must hold (sampling errors of T trials):

* bias within 4 standard errors of the mean, per component (s, fx, fy);
* the normalised errors (θ̂ − θ)/std reported average 1 in mean square: T·mean(z²) within the
  0.1 %–99.9 % quantiles of χ²_T;
* the spread of the estimates near the Cramér-Rao bound: sample std / sqrt(F⁻¹)_jj within the
  0.1 %–99.9 % quantiles of sqrt(χ²_{T−1}/(T−1)), and the reported std within 2 % of the bound.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import chi2
from test_contact_forces_reference import shoot

from prbcas import Beam, estimate_contact_forces

CATHETER = Beam.catheter()
S, EI = CATHETER.length, 17.185
ARC, FORCE = 30.0, np.array([-0.005, 0.02])
S25 = np.arange(1, 26) * S / 25
SIGMA, T = 0.02, 24


def points(theta):
    at = shoot(S, EI, [theta[0]], [theta[1:3]])
    return at(S25)[:, :2]


def fisher(theta):
    """F = JᵀJ/σ² with J = d[x(s_i), y(s_i)]/d(s, fx, fy) by central differences of the shooting."""
    steps = np.array([1e-3 * S, 1e-3 * np.abs(theta[1:]).max(), 1e-3 * np.abs(theta[1:]).max()])
    cols = []
    for j, h in enumerate(steps):
        e = np.zeros(3)
        e[j] = h
        cols.append(((points(theta + e) - points(theta - e)) / (2 * h)).T.ravel())
    J = np.column_stack(cols) / SIGMA
    return J.T @ J


def test_monte_carlo_one_contact_camera_points():
    theta = np.r_[ARC, FORCE]
    clean = points(theta)
    crb = np.sqrt(np.diag(np.linalg.inv(fisher(theta))))
    rng = np.random.default_rng(20261221)
    est, z, reported = [], [], []
    for _ in range(T):
        e = estimate_contact_forces(CATHETER, clean + rng.normal(0.0, SIGMA, clean.shape), S25, SIGMA)
        assert e.success and e.observable.all(), e.message
        th = np.column_stack([e.arc, e.forces]).ravel()  # (s, fx, fy) per contact, as .std
        est.append(th)
        z.append((th - theta) / e.std)
        reported.append(e.std)
    est, z, reported = np.array(est), np.array(z), np.array(reported)
    se = est.std(axis=0, ddof=1) / np.sqrt(T)
    assert (np.abs(est.mean(axis=0) - theta) <= 4 * se).all(), (est.mean(axis=0) - theta, se)
    ms = (z**2).sum(axis=0)
    assert (ms >= chi2.ppf(1e-3, T)).all() and (ms <= chi2.ppf(1 - 1e-3, T)).all(), ms / T
    ratio = est.std(axis=0, ddof=1) / crb
    lo, hi = np.sqrt(chi2.ppf([1e-3, 1 - 1e-3], T - 1) / (T - 1))
    assert (ratio >= lo).all() and (ratio <= hi).all(), ratio
    assert np.allclose(reported.mean(axis=0), crb, rtol=0.02), (reported.mean(axis=0), crb)
