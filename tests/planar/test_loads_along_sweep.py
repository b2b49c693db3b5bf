"""Sweeps of load sets with loads along the member: chunks carry parameter rows, on any executor."""

from __future__ import annotations

import numpy as np
import pytest

import prbcas
from prbcas.planar import compiled
from prbcas.planar.collocation_loads import discretise_loaded
from prbcas.planar.newton import NewtonEngine
from prbcas.planar.solvers import solvers_for
from prbcas.planar.sweep import _serpentine, continuation_order

S = 100.0


@pytest.fixture(scope="module")
def beam():
    return prbcas.Beam.tube(S, 50e3, 1.0, 0.5, curvature=0.004)


def _loads(n=20):
    rng = np.random.default_rng(0)
    W = rng.normal(size=(n, 3)) * [0.1, 0.1, 1.0]
    return prbcas.LoadSet(W, point_loads={30.0: np.array([0.2, 0.1, -2.0]), 64.0: rng.normal(size=(n, 3)) * 0.05},
                          distributed=np.column_stack([np.zeros(n), np.linspace(-0.004, 0.004, n)]))


def test_order_of_parameter_rows():
    """The serpentine on parameter rows is the tip-load order when there are only the 3 tip columns, and a
    permutation whose consecutive loads are near neighbours on a grid in the along-member parameters."""
    loads = prbcas.LoadSet.polar(f=(0, 2, 5), psi=(0, 6.0, 7), m=(-5, 5, 4))
    assert np.array_equal(_serpentine(loads.wrenches), continuation_order(loads.wrenches))
    q = np.repeat(np.linspace(-1, 1, 5), 28)
    P = np.column_stack([loads.wrenches[np.tile(np.arange(28), 5)], np.zeros(140), q])
    order = continuation_order(P)
    assert np.array_equal(np.sort(order), np.arange(140))
    assert np.all(np.abs(np.diff(P[order, -1])) <= 0.5 + 1e-12)  # q steps by one level at most


def test_chunks_and_processes_give_the_same_results(beam):
    loads = _loads()
    whole = prbcas.solve_beams(beam, loads)
    chunks = prbcas.solve_beams(beam, loads, chunk_size=5)
    procs = prbcas.solve_beams(beam, loads, chunk_size=5, executor="processes")
    assert whole.success.all()
    assert np.array_equal(chunks.Z, procs.Z)
    assert np.abs(whole.tips - chunks.tips).max() <= 1e-9 * S
    pts = [(30.0, 0.2, 0.1, -2.0), (64.0, *loads.along.values[7, 1])]
    one = prbcas.solve_beam(beam, loads.wrenches[7], point_loads=pts, distributed=loads.distributed[7])
    assert np.abs(one.tip - whole.tips[7]).max() <= 1e-9 * S
    assert np.array_equal(whole.parameters[7], one.parameters)


def test_keywords_on_solve_beams(beam):
    """point_loads as (s, fx, fy, m) rows and distributed as one pair apply to every load of the set."""
    loads = prbcas.LoadSet(np.zeros((3, 3)) + [0.0, 0.05, 0.0])
    res = prbcas.solve_beams(beam, loads, point_loads=[(50.0, 0.0, -0.1, 0.0)], distributed=(0.0, -0.001))
    ref = prbcas.solve_beams(beam, prbcas.LoadSet(loads.wrenches, point_loads={50.0: np.array([0.0, -0.1, 0.0])},
                                                  distributed=(0.0, -0.001)))
    assert np.array_equal(res.Z, ref.Z)
    assert res.point_loads.keys() == {50.0} and np.allclose(res.distributed, [[0.0, -0.001]] * 3)


@pytest.mark.skipif(compiled.compiler() is None, reason="no C compiler found for the compiled engine")
def test_compiled_engine_with_loads_along(tmp_path, monkeypatch):
    """The compiled engine serves loads along the member: the same solutions as the virtual machine, and
    its recipe tells layouts apart (another arc) but not the load values (they are parameters)."""
    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path))
    beam = prbcas.Beam.tube(S, 50e3, 1.0, 0.5, curvature=0.004)  # fresh: its own engines
    loads, mesh = _loads(8), prbcas.Mesh(8, 4)  # a small mesh: a quick compile
    vm = prbcas.solve_beams(beam, loads, mesh, compiled=False)
    comp = prbcas.solve_beams(beam, loads, mesh, compiled=True)
    col = comp.collocation
    assert solvers_for(col).engine.compiled_path is not None
    assert np.abs(vm.Z - comp.Z).max() <= 1e-13 and (vm.iterations == comp.iterations).all()
    recipe = NewtonEngine(col)._recipe()
    moved = prbcas.LoadSet(loads.wrenches, point_loads={31.0: np.zeros(3), 64.0: np.zeros(3)}, distributed=(0, 1.0))
    other = discretise_loaded(beam, mesh, moved.along.layout(S))
    assert NewtonEngine(other)._recipe() != recipe
    again = prbcas.LoadSet(2 * loads.wrenches, point_loads={30.0: np.ones(3), 64.0: np.zeros(3)}, distributed=(0, 5.0))
    assert NewtonEngine(discretise_loaded(beam, mesh, again.along.layout(S)))._recipe() == recipe


def test_a_solution_belongs_to_its_loads_along(beam):
    from prbcas.planar.solve import solution_for

    loads = prbcas.LoadSet(np.zeros((2, 3)), distributed=(0.0, -0.001))
    res = prbcas.solve_beams(beam, loads)
    assert solution_for(beam, loads, res) is res
    for other in (prbcas.LoadSet(np.zeros((2, 3))), prbcas.LoadSet(np.zeros((2, 3)), distributed=(0.0, -0.002)),
                  prbcas.LoadSet(np.zeros((2, 3)), point_loads={50.0: np.zeros(3)}, distributed=(0.0, -0.001))):
        with pytest.raises(ValueError, match="other loads along the member"):
            solution_for(beam, other, res)
