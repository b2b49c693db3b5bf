"""The continuum model against closed-form and SciPy references (issue 2)."""

import numpy as np
import pytest
from references import bisshopp_drucker, shooting

import prbcas
from prbcas.planar.collocation import Mesh, discretise


@pytest.mark.parametrize("tip_angle", [0.3, 1.0, 2.5])
def test_pure_end_moment_gives_circular_arc(tip_angle):
    S, EI = 40.0, 20.0
    beam = prbcas.Beam(S, EI)
    M = tip_angle * EI / S
    sol = prbcas.solve_beam(beam, [0, 0, M])
    assert sol.success
    R = EI / M
    exact = [R * np.sin(S / R), R * (1 - np.cos(S / R)), S / R]
    assert np.abs(sol.tip - exact).max() < 1e-9 * S
    s = np.linspace(0, S, 9)
    arc = np.column_stack([R * np.sin(s / R), R * (1 - np.cos(s / R)), s / R])
    assert np.abs(sol.shape(s) - arc).max() < 1e-9 * S
    assert np.allclose(sol.moment(s), M, rtol=0, atol=1e-9 * M)


@pytest.mark.parametrize("alpha2", [1, 2, 5, 10])
def test_vertical_end_force_matches_bisshopp_drucker(alpha2):
    S, EI = 2.0, 3.0
    beam = prbcas.Beam(S, EI)
    sol = prbcas.solve_beam(beam, [0, alpha2 * EI / S**2, 0])
    assert sol.success
    t0, xL, dL = bisshopp_drucker(alpha2)
    x, y, th = sol.tip
    assert x / S == pytest.approx(xL, rel=1e-7)
    assert y / S == pytest.approx(dL, rel=1e-7)
    assert th == pytest.approx(t0, rel=1e-7)


def test_variable_stiffness_and_curvature_match_shooting():
    S = 30.0
    beam = prbcas.Beam(S, "50*(1 - 0.6*s/40)", "0.02 + 0.03*sin(2*pi*s/30)")
    wrench = [-0.02, 0.05, 0.3]
    s = np.linspace(0, S, 7)
    ref = shooting(S, lambda t: 50 * (1 - 0.6 * t / 40), lambda t: 0.02 + 0.03 * np.sin(2 * np.pi * t / 30),
                   wrench, s_eval=s)
    sol = prbcas.solve_beam(beam, wrench)
    assert sol.success
    assert np.abs(sol.tip - ref[-1]).max() < 1e-8 * S
    assert np.abs(sol.shape(s) - ref).max() < 1e-7 * S


def test_zero_load_reproduces_unloaded_shape():
    beam = prbcas.Beam.ctr_inner_tube()
    sol = prbcas.solve_beam(beam, [0, 0, 0])
    R = 27.0
    s = np.linspace(0, 27, 11)
    arc = np.column_stack([R * np.sin(s / R), R * (1 - np.cos(s / R)), s / R])
    assert np.abs(sol.shape(s) - arc).max() < 1e-9 * 27
    straight = prbcas.solve_beam(prbcas.Beam(10, 3.0), [0, 0, 0])
    assert np.abs(straight.shape(s * 10 / 27) - np.column_stack([s * 10 / 27, 0 * s, 0 * s])).max() < 1e-13


def test_observed_convergence_order_is_2d():
    """Legendre collocation of degree d: the tip error falls as h^(2d) (superconvergence at the tip)."""
    beam = prbcas.Beam(1.0, 1.0)
    alpha2 = 10.0
    t0, xL, dL = bisshopp_drucker(alpha2)
    for degree in (2, 3):
        errs = []
        Ks = (4, 8, 16)
        for K in Ks:
            tip = prbcas.solve_beam(beam, [0, alpha2, 0], mesh=Mesh(K, degree)).tip
            errs.append(abs(tip[1] - dL))
        orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
        print(f"degree {degree}: tip errors {errs}, observed orders {orders}")
        assert orders[-1] == pytest.approx(2 * degree, abs=0.35)


