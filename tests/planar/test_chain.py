"""The chain's O(n) closed forms and batch Newton (issue 20), and which equilibrium it returns (issue 14).

References: the symbolic CasADi Functions of prbcas.planar.chain.symbolic (exact AD derivatives), NumPy's
eigenvalues of the AD Hessian, and a fine load continuation with CasADi's own 'newton' rootfinder.
"""

import numpy as np
import pytest

import prbcas
from prbcas import Status
from prbcas.planar.chain import chain_functions
from prbcas.planar.chain.equilibrium import chain_arrays
from prbcas.planar.chain.symbolic import chain_newton


def _random_model(rng, n):
    return prbcas.PRBModel(rng.uniform(0.5, 3, n), rng.uniform(0.1, 2, n), rng.uniform(-1, 1, n),
                           float(rng.uniform(-0.3, 0.3)), base_length=float(rng.choice([0.0, 1.3])))


@pytest.mark.parametrize("n", [1, 2, 5, 40])
def test_closed_forms_match_the_symbolic_functions(n):
    rng = np.random.default_rng(n)
    model = _random_model(rng, n)
    fns, par = chain_functions(n), model.parameters
    Phi = rng.uniform(-2, 2, (6, n))
    W = rng.normal(0, 2, (6, 3))
    ch = chain_arrays(model)
    T = np.cumsum(Phi, axis=1)
    tip, J, tau = ch.tip(T), ch.jacobian(T), ch.torques(T, W)
    r, _ = ch.residual(T, W)
    V = ch.energy(T, W)
    for q in range(6):
        scale = 1 + np.abs(np.asarray(fns["jacobian"](Phi[q], par))).max() * (1 + np.abs(W[q]).max())
        assert np.abs(tip[q] - np.asarray(fns["fk"](Phi[q], par)).ravel()).max() <= 1e-13 * scale
        assert np.abs(J[q] - np.asarray(fns["jacobian"](Phi[q], par))).max() <= 1e-13 * scale
        assert np.abs(tau[q] - np.asarray(fns["torque"](Phi[q], W[q], par)).ravel()).max() <= 1e-13 * scale
        assert np.abs(r[q] - np.asarray(fns["residual"](Phi[q], W[q], par)).ravel()).max() <= 1e-12 * scale
        assert abs(V[q] - float(fns["energy"](Phi[q], W[q], par))) <= 1e-12 * scale * (1 + abs(V[q]))
    # the model's methods are these closed forms, for one configuration and for a batch
    assert np.allclose(model.torques(Phi, W), tau, rtol=0, atol=0)
    assert np.allclose(model.torques(Phi[0], W[0]), tau[0], rtol=0, atol=0)
    assert np.allclose(model.tip(Phi), tip, rtol=0, atol=0) and model.jacobian(Phi).shape == (6, 3, n)


@pytest.mark.parametrize("n", [2, 6, 30])
def test_tridiagonal_hessian_is_the_ad_hessian_in_absolute_angles(n):
    """∇²_θV = Lᵀ⁻¹ (∂r/∂φ) L⁻¹ with θ = Lφ; its pivots decide stability as its eigenvalues do."""
    rng = np.random.default_rng(10 + n)
    model = _random_model(rng, n)
    ch = chain_arrays(model)
    L = np.tril(np.ones((n, n)))
    Linv = np.linalg.inv(L)
    seen = set()
    for _ in range(60):
        phi, w = rng.uniform(-2, 2, n), rng.normal(0, 1.5, 3) * 10 ** rng.uniform(-3, 0)
        A = np.asarray(chain_functions(n)["residual_jacobian"](phi, w, model.parameters))
        H = Linv.T @ A @ Linv
        T = np.cumsum(phi)[None]
        diag = ch.hessian_diagonal(T, w[None])[0]
        assert np.abs(np.diag(H) - diag).max() <= 1e-11 * np.abs(A).max()
        assert np.abs(np.diag(H, 1) - ch.hess_off).max() <= 1e-11 * np.abs(A).max()
        assert np.abs(np.triu(H, 2)).max() <= 1e-11 * np.abs(A).max()
        lam = np.linalg.eigvalsh(0.5 * (A + A.T))[0]
        if abs(lam) > 1e-8:
            assert bool(ch.stable(T, w[None])[0]) == (lam > 0)
            seen.add(bool(lam > 0))
        if ch.convex(w[None])[0]:  # convex for every θ: the Hessian is positive definite here too
            assert lam > 0
    assert seen == {True, False}


def _fine_continuation(model, w, steps=400):
    """The branch reached continuously from φ0: CasADi's 'newton' rootfinder over λ = 1/steps … 1."""
    rf = chain_newton(model.dof)
    phi = model.phi0.copy()
    for lam in np.linspace(0, 1, steps + 1)[1:]:
        phi = np.asarray(rf(phi, lam * np.asarray(w, float), model.parameters)).ravel()
    return phi


ISSUE_MODEL = dict(lengths=[9, 9, 9], stiffness=[20, 10, 10], phi0=[0.1, 0.3, 0.3], tip_offset=0.05)


