"""Bad input to estimate_contact_forces is refused at the boundary with a clear message, before any solve;
a contact the data cannot place is reported unresolved; contacts="auto" says how it chose."""

from __future__ import annotations

import numpy as np
import pytest
from test_contact_forces_reference import shoot

from prbcas import Beam, estimate_contact_forces, spatial

CATHETER = Beam.catheter()
S, EI = CATHETER.length, 17.185
ARCS = np.arange(1, 11) * S / 10
PTS = np.column_stack([ARCS, np.zeros(10)])


@pytest.mark.parametrize("kwargs, match", [
    ({"points": "abc"}, "points must be numeric"),
    ({"points": np.full((10, 2), np.nan)}, "finite"),
    ({"points": np.zeros((10, 3))}, r"shape \(m, 2\)"),
    ({"s": ARCS[:4]}, "one arc length per observation"),
    ({"sigma": -1.0}, "positive"),
    ({"contacts": 0}, "contacts must be"),
    ({"contacts": 1.5}, "contacts must be"),
    ({"contacts": True}, "contacts must be"),
    ({"contacts": "two"}, "contacts must be"),
    ({"tip": "loose"}, "tip must be"),
    ({"tip": [1.0, 2.0]}, "tip must be"),
    ({"tip": [np.nan, 0, 0]}, "finite"),
    ({"distributed": (0.0, "s")}, "distributed must be two numbers"),
    ({"distributed": (1.0, 2.0, 3.0)}, "distributed must be two numbers"),
    ({"method": "prb"}, "needs a fitted prbcas.PRBModel"),
    ({"method": "chain"}, "method must be"),
    ({"load_range": [1, -1, 1]}, "load_range"),
    ({"contacts": 4}, "12 unknowns, but the observations carry 10"),  # 5 points of known s: 10 values
])
def test_bad_input_is_refused(kwargs, match):
    args = {"points": PTS[:5], "s": ARCS[:5], "sigma": 0.02}
    args.update(kwargs)
    if "points" in kwargs and "s" not in kwargs:
        args["s"] = ARCS if np.shape(kwargs["points"])[:1] == (10,) else None
    with pytest.raises(ValueError, match=match):
        estimate_contact_forces(CATHETER, **args)


def test_contacts_beyond_the_observations_without_noise_level():
    """Unknown arcs count 1 value per point, and the noise level needs one more."""
    with pytest.raises(ValueError, match="one more to estimate the noise level"):
        estimate_contact_forces(CATHETER, PTS[:3], contacts=1)


def test_members_not_supported():
    rod = spatial.Rod.from_beam(CATHETER, 13.0)
    with pytest.raises(ValueError, match="spatial member"):
        estimate_contact_forces(rod, PTS, ARCS, 0.02)


def test_unresolved_contact_is_reported():
    """A contact force a thousandth of the noise's reach: its arc is not resolved and the result says so."""
    f = np.array([0.0, 1e-7])
    pts = shoot(S, EI, [25.0], [f])(ARCS)[:, :2]
    est = estimate_contact_forces(CATHETER, pts, ARCS, 0.02)
    assert not est.observable[0]
    assert est.prior is not None and "do not resolve the arc" in est.message
    assert est.std[0] > 0.5 * S / np.sqrt(12) * 0.75  # the posterior keeps most of the prior's spread


def test_auto_chooses_by_the_chi2_test_and_says_so():
    f = np.array([-0.005, 0.02])
    sk = np.linspace(1.0, 49.0, 25)
    kappa = shoot(S, EI, [30.0], [f])(sk)[:, 3]
    est = estimate_contact_forces(CATHETER, curvatures=kappa, curvature_s=sk, sigma_curvature=1e-6, contacts="auto")
    assert est.contacts == 1 and est.criterion.startswith("chi2 test")
    assert abs(est.arc[0] - 30.0) <= 1e-4 * S
    assert set(est.candidates) == {0, 1}


def test_covariance_is_ordered_per_contact():
    """The fit's unknowns are (arcs, forces, tip); the result is (s, fx, fy) per contact, then the tip."""
    from prbcas.estimation.contact_forces import _per_contact

    assert _per_contact(2, 9).tolist() == [0, 2, 3, 1, 4, 5, 6, 7, 8]
    assert _per_contact(1, 3).tolist() == [0, 1, 2]
