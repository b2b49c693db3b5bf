"""The batch Newton engine (prbcas.planar.newton) and the executors (prbcas.core.executors).

References: per-load ``solve_beam`` (the same equations one load at a time), CasADi's own
``rootfinder('newton')`` on the collocation's gradient (the engine's Newton is written
independently of it), IPOPT minimising the energy, and the serial run for the executors.
"""

import concurrent.futures as cf

import casadi as ca
import numpy as np
import pytest

import prbcas
from prbcas.core import executors as parallel
from prbcas.planar import compiled, newton, solvers, sweep
from prbcas.planar.collocation import discretise


def _loads(n_f=4, n_psi=5, n_m=3):
    return prbcas.LoadSet.polar(f=(0, 0.0075, n_f), psi=(0, 2 * np.pi, n_psi), m=(0, 0.2, n_m))


@pytest.fixture(scope="module")
def ctr():
    return prbcas.Beam.ctr_inner_tube()


def test_engine_matches_per_load_solve_beam(ctr):
    loads = _loads()
    sol = prbcas.solve_beams(ctr, loads, compiled=False)
    assert sol.success.all()
    order = sweep.continuation_order(loads.wrenches)
    assert len(order) <= prbcas.NewtonOptions().block  # one sweep: every load predicted from the two before it
    scale = np.array([ctr.length, ctr.length, 1.0])
    zs, ws = [], []
    for k, q in enumerate(order):
        cold = prbcas.solve_beam(ctr, loads[q])  # from the unloaded shape
        assert np.abs(cold.tip - sol.tips[q]).max() <= 1e-12 * ctr.length
        assert np.abs(cold.z - sol.Z[q]).max() <= 1e-12
        # the sweep's guess, rebuilt here: secant prediction along the previous two loads
        if k == 0:
            guess = None
        else:
            gamma = 0.0
            if k >= 2:
                d1, d0 = (loads[q] - ws[-1]) * scale, (ws[-1] - ws[-2]) * scale
                gamma = float(np.clip(d1 @ d0 / (d0 @ d0), 0, 2)) if d0 @ d0 > 0 else 0.0
            guess = zs[-1] + gamma * (zs[-1] - (zs[-2] if k >= 2 else zs[-1]))
        warm = prbcas.solve_beam(ctr, loads[q], guess=guess)
        assert np.abs(warm.z - sol.Z[q]).max() <= 1e-13
        assert warm.iterations == sol.iterations[q]
        zs.append(warm.z)
        ws.append(loads[q])


def test_engine_agrees_with_casadi_rootfinder_and_ipopt(ctr):
    loads = _loads(3, 4, 2)
    sol = prbcas.solve_beams(ctr, loads, compiled=False)
    col = discretise(ctr)
    sv = solvers.solvers_for(col)
    rf = ca.rootfinder("ref_newton", "newton", {"x": col.z_sym, "p": col.w_sym, "g": col.gradient_expr},
                       {"abstol": 1e-13 * sv.engine.g_scale, "abstolStep": 1e-16, "max_iter": 60,
                        "error_on_fail": False})
    for q in range(len(loads)):
        z_ref = np.asarray(rf(col.z_unloaded, loads[q])).ravel()
        assert np.abs(col.tips(z_ref)[0] - sol.tips[q]).max() <= 1e-11 * ctr.length
        attempt = sv.run_ipopt(col.z_unloaded, loads[q])
        assert attempt.ok
        assert np.abs(col.tips(attempt.z)[0] - sol.tips[q]).max() <= 1e-9 * ctr.length


