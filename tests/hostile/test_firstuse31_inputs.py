"""Hostile inputs refused at the API boundary with one clear line (issue 31, hostile 14 and 18).

* ``fit_prb_coupled(max_iter=...)`` outside IPOPT's range: a ValueError naming the range, before any
  solve and without IPOPT's option dump on stdout;
* ``PRBModel(...)``: strings, booleans, complex numbers, None and NaN in any numeric argument are
  refused (not coerced by NumPy: ``True`` would be a 1 mm segment).
"""

from __future__ import annotations

import numpy as np
import pytest

from prbcas import Beam, CoupledOptions, LoadSet, PRBModel, fit_prb_coupled
from prbcas.planar.fit.coupled_options import MAX_ITER

GOOD = {"lengths": [9.0, 9.0, 9.0], "stiffness": [100.0, 80.0, 60.0], "phi0": [0.3, 0.3, 0.3],
        "tip_offset": 0.1, "base_length": 0.0}


@pytest.mark.parametrize("max_iter", [10**12, MAX_ITER + 1, 2**31, np.int64(10**12), -1, 2.5, True, "40"])
def test_coupled_fit_refuses_a_budget_outside_the_range(max_iter, capfd):
    beam = Beam(27.0, 200.0, curvature=1 / 27)
    with pytest.raises(ValueError, match=rf"max_iter must be an integer in \[0, {MAX_ITER}\]") as info:
        fit_prb_coupled(beam, dof=2, loads=LoadSet.grid(fx=[0, 0.01, 2]), max_iter=max_iter)
    assert "\n" not in str(info.value)
    out, err = capfd.readouterr()
    assert out == "" and "ipopt" not in (out + err).lower()


@pytest.mark.parametrize("max_iter", [0, 1, MAX_ITER, np.int64(40)])
def test_coupled_options_keep_a_budget_in_the_range(max_iter):
    assert CoupledOptions(max_iter=max_iter).max_iter == int(max_iter)
    assert type(CoupledOptions(max_iter=max_iter).max_iter) is int


BAD_VALUES = {
    "a string": "9",
    "a boolean": True,
    "a complex number": 1 + 0j,
    "None": None,
    "NaN": float("nan"),
    "infinity": float("inf"),
}


@pytest.mark.parametrize("argument", list(GOOD))
@pytest.mark.parametrize("kind", list(BAD_VALUES))
def test_prb_model_refuses_non_real_numbers_in_every_numeric_argument(argument, kind):
    value = BAD_VALUES[kind]
    args = dict(GOOD)
    if isinstance(GOOD[argument], list):
        args[argument] = [GOOD[argument][0], value, GOOD[argument][2]]  # one bad entry among numbers
    else:
        args[argument] = value
    with pytest.raises(ValueError) as info:
        PRBModel(**args)
    message = str(info.value)
    assert message.startswith(argument) and "\n" not in message


@pytest.mark.parametrize("argument", ["lengths", "stiffness", "phi0"])
@pytest.mark.parametrize("value", ["9 9 9", np.array([True, True, True]), np.array([1, 2, 3], dtype=complex),
                                   None, np.array(["1", "2", "3"])])
def test_prb_model_refuses_a_whole_argument_of_the_wrong_kind(argument, value):
    with pytest.raises(ValueError, match=rf"^{argument} must be a list of numbers"):
        PRBModel(**{**GOOD, argument: value})


def test_prb_model_still_takes_numbers_of_every_real_type():
    model = PRBModel(np.array([9, 9, 9]), (np.float32(100), 80, np.int64(60)), [0.3, 0.3, 0.3], np.float64(0.1), 0)
    np.testing.assert_array_equal(model.stiffness, [100.0, 80.0, 60.0])
    assert model.lengths.dtype == float and model.tip_offset == 0.1
