"""One numeric check at every public entry: booleans, strings, complex numbers and None are refused
with one line that says what the argument must be, never coerced (``[False, True, False]`` was the
wrench [0, 1, 0] N before)."""

from __future__ import annotations

import numpy as np
import pytest

import prbcas
from prbcas.spatial import Rod, SpatialLoadSet, solve_rod

NOT_NUMBERS = {
    "python bool": lambda n: [False] + [True] * (n - 1),
    "numpy bool": lambda n: [0.0] * (n - 1) + [np.True_],
    "numpy bool array": lambda n: np.ones(n, dtype=bool),
    "string": lambda n: ["1"] * n,
    "complex": lambda n: [1j] + [0.0] * (n - 1),
    "complex array": lambda n: np.zeros(n, dtype=complex),
    "None": lambda n: [0.0] * (n - 1) + [None],
}


@pytest.fixture(scope="module")
def beam():
    return prbcas.Beam.ctr_inner_tube()


@pytest.mark.parametrize("kind", sorted(NOT_NUMBERS))
def test_planar_wrench_of_non_numbers_is_refused(beam, kind):
    with pytest.raises(ValueError, match=r"wrench must be three numbers \[fx, fy, m\]"):
        prbcas.solve_beam(beam, NOT_NUMBERS[kind](3))


@pytest.mark.parametrize("kind", sorted(NOT_NUMBERS))
def test_spatial_wrench_of_non_numbers_is_refused(kind):
    with pytest.raises(ValueError, match=r"wrench must be six numbers \[fx, fy, fz, mx, my, mz\]"):
        solve_rod(Rod.ctr_inner_tube(), NOT_NUMBERS[kind](6))


@pytest.mark.parametrize("kind", sorted(NOT_NUMBERS))
def test_load_sets_of_non_numbers_are_refused(kind):
    with pytest.raises(ValueError, match="wrenches must be"):
        prbcas.LoadSet([NOT_NUMBERS[kind](3)])
    with pytest.raises(ValueError, match="wrenches must be"):
        SpatialLoadSet([NOT_NUMBERS[kind](6)])


def test_a_guess_of_non_numbers_is_refused(beam):
    n = prbcas.solve_beam(beam, [0.0, 0.0, 0.0]).z.size
    with pytest.raises(ValueError, match="guess must be an array of numbers"):
        prbcas.solve_beam(beam, [0.0, 0.001, 0.0], guess=[True] * n)


def test_numpy_numbers_and_integers_are_numbers(beam):
    a = prbcas.solve_beam(beam, [np.int64(0), np.float32(0.002), 0])
    b = prbcas.solve_beam(beam, [0.0, float(np.float32(0.002)), 0.0])
    assert a.success and np.array_equal(a.tip, b.tip)


def test_rod_takes_a_numpy_pair_like_a_list():
    a = Rod(27.0, np.array([88.0, 44.0]), 66.0)
    b = Rod(27.0, [88.0, 44.0], 66.0)
    np.testing.assert_array_equal(a.stiffness([0.0, 13.5]), b.stiffness([0.0, 13.5]))
    assert a.to_dict() == b.to_dict()