def test_sweep_reports_iterations_and_residuals(ctr):
    col = discretise(ctr)
    eng = solvers.solvers_for(col).engine
    assert eng.structured
    W = _loads(3, 3, 2).wrenches[:7]
    Z, it, res, compression, gap = eng.sweep(col.z_unloaded, W)
    assert Z.shape == (7, col.n_unknowns) and it.shape == (7,) and res.shape == (7,)
    # the checks' inputs, computed in the graph, against the collocation's NumPy formulas: on a
    # coarse mesh (gaps of 2e-9 to 1.5e-8·S, far above the round-off of the two quadrature sums) and
    # under pushing loads (compression > 0)
    coarse = discretise(ctr, prbcas.Mesh(2, 3))
    Wc = np.array([[-0.005, 0.002, 0.05], [-0.007, -0.001, 0.1], [0.003, 0.004, -0.05]])
    Zc, _, _, comp_c, gap_c = solvers.solvers_for(coarse).engine.sweep(coarse.z_unloaded, Wc)
    S = ctr.length
    assert (comp_c[:2] > 0).all() and (gap_c > 1e-9 * S).all()
    assert np.allclose(comp_c, coarse.compression(Zc, Wc), rtol=1e-12, atol=0)
    assert np.allclose(gap_c, coarse.resolution_gap(Zc), rtol=0, atol=1e-13 * S)
    assert np.allclose(gap, col.resolution_gap(Z), rtol=0, atol=1e-13 * S)
    assert (res <= prbcas.ContinuumOptions().residual_tol).all() and (it >= 1).all()
    assert (it <= prbcas.NewtonOptions().max_iter).all()
    g = np.asarray(col.gradient.map(7)(Z.T, W.T))
    assert (np.abs(g).max(axis=0) <= prbcas.NewtonOptions().abstol * col.residual_scale(*W.T)).all()  # its stop test


def test_failures_are_reported_per_load(ctr, monkeypatch):
    loads = _loads(3, 3, 2)
    order = sweep.continuation_order(loads.wrenches)
    bad = int(next(q for q in order[5:] if np.any(loads.wrenches[q])))  # a loaded one, mid-sweep
    bad_w = loads.wrenches[bad].copy()
    real = solvers.Solvers.accepted

    def refuse(self, Z, W, residual):  # this one load never converges, whatever the solver
        W = np.atleast_2d(W)
        return real(self, Z, W, residual) & ~(np.all(np.isclose(W, bad_w), axis=1) & np.any(W != 0, axis=1))

    monkeypatch.setattr(solvers.Solvers, "accepted", refuse)
    sol = prbcas.solve_beams(ctr, loads, compiled=False)
    same = np.all(np.isclose(loads.wrenches, bad_w), axis=1)
    assert sol.success.tolist() == (~same).tolist()
    assert sol.n_failed == int(same.sum())
    assert all(sol.status[q] is prbcas.Status.CONTINUATION_STALLED for q in np.flatnonzero(same))
    assert np.isnan(sol.Z[same]).all() and np.isfinite(sol.Z[~same]).all()
    monkeypatch.undo()
    # the loads after the failure were solved from the unloaded shape, to the same solution
    ref = prbcas.solve_beams(ctr, loads, compiled=False)
    assert np.abs(sol.tips[~same] - ref.tips[~same]).max() <= 1e-12 * ctr.length


def test_chunks_do_not_change_the_solution(ctr):
    loads = _loads()
    one = prbcas.solve_beams(ctr, loads, chunk_size=10**6)
    small = prbcas.solve_beams(ctr, loads, chunk_size=7)
    assert np.abs(one.tips - small.tips).max() <= 1e-12 * ctr.length


@pytest.mark.skipif(compiled.compiler() is None, reason="no C compiler found for the compiled engine")
def test_compiled_engine_equals_virtual_machine(tmp_path, monkeypatch):
    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path))
    beam = prbcas.Beam.ctr_inner_tube()  # fresh: its own engine
    loads = _loads(3, 4, 2)
    vm = prbcas.solve_beams(beam, loads, compiled=False)
    comp = prbcas.solve_beams(beam, loads, compiled=True)
    eng = solvers.solvers_for(discretise(beam)).engine
    assert eng.compiled_path is not None and eng.compiled_path.parent == tmp_path
    assert np.abs(vm.Z - comp.Z).max() <= 1e-13
    assert (vm.iterations == comp.iterations).all()
    # a second engine finds the library in the cache without compiling
    other = newton.NewtonEngine(discretise(prbcas.Beam.ctr_inner_tube()))
    assert other.use_compiled(build=False)


