"""A straight PRB chain cannot move its tip along its axis: stiffness and wrench estimate say so.

Reference: for a straight chain along x with joints at a_i = l0 + Σ_{j<i} l_j and the tip at L,
a tip force fy and moment m load joint i by τ_i = fy (L − a_i) + m, so δφ_i = τ_i / k_i and

    δy = Σ (L − a_i) δφ_i,   δθ = Σ δφ_i,   δx = 0.

The compliance in (y, θ) is therefore Σ_i (1/k_i)·[[(L−a_i)², L−a_i], [L−a_i, 1]] and its x row and
column are zero (closed form, independent of CasADi's derivatives).
"""

from __future__ import annotations

import warnings

import casadi as ca
import numpy as np
import pytest

import prbcas
from prbcas.io.export import exported_functions

LENGTHS, STIFFNESS = np.array([9.0, 8.0, 6.0, 4.0]), np.array([30.0, 12.0, 9.0, 5.0])


def straight_model(base=0.0):
    return prbcas.PRBModel(LENGTHS, STIFFNESS, np.zeros(4), base_length=base)


def closed_form_compliance(base=0.0):
    a = base + np.concatenate([[0.0], np.cumsum(LENGTHS)[:-1]])
    L = base + LENGTHS.sum()
    C = np.zeros((3, 3))
    for ai, k in zip(a, STIFFNESS):
        v = np.array([0.0, L - ai, 1.0])
        C += np.outer(v, v) / k
    return C


@pytest.mark.parametrize("base", [0.0, 2.5])
def test_straight_chain_stiffness_raises_a_clear_error_naming_the_cause(base):
    model = straight_model(base)
    with pytest.raises(prbcas.SingularConfigurationError) as info:
        model.cartesian_stiffness(np.zeros(4))
    text = str(info.value)
    assert "straight" in text and "axial compliance" in text and "cartesian_compliance" in text
    assert "subspace=('y', 'theta')" in text
    assert isinstance(info.value, ValueError)  # the library's input-error type


@pytest.mark.parametrize("base", [0.0, 2.5])
def test_straight_chain_compliance_and_observable_stiffness_match_the_closed_form(base):
    model = straight_model(base)
    C_ref = closed_form_compliance(base)
    C = model.cartesian_compliance(np.zeros(4))
    np.testing.assert_allclose(C, C_ref, rtol=1e-13, atol=1e-15 * np.abs(C_ref).max())
    K_yt = model.cartesian_stiffness(np.zeros(4), subspace=("y", "theta"))
    np.testing.assert_allclose(K_yt, np.linalg.inv(C_ref[1:, 1:]), rtol=1e-10)
    # names and indices are the same subspace, in the order given
    np.testing.assert_allclose(model.cartesian_stiffness(np.zeros(4), subspace=[2, 1]), K_yt[::-1, ::-1],
                               rtol=1e-12)


def test_subspace_stiffness_is_the_inverse_of_the_compliance_block_at_a_bent_configuration():
    model = straight_model()
    phi = np.array([0.3, -0.2, 0.4, 0.1])
    w = np.array([0.05, 0.1, 0.2])
    C = model.cartesian_compliance(phi, w)
    np.testing.assert_allclose(model.cartesian_stiffness(phi, w), np.linalg.inv(C), rtol=1e-10)
    np.testing.assert_allclose(model.cartesian_stiffness(phi, w, subspace=("x", "theta")),
                               np.linalg.inv(C[np.ix_([0, 2], [0, 2])]), rtol=1e-10)


def test_bad_subspace_and_too_many_coordinates_for_the_dof():
    model = straight_model()
    for bad in (["z"], [], ["x", "x"], [3], [True]):
        with pytest.raises(ValueError, match="subspace"):
            model.cartesian_stiffness(np.zeros(4), subspace=bad)
    two = prbcas.PRBModel([5.0, 5.0], [1.0, 2.0], [0.0, 0.0])
    with pytest.raises(prbcas.SingularConfigurationError, match="at most 2"):
        two.cartesian_stiffness(np.array([0.2, 0.1]))
    assert np.isfinite(two.cartesian_stiffness(np.array([0.2, 0.1]), subspace=("y", "theta"))).all()


def test_exported_stiffness_is_all_nan_exactly_where_the_chain_is_singular():
    model = straight_model()
    f = exported_functions(model)["prb_cartesian_stiffness"]
    K0 = np.asarray(f(np.zeros(4)))
    assert np.isnan(K0).all()  # the documented flag: every entry NaN, never a mix of inf and numbers
    for phi in (np.array([0.3, -0.2, 0.4, 0.1]), np.array([0.0, 1e-3, 0.0, 0.0])):
        K = np.asarray(f(phi))
        assert np.isfinite(K).all()
        np.testing.assert_allclose(K, model.cartesian_stiffness(phi), rtol=1e-8)
    # a straight chain at another angle is singular too
    assert np.isnan(np.asarray(f(np.array([0.7, 0.0, 0.0, 0.0])))).all()
    assert isinstance(f, ca.Function) and f.n_out() == 1  # the C signature is unchanged


def test_estimate_wrench_at_a_straight_chain_warns_that_fx_is_not_observable():
    model = straight_model()
    w = np.array([0.4, 0.0, 0.0])  # pure tension: the straight chain does not move at all
    with pytest.warns(prbcas.UnobservableWrenchWarning, match="along x produces no joint torque"):
        est = model.estimate_wrench(np.zeros(4))
    assert est[0] == 0.0 != w[0]  # what the warning is about
    est2, observable = model.estimate_wrench(np.zeros((3, 4)), return_observable=True)
    assert observable.dtype == bool and not observable.any() and est2.shape == (3, 3)


def test_estimate_wrench_at_a_bent_chain_is_exact_and_silent():
    model = straight_model()
    w = np.array([0.05, 0.1, 0.2])
    eq = model.equilibrium(w)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        np.testing.assert_allclose(model.estimate_wrench(eq.phi), w, atol=1e-9)
    _, ok = model.estimate_wrench(eq.phi, return_observable=True)
    assert ok is True


def test_rcond_estimate_brackets_the_eigenvalue_ratio_and_matches_its_casadi_form():
    """q ∈ [R/m², R] with R = λ_min/λ_max of G (reference: numpy's eigvalsh), and the symbolic form
    used by the export gives the numpy value."""
    from prbcas.planar.chain import observability as obs

    rng = np.random.default_rng(14)
    for m in (1, 2, 3):
        for _ in range(300):
            A = rng.normal(size=(m, 4)) * np.exp(rng.uniform(-9, 0, size=(m, 1)))
            G = A @ A.T
            lam = np.linalg.eigvalsh(G)
            R = lam[0] / lam[-1]
            q = obs.rcond_estimate(G[None])[0]
            assert R / m**2 * (1 - 1e-9) <= q <= R * (1 + 1e-9)
    model = straight_model()
    J_sym = ca.SX.sym("J", 3, 4)
    f = ca.Function("q", [J_sym], [obs.rcond_symbolic(J_sym, model.total_length)])
    for phi in (np.array([0.3, -0.2, 0.4, 0.1]), np.zeros(4)):
        J = model.jacobian(phi)
        Js = obs.scaled_jacobian(J, model.total_length)
        assert float(f(J)) == pytest.approx(obs.rcond_estimate((Js @ Js.T)[None])[0], rel=1e-10, abs=1e-300)
