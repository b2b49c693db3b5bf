"""Bad loads along a planar member: one clear line at the boundary, before anything is solved."""

from __future__ import annotations

import numpy as np
import pytest

import prbcas

S = 100.0


@pytest.fixture(scope="module")
def beam():
    return prbcas.Beam.tube(S, 50e3, 1.0, 0.5)


def _one_line(exc_info, *words):
    text = str(exc_info.value)
    assert "\n" not in text
    for w in words:
        assert w in text, text


@pytest.mark.parametrize("arc", [0.0, -1.0, 100.5, 1e300])
def test_point_load_outside_the_member(beam, arc):
    with pytest.raises(ValueError) as e:
        prbcas.solve_beam(beam, [0, 0, 0], point_loads=[(arc, 1.0, 0.0, 0.0)])
    _one_line(e, "(0, S] = (0, 100] mm", repr(arc))


@pytest.mark.parametrize("row", [(50.0, np.nan, 0, 0), (50.0, 1, np.inf, 0), (50.0, 0, 0, -np.inf), (np.nan, 1, 0, 0)])
def test_point_load_not_finite(beam, row):
    with pytest.raises(ValueError) as e:
        prbcas.solve_beam(beam, [0, 0, 0], point_loads=[row])
    _one_line(e, "finite")


@pytest.mark.parametrize("bad", [[(50.0, 1, 0)], [50.0, 1, 0, 0], "abc", [(50.0, 1, 0, 0, 0)], [(50.0, True, 0, 0)]])
def test_point_load_malformed(beam, bad):
    with pytest.raises(ValueError) as e:
        prbcas.solve_beam(beam, [0, 0, 0], point_loads=bad)
    _one_line(e)
    assert "(s, fx, fy, m)" in str(e.value) or "booleans" in str(e.value)


@pytest.mark.parametrize("bad, words", [((0.1,), ["2 components"]), ((0.1, 0.2, 0.3), ["2 components"]),
                                         ((np.nan, 0.0), ["finite"]), ((0.0, np.inf), ["finite"]),
                                         ((0.0, "1/(s-50)"), ["qy", "s = 50"]), ((0.0, "log(s-10)"), ["qy"]),
                                         ((lambda s: np.where(s > 90, np.nan, 0.0), 0.0), ["qx"]),
                                         ("q", ["2 components"])])
def test_distributed_malformed_or_not_finite(beam, bad, words):
    with pytest.raises(ValueError) as e:
        prbcas.solve_beam(beam, [0, 0, 0], distributed=bad)
    _one_line(e, *words)


@pytest.mark.parametrize("kw, words", [(dict(point_loads={50.0: np.zeros((2, 3))}), ["(3, 3)", "(2, 3)"]),
                                        (dict(point_loads={50.0: np.zeros((3, 2))}), ["(3, 3)"]),
                                        (dict(distributed=np.zeros((2, 2))), ["(3, 2)", "(2, 2)"]),
                                        (dict(distributed=np.zeros((3, 3))), ["(3, 2)"]),
                                        (dict(point_loads=[(50.0, 0, 1, 0)]), ["mapping"])])
def test_load_set_shapes(kw, words):
    with pytest.raises(ValueError) as e:
        prbcas.LoadSet(np.zeros((3, 3)), **kw)
    _one_line(e, *words)


def test_load_set_arc_beyond_the_member(beam):
    loads = prbcas.LoadSet(np.zeros((3, 3)), point_loads={150.0: np.zeros(3)})
    with pytest.raises(ValueError) as e:
        prbcas.solve_beams(beam, loads)
    _one_line(e, "(0, S] = (0, 100] mm", "150")


def test_keywords_and_a_load_set_with_loads_along(beam):
    loads = prbcas.LoadSet(np.zeros((2, 3)), distributed=(0.0, -0.001))
    with pytest.raises(ValueError) as e:
        prbcas.solve_beams(beam, loads, distributed=(0.0, -0.002))
    _one_line(e, "not both")


def test_gravity_needs_a_density(beam):
    with pytest.raises(ValueError) as e:
        prbcas.gravity_load(beam)
    _one_line(e, "density")
    heavy = prbcas.Beam.tube(S, 50e3, 1.0, 0.5, density=7800.0)
    for bad in [(0.0, 0.0), (1.0, 0.0, 0.0), (np.nan, 1.0)]:
        with pytest.raises(ValueError) as e:
            prbcas.gravity_load(heavy, direction=bad)
        _one_line(e, "direction")
    qx, qy = prbcas.gravity_load(heavy, direction=(0.0, -2.0))
    area = np.pi * (1.0**2 - 0.5**2) / 4 * 1e-6  # m²
    assert qx == 0.0 and qy == pytest.approx(-7800.0 * area * 9.80665 * 1e-3, rel=1e-14)
    assert prbcas.gravity_load(beam, linear_density=0.01, g=10.0) == pytest.approx((0.0, -1e-4), rel=1e-14)


def test_profiles_that_cannot_reach_worker_processes(beam):
    loads = prbcas.LoadSet(np.zeros((4, 3)), distributed=(0.0, lambda s: -1e-4 * s / S))
    with pytest.raises(ValueError) as e:
        prbcas.solve_beams(beam, loads, executor="processes", chunk_size=2)
    _one_line(e, "worker processes", "load profiles")