@pytest.mark.parametrize("fy", [300.0, 1e3])
def test_large_load_gives_the_branch_reached_from_no_load(fy):
    """Issue 14: before, [0, 1e3, 0] returned an unstable folded chain with success=True and
    [0, 300, 0] a stable one with joint 1 turned past 2π (energy −7291 against −8077)."""
    model = prbcas.PRBModel(**ISSUE_MODEL)
    w = np.array([0.0, fy, 0.0])
    eq = model.equilibrium(w)
    ref = _fine_continuation(model, w)
    V = float(chain_functions(3)["energy"](ref, w, model.parameters))
    assert eq.success and eq.stable and eq.status is Status.SUCCESS
    assert np.abs(eq.phi - ref).max() <= 1e-8, (eq.phi, ref)
    assert abs(eq.energy - V) <= 1e-9 * abs(V)
    assert np.abs(eq.phi).max() < np.pi  # no joint wound round
    if fy == 1e3:
        assert np.allclose(eq.tip[:2], [0.029, 27.0], atol=1e-3)


def test_a_guess_on_a_higher_energy_branch_is_not_kept_by_the_lowest_energy_rule():
    model = prbcas.PRBModel(**ISSUE_MODEL)
    w = np.array([0.0, 300.0, 0.0])
    wound = np.array([7.77, -6.18, -0.02])  # the wound-round equilibrium of the issue, as a guess
    eq = model.equilibrium(w, guess=wound, branch="lowest-energy")
    assert eq.success and eq.status is Status.SUCCESS_BY_CONTINUATION
    assert np.abs(eq.phi - _fine_continuation(model, w)).max() <= 1e-8


def test_only_unstable_equilibria_are_failures():
    """A straight symmetric chain compressed past its buckling load: the straight chain is an
    equilibrium, but unstable (k_eff/L² bound: 5 N ≫ the buckling load of about 0.3 N)."""
    model = prbcas.PRBModel([9, 9, 9], [20, 10, 10], [0, 0, 0])
    eq = model.equilibrium([-5.0, 0.0, 0.0])
    assert not eq.success and not eq.stable and eq.status is Status.UNSTABLE
    assert np.abs(eq.phi).max() == 0.0
    tilted = model.equilibrium([-5.0, 1e-3, 0.0])  # a small lateral force selects a buckled branch
    assert tilted.success and tilted.stable and tilted.tip[1] > 1.0


def test_batch_statuses_and_convex_shortcut_agree_with_continuation():
    """Small loads (V convex: Newton alone) and large ones (continuation too) in one batch; every
    result equals the fine continuation of CasADi's rootfinder."""
    rng = np.random.default_rng(3)
    model = _random_model(rng, 4)
    W = np.vstack([rng.normal(0, 0.003, (4, 3)), rng.normal(0, 4.0, (4, 3))])
    ch = chain_arrays(model)
    convex = ch.convex(W)
    assert convex[:4].all() and not convex[4:].any()
    eq = model.equilibrium(W)
    assert len(eq.status) == len(W) and all(isinstance(s, Status) for s in eq.status)
    for q in range(len(W)):
        if eq.success[q]:
            ref = _fine_continuation(model, W[q])
            V_ref = float(chain_functions(4)["energy"](ref, W[q], model.parameters))
            assert eq.energy[q] <= V_ref + 1e-9 * (1 + abs(V_ref))  # never a higher-energy branch
    assert eq.success[:4].all()


def test_newton_matches_casadi_rootfinder_at_n_100():
    """The batch Newton against the symbolic 'newton' rootfinder (dense Jacobian) at n = 100."""
    n = 100
    rng = np.random.default_rng(4)
    model = prbcas.PRBModel(np.full(n, 0.4), rng.uniform(5, 10, n), rng.uniform(-0.02, 0.02, n))
    W = rng.normal(0, 1, (5, 3)) * [5e-4, 5e-4, 0.5]  # V convex: one equilibrium, which both must find
    assert chain_arrays(model).convex(W).all()
    eq = model.equilibrium(W)
    rf = chain_newton(n)
    for q in range(5):
        ref = np.asarray(rf(model.phi0, W[q], model.parameters)).ravel()
        assert eq.success[q] and np.abs(eq.phi[q] - ref).max() <= 1e-10 * (1 + np.abs(ref).max())


@pytest.mark.parametrize("m", [3, 4, 20, 100])
@pytest.mark.parametrize("cond", [1.0, 1e6])
def test_tall_least_squares_matches_lapack_per_system(m, cond):
    """The stacked Householder least squares of estimate_wrench against numpy.linalg.lstsq, one
    system at a time; tolerance from the least-squares perturbation bound, ~ m·eps·cond²·‖r‖/‖A‖‖x‖
    + m·eps·cond (here with residual, so the cond² term counts)."""
    from prbcas.planar.chain.least_squares import tall_least_squares

    rng = np.random.default_rng(11)
    N, k = 40, 3
    U, _ = np.linalg.qr(rng.standard_normal((N, m, k)))
    V, _ = np.linalg.qr(rng.standard_normal((N, k, k)))
    A = (U * np.geomspace(1.0, 1.0 / cond, k)[None, None, :]) @ V
    b = rng.standard_normal((N, m))
    x = tall_least_squares(A, b)
    for q in range(N):
        ref = np.linalg.lstsq(A[q], b[q], rcond=None)[0]
        bound = 50 * m * np.finfo(float).eps * cond * (1 + cond) * np.linalg.norm(b[q]) / np.linalg.norm(A[q], 2)
        assert np.abs(x[q] - ref).max() <= bound + 50 * m * np.finfo(float).eps * cond * np.abs(ref).max()


def test_tall_least_squares_refuses_wide_systems():
    from prbcas.planar.chain.least_squares import tall_least_squares

    with pytest.raises(ValueError, match="m >= k"):
        tall_least_squares(np.ones((2, 2, 3)), np.ones((2, 2)))
