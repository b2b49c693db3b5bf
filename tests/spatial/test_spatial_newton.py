"""The spatial rod's block Newton, its options and its outcomes (Status) against independent references."""

import casadi as ca
import numpy as np
import pytest

import prbcas
from prbcas import Status
from prbcas.spatial import Rod, RodNewtonOptions, RodOptions, SpatialLoadSet, SpatialPRBModel, solve_rod, solve_rods
from prbcas.spatial.collocation import discretise_rod
from prbcas.spatial.newton import BlockNewton
from prbcas.spatial.solvers import solvers_for, unloaded_outcome

# anisotropic, precurved in both bending planes, pretwisted: every block of the Jacobian is populated
ROD = Rod(40.0, (30.0, 60.0), 20.0, curvature=(0.01, 0.02, 0.005))
MESH = prbcas.Mesh(6, 3)


def test_block_newton_step_is_the_dense_newton_step():
    """The block elimination must give the step of a dense LAPACK solve of CasADi's AD Jacobian
    (to round-off of a well-conditioned 168 × 168 system, 1e-10 relative)."""
    col = discretise_rod(ROD, MESH)
    z0 = unloaded_outcome(solvers_for(col)).z
    engine = BlockNewton(col, 1e-13, 1e-15, 25)
    jac = ca.Function("J", [col.z_sym, col.w_sym], [ca.jacobian(col.G_sym, col.z_sym)])
    rng = np.random.default_rng(3)
    for w in ([0.3, -0.2, 0.4, 1.0, -2.0, 3.0], [0.0, 0.0, 0.0, 0.0, 5.0, 0.0]):
        z = z0 + rng.normal(0, 1e-2, z0.size)  # off the solution, so G and J are generic
        g = col.residual(z, w).full().ravel()
        dense = np.linalg.solve(ca.densify(jac(z, w)).full(), -g)
        step = engine.step(z, np.asarray(w, float), g)
        assert np.abs(step - dense).max() <= 1e-10 * np.abs(dense).max()


def test_block_and_casadi_newton_sweeps_agree():
    """The same equations solved by two linear algebras: every tip to 1e-10·S, both stopping at
    ‖G‖∞ <= 1e-13."""
    loads = SpatialLoadSet.spherical(f=(0, 0.03, 3), directions=6, m=(0, 0.5, 2))
    a = solve_rods(ROD, loads, mesh=MESH)
    b = solve_rods(ROD, loads, mesh=MESH, options=RodOptions(newton=RodNewtonOptions(engine="casadi", predict=False)))
    assert a.success.all() and b.success.all()
    assert all(s is Status.SUCCESS for s in a.status)
    assert np.abs(a.tip_positions - b.tip_positions).max() <= 1e-10 * ROD.length


def test_options_take_effect_after_the_first_solve():
    """Options are part of the cache key: a Newton budget of one iteration cannot reach a large load
    from the unloaded shape, so IPOPT (the fallback) solves it; with the default, Newton does."""
    w = [0.0, 0.04, -0.04, 0.0, 0.0, 1.0]
    first = solve_rod(ROD, w, mesh=MESH, solver="newton")
    tight = solve_rod(ROD, w, mesh=MESH, solver="newton", options=RodOptions(newton=RodNewtonOptions(max_iter=1)))
    assert first.solver == "newton" and first.status is Status.SUCCESS
    assert tight.success and tight.solver == "ipopt"
    assert np.abs(first.tip_position - tight.tip_position).max() <= 1e-10 * ROD.length


@pytest.mark.parametrize("make", [lambda: RodOptions(residual_tol=-1.0), lambda: RodOptions(chunk_size=0),
                                  lambda: RodNewtonOptions(max_iter=0), lambda: RodNewtonOptions(engine="lu"),
                                  lambda: RodNewtonOptions(predict=1),
                                  lambda: prbcas.IpoptOptions(constr_viol_tol=-1.0)])
def test_bad_rod_options_are_refused(make):
    with pytest.raises(ValueError):
        make()


@pytest.mark.parametrize("flat,nested", [({"newton_max_iter": 7}, ("newton", "max_iter", 7)),
                                         ({"newton_engine": "casadi"}, ("newton", "engine", "casadi")),
                                         ({"predict": False}, ("newton", "predict", False)),
                                         ({"ipopt_constr_viol_tol": 1e-9}, ("ipopt", "constr_viol_tol", 1e-9))])
def test_flat_rod_options_of_the_previous_release_still_work_with_a_warning(flat, nested):
    with pytest.warns(DeprecationWarning, match="deprecated"):
        options = RodOptions(**flat)
    group, field, value = nested
    assert getattr(getattr(options, group), field) == value
    name = next(iter(flat))
    with pytest.warns(DeprecationWarning, match=name):
        assert getattr(options, name) == value
    assert options == RodOptions(**{group: type(getattr(options, group))(**{
        **{f: getattr(getattr(RodOptions(), group), f) for f in getattr(RodOptions(), group).__dataclass_fields__},
        field: value})})


def test_old_flat_rod_options_with_a_bad_value_are_refused_too():
    with pytest.warns(DeprecationWarning), pytest.raises(ValueError, match="max_iter"):
        RodOptions(newton_max_iter=0)
    with pytest.raises(TypeError, match="unexpected keyword"):
        RodOptions(newton_tolerance=1e-9)


def test_solve_rod_refuses_options_of_another_kind():
    with pytest.raises(ValueError, match="RodOptions"):
        solve_rod(ROD, np.zeros(6), mesh=MESH, options=prbcas.ContinuumOptions())


def test_chain_equilibrium_reports_its_status():
    """One straight joint under axial compression P buckles at P = k/l: below it the straight
    equilibrium is stable (SUCCESS), above it every equilibrium continued from φ0 is the unstable
    straight one (UNSTABLE), and the batch carries one Status per load."""
    k, l = 2.0, 10.0
    m = SpatialPRBModel([l], [[k, k, 1.0]], np.zeros((1, 3)))
    below = m.equilibrium([-0.9 * k / l, 0, 0, 0, 0, 0])
    above = m.equilibrium([-1.1 * k / l, 0, 0, 0, 0, 0])
    assert below.status is Status.SUCCESS and below.message == "newton"
    assert above.status is Status.UNSTABLE and not above.stable
    both = m.equilibrium([[-0.9 * k / l, 0, 0, 0, 0, 0], [-1.1 * k / l, 0, 0, 0, 0, 0]])
    assert both.status == [Status.SUCCESS, Status.UNSTABLE] and len(both.messages) == 2
