"""Load sets carry loads along the member: construction, subset, unique, the spatial embedding, refusals."""

import numpy as np
import pytest

import prbcas
from prbcas.spatial import SpatialLoadSet


def test_loadset_point_and_distributed_round_trip():
    W = np.array([[1.0, 0, 0], [1.0, 0, 0], [0, 2.0, 0]])
    P = np.array([[0, -1.0, 0], [0, -1.0, 0], [0, -3.0, 1]])
    loads = prbcas.LoadSet(W, point_loads={40.0: P}, distributed=(0.0, -0.01))
    assert loads.point_loads[40.0].tolist() == P.tolist()
    assert loads.distributed.tolist() == [[0.0, -0.01]] * 3
    # the first two loads are the same in every part, the third differs: two distinct loads
    uniq = loads.unique()
    assert len(uniq) == 2 and uniq.point_loads[40.0].tolist() == [P[0].tolist(), P[2].tolist()]
    sub = loads.subset([2])
    assert sub.wrenches.tolist() == [W[2].tolist()] and sub.point_loads[40.0].tolist() == [P[2].tolist()]
    layout = loads.along.layout(100.0)
    p = loads.along.parameters(loads.wrenches)
    assert p.shape == (3, layout.n_params) and layout.total_force(p[2]) == pytest.approx([0.0, 2 - 3 - 1.0])


def test_same_tip_different_point_loads_are_distinct():
    loads = prbcas.LoadSet(np.zeros((2, 3)), point_loads={10.0: np.array([[0, 1.0, 0], [0, 2.0, 0]])})
    assert len(loads.unique()) == 2


def test_spatial_embedding_of_loads_along_the_member():
    loads = prbcas.LoadSet(np.ones((2, 3)), point_loads={30.0: np.ones((2, 3))}, distributed=(0.0, "0.001*s"))
    sp = SpatialLoadSet.from_planar(loads)
    assert sp.point_loads[30.0][0].tolist() == [1, 1, 0, 0, 0, 1]
    lay = sp.along.layout(50.0)
    assert lay.total_force(sp.along.parameters(sp.wrenches)[0]) == pytest.approx([1 + 1, 1 + 1 + 1.25, 0])


@pytest.mark.parametrize("kwargs, match", [
    ({"point_loads": {0.0: np.zeros((2, 3))}}, r"\(0, S\]"),
    ({"point_loads": {10.0: np.zeros((3, 3))}}, r"\(2, 3\) array"),
    ({"point_loads": [(10.0, 1, 2, 3)]}, "mapping"),
    ({"point_loads": {10.0: [[np.nan, 0, 0]] * 2}}, "finite"),
    ({"distributed": np.zeros((3, 2))}, r"\(2, 2\) array"),
    ({"distributed": (1.0, 2.0, 3.0)}, "2 components"),
    ({"distributed": ("bad((", 0.0)}, "qx")])
def test_malformed_loads_along_the_member_are_one_line(kwargs, match):
    with pytest.raises(ValueError, match=match):
        loads = prbcas.LoadSet(np.zeros((2, 3)), **kwargs)
        loads.along.layout(100.0)


def test_arc_beyond_the_member_is_refused_when_the_layout_is_built():
    loads = prbcas.LoadSet(np.zeros((1, 3)), point_loads={120.0: np.zeros((1, 3))})
    with pytest.raises(ValueError, match=r"\(0, 100\] mm, got 120"):
        loads.along.layout(100.0)
