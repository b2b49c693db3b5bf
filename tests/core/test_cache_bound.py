"""DerivedCache's bound: a group of keys keeps its newest ``keep`` objects (loads along a member at ever new arcs)."""

import numpy as np

import prbcas
from prbcas.core.caching import DerivedCache
from prbcas.planar import collocation_loads


class Holder(DerivedCache):
    pass


def test_a_bounded_group_lets_its_oldest_go_and_leaves_other_keys():
    h, built = Holder(), []

    def build(k):
        built.append(k)
        return k

    h.cached(("plain",), lambda: build("plain"))
    for i in range(5):
        assert h.cached(("layout", i), lambda i=i: build(i), keep=3) == i
    assert [k for k in h._derived] == [("plain",), ("layout", 2), ("layout", 3), ("layout", 4)]
    h.cached(("layout", 4), lambda: build("again"), keep=3)  # a kept key is not rebuilt
    h.cached(("layout", 0), lambda: build(0), keep=3)  # a let-go key is rebuilt, and the oldest goes
    assert built == ["plain", 0, 1, 2, 3, 4, 0]
    assert ("layout", 2) not in h._derived and ("plain",) in h._derived


def test_a_sweep_over_new_load_arcs_keeps_a_bounded_number_of_discretisations(monkeypatch):
    monkeypatch.setattr(collocation_loads, "LAYOUTS_KEPT", 2)
    beam, mesh = prbcas.Beam.ctr_inner_tube(), prbcas.Mesh(4, 4)
    w = [0.0, 0.002, 0.0]
    tips = {s: prbcas.solve_beam(beam, w, mesh, point_loads=[(s, 0.0, 0.001, 0.0)]).tip for s in (5.0, 10.0, 15.0)}
    loaded = [k for k in beam._derived if k[0] == "loaded collocation"]
    assert len(loaded) == 2
    again = prbcas.solve_beam(beam, w, mesh, point_loads=[(5.0, 0.0, 0.001, 0.0)]).tip  # rebuilt after it went
    np.testing.assert_array_equal(again, tips[5.0])
