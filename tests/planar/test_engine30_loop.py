"""Issue 30: the compiled Newton engine as a C loop over the loads (prbcas.planar.newton_cloop) gives
the answers of the engine before it, the MX graph run in CasADi's virtual machine.

Reference: the same sweep through the engine before the loop, the MX graph whose iteration the loop
reimplements, compiled (``PRBCAS_ENGINE=graph``, the same scalar components) and in the virtual
machine (``compiled=False``). Every status and solver must be equal to both, the tips within 1e-10·S
(the issue's bound); the iteration counts equal the compiled graph's (the same operations). The
virtual machine's sparse MX products round differently, so a load at the tolerance boundary may
take one Newton step more or less there, and an IPOPT fallback a few iterations. The sweeps cover
the CTR tube's loads of Section V-B, a catheter sweep with saddles, IPOPT fallbacks and loads the
mesh cannot resolve, a sweep whose Newton budget is too small (the whole fallback ladder), and
loads along the member.
"""

from collections import Counter

import numpy as np
import pytest

import prbcas
from prbcas.core.options import ContinuumOptions, NewtonOptions
from prbcas.planar import newton_cloop
from prbcas.planar.collocation import Mesh, discretise
from prbcas.planar.compiled import compiler
from prbcas.planar.solvers import solvers_for

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler")


def _both(monkeypatch, tmp_path, beam, loads, mesh=None, **kw):
    """(virtual machine, compiled graph, loop) solutions of one sweep; checks them; returns the first."""
    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path))
    vm = prbcas.solve_beams(beam, loads, mesh, compiled=False, **kw)
    monkeypatch.setenv("PRBCAS_ENGINE", "graph")
    graph = prbcas.solve_beams(beam, loads, mesh, compiled=True, **kw)
    monkeypatch.delenv("PRBCAS_ENGINE")
    loop = prbcas.solve_beams(beam, loads, mesh, compiled=True, **kw)
    col = discretise(beam, mesh) if not kw.get("distributed") else None
    if col is not None:
        assert solvers_for(col, kw.get("options")).engine._loop is not None
    _assert_same(graph, loop, beam.length, iterations=True)
    _assert_same(vm, loop, beam.length, iterations=False)
    return vm


def _assert_same(old, new, S, iterations):
    assert [s.value for s in new.status] == [s.value for s in old.status]
    assert list(new.solver) == list(old.solver)
    assert np.array_equal(new.success, old.success)
    if iterations:
        assert np.array_equal(new.iterations, old.iterations)
    ok = old.success
    assert np.abs(new.tips[ok] - old.tips[ok]).max() <= 1e-10 * S


def test_ctr_sweep_matches_the_graph_engine(monkeypatch, tmp_path):
    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(f=(0.0, 0.0075, 11), psi=(0.0, 2 * np.pi, 31), m=(0.0, 0.2, 20))
    loads = loads.subset(np.arange(0, len(loads), 10))  # the 682 loads of the throughput benchmark
    old = _both(monkeypatch, tmp_path, beam, loads)
    assert solvers_for(discretise(beam)).engine.compiled_path.name.startswith(newton_cloop.LIBRARY)
    assert old.success.all()


def test_catheter_sweep_with_saddles_fallbacks_and_coarse_mesh_matches(monkeypatch, tmp_path):
    beam = prbcas.Beam.catheter()
    loads = prbcas.LoadSet.grid(fx=(-0.2, 0.05, 6), fy=(-0.05, 0.3, 6), m=(-12, 12, 7))
    old = _both(monkeypatch, tmp_path, beam, loads, Mesh(6, 4))
    counts = Counter(s.value for s in old.status)
    assert counts["success"] and counts["mesh_too_coarse"] and counts["success_stabilised"]
    assert "ipopt" in set(old.solver)


def test_a_small_newton_budget_goes_down_the_same_fallback_ladder(monkeypatch, tmp_path):
    beam = prbcas.Beam.catheter()
    loads = prbcas.LoadSet.grid(fx=(-0.05, 0.05, 4), fy=(0.0, 0.2, 4), m=(-6, 6, 4))
    options = ContinuumOptions(newton=NewtonOptions(max_iter=9, block=8))
    old = _both(monkeypatch, tmp_path, beam, loads, Mesh(6, 4), options=options)
    assert (old.iterations >= 9).any()  # some loads exhaust the budget and are rescued


def test_loads_along_the_member_match(monkeypatch, tmp_path):
    beam = prbcas.Beam.catheter()
    loads = prbcas.LoadSet.grid(fx=(-0.01, 0.01, 3), fy=(0.0, 0.02, 3), m=(-0.5, 0.5, 3))
    old = _both(monkeypatch, tmp_path, beam, loads, Mesh(6, 4), distributed=(0.0, -2e-4))
    assert old.success.all()


def test_graph_engine_stays_selectable(monkeypatch, tmp_path):
    """PRBCAS_ENGINE=graph: the compiled engine is not the loop (no library built when not asked to)."""
    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("PRBCAS_ENGINE", "graph")
    eng = solvers_for(discretise(prbcas.Beam.catheter(), Mesh(3, 3))).engine
    assert newton_cloop.applicable(eng)
    assert eng.use_compiled(build=False) is False and eng._loop is None
    monkeypatch.delenv("PRBCAS_ENGINE")
    assert eng.use_compiled(build=False) is False  # nothing cached in the empty folder either
