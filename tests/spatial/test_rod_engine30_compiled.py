"""Issue 30: the rod's block Newton compiled to C (prbcas.spatial.newton_c) gives the answers of the NumPy
engine before it (prbcas.spatial.newton, ``RodNewtonOptions(compiled=False)``).

References: the NumPy engine on the same sweeps (statuses, solvers, success equal; the solutions within
1e-10·S, the issue's bound: both stop at ‖G‖∞ <= 1e-13, so they differ by round-off); a dense LAPACK
solve of CasADi's AD Jacobian for one Newton step; :meth:`RodCollocation.resolution_gap` (NumPy) for the
compiled gap. The sweeps cover in-plane and spatial loads, loads past buckling (stabilised or unstable),
loads the mesh cannot resolve, and a Newton budget too small for the loads (the whole fallback ladder).
The meshes are small so that the library compiles in seconds.
"""

from collections import Counter

import casadi as ca
import numpy as np
import pytest

import prbcas
from prbcas.spatial import Rod, RodNewtonOptions, RodOptions, newton_c, solve_rods
from prbcas.spatial.collocation import discretise_rod
from prbcas.spatial.newton import BlockNewton
from prbcas.spatial.solvers import solvers_for, unloaded_outcome

pytestmark = pytest.mark.skipif(newton_c.compiler() is None, reason="no C compiler")

ROD = Rod(40.0, (30.0, 60.0), 20.0, curvature=(0.01, 0.02, 0.005))  # every Jacobian block populated
MESH = prbcas.Mesh(6, 3)


def _options(compiled, **newton):
    return RodOptions(newton=RodNewtonOptions(compiled=compiled, **newton))


def _both(monkeypatch, tmp_path, rod, loads, mesh, **newton):
    """(NumPy engine, compiled engine) sweeps of the same loads; checks that they agree."""
    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path))
    old = solve_rods(rod, loads, mesh=mesh, options=_options(False, **newton))
    new = solve_rods(rod, loads, mesh=mesh, options=_options(True, **newton))
    assert isinstance(solvers_for(discretise_rod(rod, mesh), _options(True, **newton)).block,
                      newton_c.CompiledBlockNewton)
    assert [s.value for s in new.status] == [s.value for s in old.status]
    assert list(new.solver) == list(old.solver)
    ok = old.success
    assert np.array_equal(new.success, ok)
    assert np.isnan(new.Z[~ok]).all() == np.isnan(old.Z[~ok]).all()
    positions = lambda sol: sol.Z[ok].reshape(ok.sum(), -1, 7)[..., 4:7]  # noqa: E731
    assert np.abs(positions(new) - positions(old)).max() <= 1e-10 * rod.length
    return old


def test_spatial_sweep_matches_the_numpy_engine(monkeypatch, tmp_path):
    rng = np.random.default_rng(30)
    W = np.zeros((40, 6))
    W[:20, 0:2] = rng.uniform(-0.03, 0.03, (20, 2))  # in-plane forces and moments
    W[:20, 5] = rng.uniform(-0.5, 0.5, 20)
    W[20:] = rng.uniform(-1, 1, (20, 6)) * [0.03, 0.03, 0.03, 0.5, 0.5, 0.5]
    old = _both(monkeypatch, tmp_path, ROD, W, MESH)
    assert old.success.all()


def test_buckling_and_a_coarse_mesh_take_the_same_fallbacks(monkeypatch, tmp_path):
    """A straight rod (Euler load π²EI/4L² = 0.046 N) under axial compression past buckling (stabilised; with
    a small side force, so that the stable branch is one, not a mirror pair that round-off picks from),
    large moments on a coarse mesh (MESH_TOO_COARSE), and a budget of 3 Newton steps (IPOPT, continuation)."""
    rod = Rod(40.0, 30.0, 20.0)
    W = np.zeros((10, 6))
    W[:4, 0], W[:4, 1], W[:4, 2] = [-0.02, -0.08, -0.15, -0.3], -1e-3, 4e-4  # off the symmetric branch choice
    W[4:8, 4] = [2.0, 6.0, 12.0, 20.0]
    W[8:, 1], W[8:, 5] = [0.05, 0.2], [1.0, 3.0]
    old = _both(monkeypatch, tmp_path, rod, W, prbcas.Mesh(4, 3))
    counts = Counter(s.value for s in old.status)
    assert counts["mesh_too_coarse"] and counts["success_stabilised"] and counts["success"]
    small = _both(monkeypatch, tmp_path, rod, W, prbcas.Mesh(4, 3), max_iter=3)
    assert {"ipopt", "continuation"} <= set(small.solver)  # the budget sends loads down the ladder