def test_large_deflection_by_continuation():
    beam = prbcas.Beam(1.0, 1.0)
    sol = prbcas.solve_beam(beam, [0, 50.0, 0])
    assert sol.success
    t0, xL, dL = bisshopp_drucker(50.0)
    assert sol.tip[1] == pytest.approx(dL, rel=1e-6)
    big = prbcas.solve_beam(beam, [0, 0, 1.9 * np.pi], mesh=Mesh(32, 6))
    assert big.success
    assert big.tip[2] == pytest.approx(1.9 * np.pi, rel=1e-12)
    R = 1 / (1.9 * np.pi)
    assert big.tip[0] == pytest.approx(R * np.sin(1.9 * np.pi), abs=1e-9)


def _paper_members():
    yield prbcas.Beam.ctr_inner_tube(), prbcas.LoadSet.polar(f=(0, 0.0075, 4), psi=(0, 2 * np.pi, 7), m=(0, 0.2, 3))
    yield prbcas.Beam.catheter(), prbcas.LoadSet.grid(fx=(-0.004, 0.004, 3), fy=(-0.004, 0.004, 3), m=(-0.25, 0.25, 3))
    yield prbcas.Beam.variable_curvature_tube(), prbcas.LoadSet.polar(f=(0, 0.0075, 3), psi=(0, 6, 4), m=(0, 0.2, 2))
    yield prbcas.Beam.variable_stiffness_catheter(), prbcas.LoadSet.grid(fx=(-0.004, 0.004, 3), fy=(-0.004, 0.004, 3),
                                                                       m=(-0.25, 0.25, 2))


@pytest.mark.parametrize("beam,loads", list(_paper_members()), ids=lambda v: getattr(v, "name", ""))
def test_ipopt_and_newton_agree_on_paper_members(beam, loads):
    a = prbcas.solve_beams(beam, loads, solver="newton")
    b = prbcas.solve_beams(beam, loads, solver="ipopt")
    assert a.success.all() and b.success.all()
    assert set(b.solver) == {"ipopt"}
    scale = np.abs(a.tips).max(axis=0)
    assert np.abs(a.tips - b.tips).max() <= 1e-9 * max(scale[0], scale[1])
    assert np.abs(a.tips[:, 2] - b.tips[:, 2]).max() <= 1e-9 * max(1.0, scale[2])


def test_default_mesh_tip_accuracy_on_paper_members():
    """The default mesh is within 1e-8·S of a much finer one on each paper member's extreme loads."""
    for beam, loads in _paper_members():
        W = loads.wrenches[np.argsort(-np.abs(loads.wrenches).sum(axis=1))[:3]]
        coarse = prbcas.solve_beams(beam, W).tips
        fine = prbcas.solve_beams(beam, W, mesh=Mesh(64, 8)).tips
        assert np.abs(coarse[:, :2] - fine[:, :2]).max() < 1e-8 * beam.length, beam.name


def test_batch_matches_single_solves_and_shapes():
    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(f=(0, 0.0075, 3), psi=(0, 6, 3), m=(0, 0.2, 2))
    batch = prbcas.solve_beams(beam, loads)
    s = np.linspace(0, 27, 5)
    shapes = batch.shape(s)
    assert shapes.shape == (len(loads), 5, 3)
    for q in (0, 7, len(loads) - 1):
        single = prbcas.solve_beam(beam, loads[q])
        assert np.abs(single.tip - batch.tips[q]).max() < 1e-11
        assert np.abs(single.shape(s) - shapes[q]).max() < 1e-11
        assert np.abs(batch[q].tip - batch.tips[q]).max() < 1e-13