def test_engine_recipes_tell_engines_apart(ctr):
    """The cache key that skips code generation must differ wherever the generated code would."""
    col = discretise(ctr)
    same = newton.NewtonEngine(col)._recipe()
    assert newton.NewtonEngine(col)._recipe() == same
    others = {newton.NewtonEngine(col, prbcas.NewtonOptions(abstol=1e-11))._recipe(),
              newton.NewtonEngine(discretise(ctr, prbcas.Mesh(16, 6)))._recipe(),
              newton.NewtonEngine(discretise(prbcas.Beam(length=ctr.length, EI=2 * float(ctr.EI(0.0)),
                                                         curvature=float(ctr.curvature(0.0)))))._recipe()}
    assert same not in others and len(others) == 3


def test_no_compiler_falls_back_to_the_virtual_machine(tmp_path, monkeypatch):
    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path))  # empty cache
    monkeypatch.setattr(compiled, "compiler", lambda: None)
    beam = prbcas.Beam.ctr_inner_tube()
    loads = _loads(2, 3, 2)
    sol = prbcas.solve_beams(beam, loads, compiled=True)
    assert sol.success.all()
    assert solvers.solvers_for(discretise(beam)).engine.compiled_path is None
    assert not list(tmp_path.iterdir())


def _assert_identical(a, b):
    assert np.array_equal(a.Z, b.Z, equal_nan=True)
    assert a.success.tolist() == b.success.tolist()
    assert a.status == b.status and a.solver == b.solver
    assert a.iterations.tolist() == b.iterations.tolist()


def test_process_executor_identical_to_serial(ctr):
    loads = _loads(3, 5, 2)
    serial = prbcas.solve_beams(ctr, loads, chunk_size=8, compiled=False)
    with parallel.ProcessExecutor(max_workers=2) as ex:
        par = prbcas.solve_beams(ctr, loads, chunk_size=8, compiled=False, executor=ex)
        ipopt_serial = prbcas.solve_beams(ctr, loads.subset(slice(0, 6)), chunk_size=3, solver="ipopt")
        ipopt_par = prbcas.solve_beams(ctr, loads.subset(slice(0, 6)), chunk_size=3, solver="ipopt", executor=ex)
    _assert_identical(serial, par)
    _assert_identical(ipopt_serial, ipopt_par)


@pytest.mark.skipif(not parallel.dask_available(), reason="dask.distributed not installed (pip install 'prbcas[dask]')")
def test_dask_executor_identical_to_serial(ctr):
    loads = _loads(3, 5, 2)
    serial = prbcas.solve_beams(ctr, loads, chunk_size=8, compiled=False)
    with parallel.DaskExecutor(n_workers=2) as ex:
        par = prbcas.solve_beams(ctr, loads, chunk_size=8, compiled=False, executor=ex)
    _assert_identical(serial, par)


def test_bad_executor_arguments_raise(ctr):
    loads = _loads(2, 2, 2)
    with cf.ThreadPoolExecutor(2) as pool, pytest.raises(ValueError, match="thread"):
        prbcas.solve_beams(ctr, loads, executor=pool)
    with pytest.raises(ValueError, match="executor must be"):
        prbcas.solve_beams(ctr, loads, executor="gpu")
    with pytest.raises(ValueError, match="chunk_size"):
        prbcas.solve_beams(ctr, loads, chunk_size=0)
    with pytest.raises(ValueError, match="compiled"):
        prbcas.solve_beams(ctr, loads, compiled="yes")
    lam = prbcas.Beam(10.0, lambda s: 1.0 + 0 * s)
    with pytest.raises(ValueError, match="worker processes"):
        prbcas.solve_beams(lam, loads, executor=_NeverRun())


class _NeverRun(parallel.Executor):
    def map(self, fn, tasks):  # pragma: no cover - the beam check comes first
        raise AssertionError("tasks must not be sent")