def test_one_step_is_the_dense_newton_step(monkeypatch, tmp_path):
    """max_iter = 1 from a point off the solution: the compiled step equals a dense LAPACK solve of
    CasADi's AD Jacobian (1e-10 relative, a well-conditioned 168 × 168 system)."""
    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path))
    col = discretise_rod(ROD, MESH)
    z0 = unloaded_outcome(solvers_for(col)).z
    engine = newton_c.compiled_block_newton(BlockNewton(col, 1e-13, 1e-15, 1), build=True)
    jac = ca.Function("J", [col.z_sym, col.w_sym], [ca.jacobian(col.G_sym, col.z_sym)])
    rng = np.random.default_rng(3)
    for w in ([0.3, -0.2, 0.4, 1.0, -2.0, 3.0], [0.0, 0.0, 0.0, 0.0, 5.0, 0.0]):
        z = z0 + rng.normal(0, 1e-2, z0.size)
        g = col.residual(z, w).full().ravel()
        dense = np.linalg.solve(ca.densify(jac(z, w)).full(), -g)
        z1, steps, factorisations = engine.solve(z, np.asarray(w, float))
        assert (steps, factorisations) == (1, 1)
        assert np.abs((z1 - z) - dense).max() <= 1e-10 * np.abs(dense).max()
        assert engine.last_residual == np.abs(col.residual(z1, w).full()).max()
        assert abs(engine.resolution_gap(z1) - col.resolution_gap(z1[None])[0]) <= 1e-12 * ROD.length


def test_the_library_is_found_by_its_recipe_and_the_numpy_engine_is_the_fallback(monkeypatch, tmp_path):
    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path))
    col = discretise_rod(ROD, prbcas.Mesh(3, 3))
    engine = BlockNewton(col, 1e-13, 1e-15, 25)
    assert newton_c.compiled_block_newton(engine, build=False) is None  # nothing cached, nothing built
    monkeypatch.setattr(newton_c, "compiler", lambda: None)
    assert newton_c.compiled_block_newton(engine, build=True) is None  # no compiler: the caller keeps NumPy
    monkeypatch.undo()
    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path))
    assert newton_c.compiled_block_newton(engine, build=True) is not None

    def no_code(*args, **kw):
        raise AssertionError("code generated although the recipe is cached")

    monkeypatch.setattr(newton_c, "compile_functions", no_code)
    assert newton_c.compiled_block_newton(engine, build=False) is not None
    monkeypatch.setenv("PRBCAS_COMPILE", "0")
    assert isinstance(solvers_for(col, RodOptions()).block, BlockNewton)
    assert not isinstance(solvers_for(col, RodOptions()).block, newton_c.CompiledBlockNewton)


@pytest.mark.parametrize("bad", ["yes", 1, 0.0])
def test_compiled_must_be_a_bool_or_none(bad):
    with pytest.raises(ValueError, match="compiled"):
        RodNewtonOptions(compiled=bad)


def test_a_sweep_of_compile_from_loads_loads_compiles_the_engine_and_keeps_the_answers(monkeypatch, tmp_path):
    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("PRBCAS_COMPILE", raising=False)
    W = np.zeros((6, 6))
    W[:, 1] = np.linspace(0.005, 0.03, 6)
    W[:, 3] = 0.1
    old = solve_rods(ROD, W, mesh=MESH, options=_options(False))
    small = _options(None, compile_from_loads=7)  # fewer loads than that: no compile, the NumPy engine
    solve_rods(ROD, W, mesh=MESH, options=small)
    assert type(solvers_for(discretise_rod(ROD, MESH), small).block) is BlockNewton
    big = _options(None, compile_from_loads=6)
    new = solve_rods(ROD, W, mesh=MESH, options=big)
    assert isinstance(solvers_for(discretise_rod(ROD, MESH), big).block, newton_c.CompiledBlockNewton)
    assert new.success.all() and old.success.all()
    assert np.abs(new.tip_positions - old.tip_positions).max() <= 1e-10 * ROD.length
    with pytest.raises(ValueError, match="compile_from_loads"):
        RodNewtonOptions(compile_from_loads=-1)