def test_failed_load_is_reported_not_nan(monkeypatch):
    from prbcas.planar import solvers

    beam = prbcas.Beam(1.0, 1.0)
    loads = prbcas.LoadSet([[0, 1.0, 0], [0, 2.0, 0]])
    real = solvers.Solvers.accepted

    def refuse_second(self, Z, W, residual):  # pretend the second load never converges
        return real(self, Z, W, residual) & ~(np.atleast_2d(W)[:, 1] > 1.5)

    monkeypatch.setattr(solvers.Solvers, "accepted", refuse_second)
    batch = prbcas.solve_beams(beam, loads)
    assert batch.success.tolist() == [True, False]
    assert batch.n_failed == 1
    assert batch.status[1] is prbcas.Status.CONTINUATION_STALLED
    assert np.isfinite(batch.tips[0]).all()
    assert batch.converged().loads.wrenches.tolist() == [[0, 1.0, 0]]


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(length=0.0, EI=1.0), "length"),
        (dict(length=-2.0, EI=1.0), "length"),
        (dict(length=float("inf"), EI=1.0), "length"),
        (dict(length=10.0, EI=0.0), "EI"),
        (dict(length=10.0, EI="1 - s/5"), "EI must be strictly positive"),
        (dict(length=10.0, EI=float("nan")), "EI"),
        (dict(length=10.0, EI=1.0, curvature="1/(5 - s)"), "curvature"),
        (dict(length=10.0, EI=1.0, curvature="__import__('os')"), "curvature"),
        (dict(length=10.0, EI=lambda s: s - 1.0), "EI must be strictly positive"),
    ],
)
def test_bad_beam_input_raises_clear_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        prbcas.Beam(**kwargs)


def test_bad_mesh_and_wrench_raise_clear_value_error():
    beam = prbcas.Beam(1.0, 1.0)
    with pytest.raises(ValueError, match="intervals"):
        Mesh(0, 4)
    with pytest.raises(ValueError, match="degree"):
        Mesh(4, 0)
    with pytest.raises(ValueError, match="wrench"):
        prbcas.solve_beam(beam, [1.0, 2.0])
    with pytest.raises(ValueError, match="wrench"):
        prbcas.solve_beam(beam, [1.0, np.nan, 0])
    with pytest.raises(ValueError, match="N×3"):
        prbcas.LoadSet(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="count"):
        prbcas.LoadSet.grid(fx=(0, 1, 0))
    with pytest.raises(ValueError, match="solver"):
        prbcas.solve_beams(beam, [[0, 0, 0]], solver="bogus")


def test_loadset_builders():
    L = prbcas.LoadSet.polar(f=(0, 2, 3), psi=(0, np.pi / 2, 2), m=1.5)
    assert len(L) == 6
    assert np.allclose(L.wrenches[-1], [0, 2, 1.5])
    G = prbcas.LoadSet.grid(fx=(-1, 1, 3), fy=2.0, m=(0, 1, 2))
    assert len(G) == 6 and np.allclose(G.max_abs, [1, 2, 1])


def test_collocation_is_cached_per_beam_and_mesh():
    beam = prbcas.Beam(1.0, 1.0)
    assert discretise(beam) is discretise(beam)
    assert discretise(beam, Mesh(4, 3)) is not discretise(beam)


def test_a_saddle_never_seeds_the_next_load_of_a_sweep():
    """Issue 14: a compressed beam past buckling (fx = −3·F_cr, F_cr = π²EI/(4S²)) under growing small
    lateral forces. Newton from the unloaded shape converges to a saddle at the first load; before
    the fix that saddle seeded every following load (each then re-solved by IPOPT from scratch,
    SUCCESS_STABILISED). Now it is stabilised at once and seeds the rest, which Newton solves on
    the stable branch. Reference: each load minimised by IPOPT from the unloaded shape, and the
    Hessian's eigenvalues (NumPy) for stability."""
    S, EI = 10.0, 2.0
    F_cr = np.pi**2 * EI / (4 * S**2)
    beam = prbcas.Beam(S, EI)
    W = np.array([[-3 * F_cr, fy, 0.0] for fy in np.linspace(0.001, 0.01, 6)])
    sol = prbcas.solve_beams(beam, prbcas.LoadSet(W))
    assert sol.success.all()
    assert sol.status[0] is prbcas.Status.SUCCESS_STABILISED
    assert all(s is prbcas.Status.SUCCESS for s in sol.status[1:]), [s.value for s in sol.status]
    col = discretise(beam)
    for q in range(len(W)):
        assert np.linalg.eigvalsh(np.asarray(col.hessian(sol.Z[q], W[q])))[0] > 0
        ref = prbcas.solve_beam(beam, W[q], solver="ipopt")
        assert np.abs(sol.tips[q] - ref.tip).max() < 1e-8 * S


