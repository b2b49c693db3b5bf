"""The shared description of loads along a member (prbcas.core.member_loads) against hand sums."""

import numpy as np
import pytest

from prbcas.core.member_loads import (
    PLANAR,
    SPATIAL,
    LoadLayout,
    one_load,
    parse_distributed,
    parse_point_loads,
    weight_per_length,
)


def test_internal_force_is_tip_plus_loads_beyond_plus_distributed_integral():
    layout, p = one_load(100.0, PLANAR, [1, 2, 3], [(50, 0.5, -1, 2), (100, 1, 1, 1)], (0.01, "0.001*s"))
    n = layout.force_operator([0.0, 49.9, 50.0, 60.0, 100.0]) @ p
    # by hand: qx = 0.01 → 0.01 (100 − s); qy = 0.001 s → 0.0005 (100² − s²)
    for s, row in zip([0.0, 49.9, 50.0, 60.0, 100.0], n):
        beyond = np.array([0.5, -1.0]) * (s < 50) + np.array([1.0, 1.0]) * (s < 100)
        expect = np.array([1.0, 2.0]) + beyond + [0.01 * (100 - s), 0.0005 * (100**2 - s**2)]
        assert row == pytest.approx(expect, rel=1e-13, abs=1e-13)
    assert [a for a, _ in layout.moment_parameters()] == [100.0, 50.0, 100.0]
    assert p[layout.moment_parameters()[1][1]] == pytest.approx([2.0])


def test_profile_integral_against_closed_form():
    layout = LoadLayout(80.0, PLANAR, (), ("sin(s/10)", 0.0))
    s = np.array([0.0, 13.0, 79.0])
    assert layout.shape_integral(s)[:, 0] == pytest.approx(10 * (np.cos(s / 10) - np.cos(8.0)), rel=1e-12)


def test_load_set_forms_and_repeated_arcs_sum():
    arcs, vals = parse_point_loads({30.0: np.ones((4, 6)), 10: [1, 2, 3, 4, 5, 6]}, SPATIAL, 50.0, count=4)
    assert arcs.tolist() == [10.0, 30.0] and vals.shape == (4, 2, 6) and (vals[:, 1] == 1).all()
    assert (vals[:, 0] == [1, 2, 3, 4, 5, 6]).all()
    arcs, vals = parse_point_loads([(20, 1, 0, 0), (20, 2, 1, 0)], PLANAR, 50.0)
    assert arcs.tolist() == [20.0] and vals.tolist() == [[3.0, 1.0, 0.0]]
    shapes, coeffs = parse_distributed(np.ones((4, 3)), SPATIAL, 4)
    assert shapes == (1.0, 1.0, 1.0) and coeffs.shape == (4, 3)


@pytest.mark.parametrize("bad, match", [
    ([(0, 1, 1, 1)], r"in \(0, S\]"), ([(101, 1, 1, 1)], r"in \(0, S\]"), ([(50, np.nan, 1, 1)], "finite"),
    ([(50, True, 1, 1)], "bool"), ([(50, 1, 1)], "4 numbers")])
def test_bad_point_loads_one_line(bad, match):
    with pytest.raises(ValueError, match=match):
        one_load(100.0, PLANAR, [0, 0, 0], bad)


@pytest.mark.parametrize("bad, match", [((1, 2, 3), "2 components"), (("1/(s-50)", 0), "division by zero"),
                                        ((np.inf, 0), "finite"), ("abc", "2 components")])
def test_bad_distributed_one_line(bad, match):
    with pytest.raises(ValueError, match=match):
        one_load(100.0, PLANAR, [0, 0, 0], None, bad)


def test_weight_per_length_units():
    # 10 g/m under standard gravity: 0.0980665 N/m = 9.80665e-5 N/mm, downwards
    assert weight_per_length(0.01, (0, -2)) == pytest.approx([0.0, -9.80665e-5], rel=1e-15)
    with pytest.raises(ValueError, match="not all zero"):
        weight_per_length(0.01, (0, 0))


def test_mesh_knots_at_breakpoints():
    from prbcas.core.mesh import Mesh
    mesh = Mesh(4, 5)
    assert mesh.knots(100.0) == pytest.approx(np.linspace(0, 100, 5), abs=0)
    knots = mesh.knots(100.0, [25.0, 60.0, 30.0, 99.999, 26.0])
    for b in (25.0, 60.0, 30.0, 99.999, 26.0):
        assert np.isclose(knots, b, rtol=0, atol=1e-12).sum() == 1
    assert knots[0] == 0.0 and knots[-1] == 100.0 and (np.diff(knots) > 0).all()
    # a breakpoint near an interior knot moves it instead of adding an interval
    assert mesh.knots(100.0, [52.0]).size == 5
    with pytest.raises(ValueError, match="inside"):
        mesh.knots(100.0, [100.0])
