"""The PRB fast path of the contact estimator (method="prb"): the chain's torques of a point force, and the
estimate on a chain against the continuum truth.

* τ = J_c(φ)ᵀf against central differences of the potential f·p_c(φ), p_c the point of the chain's own
  kinematics (``PRBModel.joints``) at the contact's fraction of its link; its derivatives in φ and s_c
  against central differences of τ (step 1e-6: error ~1e-10).
* A Hencky bar chain of the catheter (20 links of h = S/20 with a rigid base h/2, joint stiffness EI/h)
  estimating one contact from noise-free points of the scipy shooting: the chain's model error must lie
  within twice the spread the estimator reports at σ = 0.02 mm (measured: 0.7, 1.1 and 1.3 std).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_contact_forces_reference import shoot

from prbcas import Beam, PRBModel, estimate_contact_forces
from prbcas.estimation.contact_prb import ChainContactProblem
from prbcas.estimation.observations import Observations

CATHETER = Beam.catheter()
S, EI, N = 50.0, 17.185, 20
H = S / N
CHAIN = PRBModel([H] * (N - 1) + [H / 2], [EI / H] * N, [0.0] * N, base_length=H / 2)
S25 = np.arange(1, 26) * S / 25


def _problem():
    obs = Observations.build(S, np.zeros((25, 2)), S25, 0.02, None, None, None)
    return ChainContactProblem(CHAIN, obs, 1, False, np.zeros(3))


def test_point_force_torques_against_the_chain_kinematics():
    pr = _problem()
    phi = np.random.default_rng(0).normal(0.0, 0.1, N)
    arc, f = 27.3, np.array([0.003, -0.007])
    tau, dtau, _, dts = pr._point_torques(phi, np.array([arc]), f[None])

    def point(ph):
        j = CHAIN.joints(ph)  # [base, end of the rigid base, joints 2..n, tip]
        ends = CHAIN.base_length + np.r_[0.0, np.cumsum(CHAIN.lengths)]
        i = int(np.searchsorted(ends, arc) - 1)
        t = (arc - ends[i]) / CHAIN.lengths[i]
        return j[i + 1] + t * (j[i + 2] - j[i + 1])

    e = 1e-6
    fd = np.array([(f @ point(phi + d) - f @ point(phi - d)) / (2 * e) for d in np.eye(N) * e])
    assert np.abs(tau - fd).max() <= 1e-8 * np.abs(tau).max()
    fd2 = np.array([(pr._point_torques(phi + d, np.array([arc]), f[None])[0]
                     - pr._point_torques(phi - d, np.array([arc]), f[None])[0]) / (2 * e) for d in np.eye(N) * e]).T
    assert np.abs(dtau - fd2).max() <= 1e-8 * np.abs(dtau).max()
    fds = (pr._point_torques(phi, np.array([arc + e]), f[None])[0]
           - pr._point_torques(phi, np.array([arc - e]), f[None])[0]) / (2 * e)
    assert np.abs(dts[:, 0] - fds).max() <= 1e-8 * np.abs(fds).max()


def test_chain_estimate_within_its_model_error():
    f = np.array([-0.005, 0.02])
    pts = shoot(S, EI, [30.0], [f])(S25)[:, :2]
    est = estimate_contact_forces(CATHETER, pts, S25, 0.02, method="prb", model=CHAIN)
    assert est.success and est.method == "prb" and est.prior is None, est.message
    err = np.r_[est.arc - 30.0, (est.forces - f).ravel()]
    assert (np.abs(err) <= 2 * est.std).all(), (err, est.std)


@pytest.mark.parametrize("kwargs, match", [
    ({"s": None}, "known arcs"),
    ({"distributed": (0.0, -1e-4)}, "distributed load"),
    ({"model": "chain.json"}, "fitted prbcas.PRBModel"),
])
def test_prb_limits_are_stated(kwargs, match):
    args = {"points": np.column_stack([S25, np.zeros(25)]), "s": S25, "sigma": 0.02, "method": "prb", "model": CHAIN}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        estimate_contact_forces(CATHETER, **args)