def test_large_mesh_operators_are_sparse_and_match_automatic_derivatives():
    """Issue 20: above Collocation.DENSE_LIMIT unknowns the Hessian is written out from the sparse
    per-interval operators (MX); it must equal CasADi's AD Jacobian of the gradient, the operators
    must hold (d+1) nonzeros per Gauss point (O(K) storage), and the solution must match the
    closed-form circle of a pure end moment."""
    import casadi as ca

    S, EI = 40.0, 20.0
    beam = prbcas.Beam(S, EI)
    mesh = Mesh(120, 5)
    col = discretise(beam, mesh)
    assert col.n_unknowns > col.DENSE_LIMIT
    assert col.theta_operator.nnz() == 120 * 5 * 6 and col.dtheta_operator.nnz() == 120 * 5 * 6
    ad = ca.Function("ad", [col.z_sym, col.w_sym], [ca.jacobian(col.gradient_expr, col.z_sym)])
    rng = np.random.default_rng(0)
    z = col.z_unloaded + 0.3 * rng.standard_normal(col.n_unknowns)
    w = np.array([0.3, -0.2, 0.1])
    H, H_ad = (np.asarray(ca.DM(f(z, w)).full()) for f in (col.hessian, ad))
    assert np.abs(H - H_ad).max() <= 1e-12 * np.abs(H_ad).max()
    M = 2.0 * EI / S
    sol = prbcas.solve_beam(beam, [0, 0, M], mesh=mesh)
    R = EI / M
    s = np.linspace(0, S, 7)
    arc = np.column_stack([R * np.sin(s / R), R * (1 - np.cos(s / R)), s / R])
    assert sol.success and np.abs(sol.shape(s) - arc).max() < 1e-9 * S


def test_large_mesh_stability_by_sparse_inertia_matches_eigenvalues():
    """The sparse LDLᵀ inertia test of large meshes against NumPy's eigenvalues of the same Hessian:
    a compressed straight beam is stable below the Euler load π²EI/(4S²) and not above it."""
    S, EI = 10.0, 2.0
    col = discretise(prbcas.Beam(S, EI), Mesh(110, 5))
    assert col.n_unknowns > col.DENSE_LIMIT
    F_cr = np.pi**2 * EI / (4 * S**2)
    z = np.zeros(col.n_unknowns)
    for factor in (0.9, 1.1, 3.0):
        w = np.array([-factor * F_cr, 0.0, 0.0])
        lam = np.linalg.eigvalsh(np.asarray(col.hessian(z, w)))[0]
        assert bool(col.unstable(z[None], w[None])[0]) == (lam < 0), (factor, lam)
        assert (lam < 0) == (factor > 1)


def test_batch_solver_status_is_ipopts_word_per_load():
    """BatchSolution.solver_status: IPOPT's return status for each load IPOPT solved, None for Newton's."""
    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet([[0.001, 0.0, 0.0], [0.0, 0.002, 0.01]])
    by_ipopt = prbcas.solve_beams(beam, loads, solver="ipopt")
    assert by_ipopt.solver == ["ipopt", "ipopt"]
    assert by_ipopt.solver_status == [by_ipopt[q].solver_status for q in range(2)]
    # IPOPT's own word (a known return status), whatever the accepted outcome in .status says
    assert all(s is not None and prbcas.Status.from_ipopt(s) is not prbcas.Status.SOLVER_ERROR
               for s in by_ipopt.solver_status)
    assert prbcas.solve_beams(beam, loads).solver_status == [None, None]
