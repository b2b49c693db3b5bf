"""Loads along a spatial rod: the tip-only path unchanged, zero loads change nothing, bad input in one line."""

from __future__ import annotations

import math

import numpy as np
import pytest

from prbcas import Mesh
from prbcas.spatial import Rod, SpatialLoadSet, gravity_load, solve_rod, solve_rods
from prbcas.spatial.collocation import RodCollocation

ROD = Rod.ctr_inner_tube()
S = ROD.length
W = np.array([0.01, -0.02, 0.015, 0.03, 0.0, -0.02])


def test_tip_only_runs_todays_path_bit_for_bit():
    """No loads along (None or empty) is the tip-wrench collocation itself: the same unknowns, bit for bit."""
    ref = solve_rod(ROD, W, solver="newton")
    assert isinstance(ref.collocation, RodCollocation)
    for kwargs in ({"point_loads": None, "distributed": None}, {"point_loads": []}):
        sol = solve_rod(ROD, W, solver="newton", **kwargs)
        assert isinstance(sol.collocation, RodCollocation) and sol.parameters is None
        assert np.array_equal(sol.z, ref.z)
    batch = solve_rods(ROD, SpatialLoadSet(np.vstack([W, 0.5 * W])))
    plain = solve_rods(ROD, np.vstack([W, 0.5 * W]))
    assert np.array_equal(batch.Z, plain.Z, equal_nan=True)
    assert isinstance(batch.collocation, RodCollocation)


@pytest.mark.parametrize("kwargs", [{"point_loads": [(0.4 * S, 0, 0, 0, 0, 0, 0)]},
                                    {"distributed": (0.0, 0.0, 0.0)},
                                    {"point_loads": [(0.25 * S, 0, 0, 0, 0, 0, 0), (S, 0, 0, 0, 0, 0, 0)],
                                     "distributed": ("0*s", 0.0, 0.0)}])
def test_zero_loads_along_change_nothing_beyond_round_off(kwargs):
    ref = solve_rod(ROD, W, solver="newton")
    sol = solve_rod(ROD, W, solver="newton", **kwargs)
    assert sol.success, sol.message
    assert not isinstance(sol.collocation, RodCollocation)  # the loaded equations were solved
    assert np.abs(sol.tip_position - ref.tip_position).max() <= 1e-12 * S
    assert np.abs(sol.tip_rotation - ref.tip_rotation).max() <= 1e-12
    s = np.linspace(0, S, 7)
    assert np.abs(sol.moment(s) - ref.moment(s)).max() <= 1e-11 * np.abs(ref.moment(s)).max()


def test_the_solution_records_its_loads():
    sol = solve_rod(ROD, W, solver="newton", point_loads=[(9.0, 0, 0, 0.01, 0, 0, 0), (9.0, 0.01, 0, 0, 0, 0, 0)],
                    distributed=(0.0, "1e-4*s", -1e-4))
    assert sol.success, sol.message
    [(s, w)] = sol.point_loads  # repeated arcs add up
    assert s == 9.0 and np.array_equal(w, [0.01, 0, 0.01, 0, 0, 0])
    qx, qy, qz = sol.distributed
    assert qx == 0.0 and qz == -1e-4 and qy.text == "1e-4*s"
    assert np.array_equal(sol.wrench, W)


BAD = [
    ({"point_loads": [(0.0, 0, 0, 0.01, 0, 0, 0)]}, "arc position must be in (0, S]"),
    ({"point_loads": [(-1.0, 0, 0, 0.01, 0, 0, 0)]}, "arc position must be in (0, S]"),
    ({"point_loads": [(S * 1.01, 0, 0, 0.01, 0, 0, 0)]}, "arc position must be in (0, S]"),
    ({"point_loads": [(5.0, 0, math.nan, 0, 0, 0, 0)]}, "finite"),
    ({"point_loads": [(5.0, 0, 0, math.inf, 0, 0, 0)]}, "finite"),
    ({"point_loads": [(math.nan, 0, 0, 0.01, 0, 0, 0)]}, "finite"),
    ({"point_loads": [(5.0, 0, 0, 0.01)]}, "7 numbers"),
    ({"point_loads": [(5.0, 0, 0, "x", 0, 0, 0)]}, "point load"),
    ({"distributed": (0.0, 0.01)}, "3 components"),
    ({"distributed": (0.0, math.inf, 0.0)}, "finite"),
    ({"distributed": (0.0, "1/(s - 5)", 0.0)}, "qy"),
    ({"distributed": ("log(s)", 0.0, 0.0)}, "qx"),
    ({"distributed": 0.01}, "3 components"),
]


@pytest.mark.parametrize("kwargs, words", BAD, ids=[str(i) for i in range(len(BAD))])
def test_bad_loads_along_fail_in_one_line(kwargs, words):
    with pytest.raises(ValueError) as info:
        solve_rod(ROD, W, solver="newton", **kwargs)
    text = str(info.value)
    assert "\n" not in text and words in text, text


@pytest.mark.parametrize("point_loads, distributed, words", [
    ({5.0: np.zeros((3, 6))}, None, "(2, 6) array"),
    ({5.0: np.zeros((2, 5))}, None, "(2, 6) array"),
    ({S + 1.0: np.zeros(6)}, None, "(0, S]"),
    (None, np.zeros((3, 3)), "(2, 3) array"),
    (None, np.full((2, 3), np.nan), "finite"),
])
def test_bad_load_sets_fail_in_one_line(point_loads, distributed, words):
    with pytest.raises(ValueError) as info:
        solve_rods(ROD, SpatialLoadSet(np.vstack([W, W]), point_loads=point_loads, distributed=distributed))
    text = str(info.value)
    assert "\n" not in text and words in text, text


def test_gravity_from_the_tube_density():
    """q = ρ·π(D² − d²)/4·g along the direction; a rod without a density is refused in one line."""
    rod = Rod.tube(100.0, 60e3, 0.5, density=6450.0, poisson=0.3)
    q = gravity_load(rod, (0.0, 3.0, -4.0))
    weight = 6450.0 * math.pi * 0.5e-3**2 / 4 * 9.80665 / 1000.0  # N/mm
    np.testing.assert_allclose(q, [0.0, 0.6 * weight, -0.8 * weight], rtol=1e-14)
    sol = solve_rod(rod, np.zeros(6), solver="newton", distributed=q, mesh=Mesh(intervals=8))
    assert sol.success, sol.message
    # small deflection: the uniform load's q L⁴/(8EI) along the weight's direction
    EI = float(rod.stiffness([0.0])[0, 0])
    np.testing.assert_allclose(sol.tip_position[1:], np.array(q[1:]) * 100.0**4 / (8 * EI), rtol=2e-2)
    with pytest.raises(ValueError, match="density") as info:
        gravity_load(Rod(10.0, 1.0, 1.0))
    assert "\n" not in str(info.value)
