"""Property-based tests (hypothesis) over random members and loads (issue 8, part 1).

Random members (numbers, Python callables and expression strings: tapered EI, sinusoidal and
linear-radius curvature) and loads scaled to each member: zero load gives the unloaded shape
(checked against an independent ``solve_ivp`` integration of θ0′ = κ0), reversing fy and m on a
straight member mirrors y and θ, the PRB Jacobian matches central finite differences of ``.tip``,
Eq. (14) gives positive stiffness on sensible members, and every result is finite or explicitly
failed. The runs are derandomised; see ``hostile_support.hsettings``.
"""

from __future__ import annotations

import json
import math

import numpy as np
from hostile_support import N_EXAMPLES, hsettings
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import prbcas
from prbcas import Beam, LoadSet, PRBModel, fit_prb, solve_beam, solve_beams


# -- random members and loads ----------------------------------------------------------------------
@st.composite
def members(draw, straight: bool | None = None):
    """A Beam with its independent description: (beam, EI(s) reference, κ0(s) reference, EI_min).

    EI is a number, a tapered expression string, or a Python callable; the curvature is 0, a
    number, a sinusoidal expression or a linearly varying radius of curvature (as in Section V-C).
    """
    L = draw(st.floats(5.0, 80.0))
    EI0 = draw(st.floats(1.0, 500.0))
    kind = draw(st.sampled_from(["number", "tapered", "callable"]))
    if kind == "number":
        EI, ref_EI, EI_min = EI0, (lambda s: np.full_like(np.asarray(s, float), EI0)), EI0
    elif kind == "tapered":
        a = draw(st.floats(0.0, 0.7))
        EI = f"{EI0!r}*(1 - {a!r}*s/{L!r})"

        def ref_EI(s, EI0=EI0, a=a, L=L):
            return EI0 * (1 - a * np.asarray(s, float) / L)

        EI_min = EI0 * (1 - a)
    else:
        a = draw(st.floats(0.0, 0.5))

        def EI(s, EI0=EI0, a=a, L=L):  # a plain Python callable (vectorised by NumPy)
            return EI0 * (1 + a * np.cos(3 * np.pi * np.asarray(s) / L))

        ref_EI, EI_min = EI, EI0 * (1 - a)
    if straight is None:
        straight = draw(st.booleans())
    if straight:
        curvature, ref_k = 0.0, (lambda s: np.zeros_like(np.asarray(s, float)))
    else:
        ckind = draw(st.sampled_from(["number", "sine", "radius"]))
        if ckind == "number":
            c = draw(st.floats(-1.5, 1.5).filter(lambda v: abs(v) > 1e-3)) / L
            curvature, ref_k = c, (lambda s, c=c: np.full_like(np.asarray(s, float), c))
        elif ckind == "sine":
            amp = draw(st.floats(-1.5, 1.5)) / L
            period = draw(st.floats(0.5, 4.0)) * L
            curvature = f"{amp!r}*sin(2*pi*s/{period!r})"

            def ref_k(s, amp=amp, period=period):
                return amp * np.sin(2 * np.pi * np.asarray(s, float) / period)
        else:
            r0 = draw(st.floats(1.0, 3.0)) * L
            r1 = draw(st.floats(0.33, 3.0)) * L
            curvature = f"1/({r0!r} - ({r0!r} - {r1!r})*s/{L!r})"

            def ref_k(s, r0=r0, r1=r1, L=L):
                return 1.0 / (r0 - (r0 - r1) * np.asarray(s, float) / L)
    beam = Beam(L, EI, curvature, name=f"random {kind}")
    return beam, ref_EI, ref_k, EI_min


def scaled_wrench(draw, beam, EI_min, force=1.5, moment=1.5):
    """[fx, fy, m] with |f|·L²/EI_min <= force and |m|·L/EI_min <= moment (moderate bending)."""
    L = beam.length
    fx, fy = (draw(st.floats(-force, force)) * EI_min / L**2 for _ in range(2))
    m = draw(st.floats(-moment, moment)) * EI_min / L
    return np.array([fx, fy, m])


def unloaded_reference(ref_k, L, s_out):
    """[x, y, θ] of the unloaded centreline by solve_ivp of θ′ = κ0, x′ = cos θ, y′ = sin θ."""
    sol = solve_ivp(lambda s, u: [float(ref_k(s)), math.cos(u[0]), math.sin(u[0])], (0.0, L), [0.0, 0.0, 0.0],
                    t_eval=s_out, rtol=1e-12, atol=1e-13 * L, method="DOP853")
    return np.column_stack([sol.y[1], sol.y[2], sol.y[0]])


@hsettings(N_EXAMPLES["expression_values"])
@given(members())
def test_profiles_evaluate_like_their_independent_formula(member):
    """Expression strings (safe parser) and callables give the values of the same formula in NumPy."""
    beam, ref_EI, ref_k, _ = member
    s = np.linspace(0.0, beam.length, 37)
    np.testing.assert_allclose(beam.EI(s), ref_EI(s), rtol=1e-13)
    np.testing.assert_allclose(beam.curvature(s), ref_k(s), rtol=1e-13, atol=1e-15)
    # the plain-data round trip keeps numbers and expressions exactly
    try:
        data = beam.to_dict()
    except ValueError as exc:
        assert "callable" in str(exc)
    else:
        again = Beam.from_dict(json.loads(json.dumps(data)))
        np.testing.assert_array_equal(again.EI(s), beam.EI(s))
        np.testing.assert_array_equal(again.curvature(s), beam.curvature(s))


@hsettings(N_EXAMPLES["unloaded"])
@given(members(), st.sampled_from(["newton", "ipopt"]))
def test_zero_load_gives_the_unloaded_shape(member, solver):
    """w = 0: the no-load shape, θ′ = κ0; zero deflection for a straight member."""
    beam, _, ref_k, _ = member
    L = beam.length
    sol = solve_beam(beam, [0.0, 0.0, 0.0], solver=solver)
    assert sol.success, sol.status
    s = np.linspace(0.0, L, 9)
    ref = unloaded_reference(ref_k, L, s)
    np.testing.assert_allclose(sol.shape(s)[:, :2], ref[:, :2], atol=1e-8 * L, rtol=0)
    np.testing.assert_allclose(sol.shape(s)[:, 2], ref[:, 2], atol=1e-8, rtol=0)
    np.testing.assert_allclose(sol.moment(s), 0.0, atol=1e-12)
    if beam.is_straight:
        np.testing.assert_allclose(sol.tip, [L, 0.0, 0.0], atol=1e-12 * L)
        np.testing.assert_allclose(sol.shape(s)[:, 1:], 0.0, atol=1e-12 * L)


@hsettings(N_EXAMPLES["mirror"])
@given(st.data(), members(straight=True), st.sampled_from(["newton", "ipopt"]))
def test_reversing_fy_and_m_mirrors_a_straight_member(data, member, solver):
    """(fx, fy, m) → (fx, −fy, −m) on a straight member gives y → −y and θ → −θ along the member."""
    beam, _, _, EI_min = member
    w = scaled_wrench(data.draw, beam, EI_min)
    mirrored = w * np.array([1.0, -1.0, -1.0])
    a = solve_beam(beam, w, solver=solver)
    b = solve_beam(beam, mirrored, solver=solver)
    assert a.success and b.success, (a.status, b.status)
    s = np.linspace(0.0, beam.length, 7)
    sa, sb = a.shape(s), b.shape(s)
    L = beam.length
    np.testing.assert_allclose(sb[:, 0], sa[:, 0], atol=1e-9 * L, rtol=0)
    np.testing.assert_allclose(sb[:, 1], -sa[:, 1], atol=1e-9 * L, rtol=0)
    np.testing.assert_allclose(sb[:, 2], -sa[:, 2], atol=1e-9, rtol=0)
    # the batch path (continuation order, warm starts) mirrors too
    batch = solve_beams(beam, LoadSet(np.vstack([w, mirrored])), solver=solver)
    assert batch.n_failed == 0
    np.testing.assert_allclose(batch.tips[1] * [1, -1, -1], batch.tips[0], atol=1e-9 * L)


@st.composite
def prb_models(draw):
    n = draw(st.integers(1, 8))
    lengths = draw(st.lists(st.floats(0.1, 20.0), min_size=n, max_size=n))
    k = draw(st.lists(st.floats(0.01, 1000.0), min_size=n, max_size=n))
    phi0 = draw(st.lists(st.floats(-1.0, 1.0), min_size=n, max_size=n))
    offset = draw(st.floats(-1.0, 1.0))
    base = draw(st.sampled_from([0.0, draw(st.floats(0.0, 10.0))]))
    return PRBModel(lengths, k, phi0, offset, base)


@hsettings(N_EXAMPLES["jacobian"])
@given(st.data(), prb_models())
def test_prb_jacobian_matches_central_differences(data, model):
    """J = ∂p̂/∂φ (CasADi AD) against central differences of PRBModel.tip, single and batched."""
    n = model.dof
    phi = np.array(data.draw(st.lists(st.floats(-np.pi, np.pi), min_size=n, max_size=n)))
    h = 1e-6
    fd = np.empty((3, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        fd[:, j] = (model.tip(phi + e) - model.tip(phi - e)) / (2 * h)
    J = model.jacobian(phi)
    scale = model.total_length + 1.0
    # central-difference error ~ h²·|p'''| + eps·|p|/h, both below 1e-8·scale here
    np.testing.assert_allclose(J, fd, atol=1e-7 * scale, rtol=0)
    batch = model.jacobian(np.vstack([phi, phi[::-1]]))
    np.testing.assert_allclose(batch[0], J, rtol=0, atol=1e-14 * scale)
    np.testing.assert_allclose(batch[1], model.jacobian(phi[::-1]), rtol=0, atol=1e-14 * scale)
    # τ = Jᵀw (Eq. 7)
    w = np.array([0.3, -0.2, 0.1])
    np.testing.assert_allclose(model.torques(phi, w), J.T @ w, rtol=1e-12, atol=1e-14 * scale)


@hsettings(N_EXAMPLES["stiffness"])
@given(st.data(), members(), st.integers(1, 6))
def test_fitted_stiffness_is_positive_on_sensible_members(data, member, dof):
    """EI > 0 and loads that bend every joint: Eq. (14) gives finite k_i > 0, all loads used."""
    beam, _, _, EI_min = member
    L = beam.length
    f = data.draw(st.floats(0.2, 1.5)) * EI_min / L**2
    m = data.draw(st.floats(0.2, 1.5)) * EI_min / L
    loads = LoadSet.polar(f=(0.0, f, 3), psi=(0.0, 2 * np.pi, 7), m=(-m, m, 3))
    model = fit_prb(beam, loads, dof=dof)
    assert model.dof == dof
    assert np.all(np.isfinite(model.stiffness)) and np.all(model.stiffness > 0), model.stiffness
    assert model.info["n_failed"] == 0 and model.info["n_loads"] == len(loads)
    # each k_i is of the order of the member's bending stiffness over a segment (EI/l .. 2EI/l range)
    l = L / dof
    EI_max = float(beam.EI(np.linspace(0, L, 201)).max())
    assert np.all(model.stiffness > 0.2 * EI_min / l) and np.all(model.stiffness < 5 * EI_max / l)


@hsettings(N_EXAMPLES["finite_continuum"])
@given(st.data(), members(), st.sampled_from(["newton", "ipopt"]))
def test_continuum_results_are_finite_or_explicitly_failed(data, member, solver):
    """Large loads too: success means finite values; failure means success False with a status."""
    beam, _, _, EI_min = member
    loads = np.array([scaled_wrench(data.draw, beam, EI_min, force=40.0, moment=6.0) for _ in range(3)])
    for w in loads:
        sol = solve_beam(beam, w, solver=solver)
        assert isinstance(sol.success, bool) and isinstance(sol.status, str) and sol.status
        values = np.concatenate([sol.tip, sol.shape([0.0, beam.length / 2]).ravel(), sol.moment([0.0])])
        if sol.success:
            assert np.all(np.isfinite(values)), (w, sol.status, values)
        else:
            assert np.all(np.isnan(sol.tip)), "a failed load must not carry numbers that look like a result"
    batch = solve_beams(beam, loads, solver=solver)
    ok = batch.success
    assert np.all(np.isfinite(batch.tips[ok])) and np.all(np.isnan(batch.tips[~ok]))
    assert batch.n_failed == int((~ok).sum()) and all(isinstance(t, str) and t for t in batch.status)


@hsettings(N_EXAMPLES["finite_chain"])
@given(st.data(), prb_models())
def test_chain_equilibrium_is_finite_or_explicitly_failed(data, model):
    """K(φ−φ0) = J(φ)ᵀw: success means a finite φ with a small residual, else success False."""
    scale = float(model.stiffness.min()) / max(model.total_length, 1e-3)
    W = np.array([[data.draw(st.floats(-50, 50)) * scale, data.draw(st.floats(-50, 50)) * scale,
                   data.draw(st.floats(-20, 20)) * float(model.stiffness.min())] for _ in range(3)])
    eq = model.equilibrium(W)
    for q in range(len(W)):
        if eq.success[q]:
            assert np.all(np.isfinite(eq.phi[q])) and np.all(np.isfinite(eq.tip[q]))
            assert eq.residual[q] <= prbcas.ChainOptions().residual_tol
            np.testing.assert_allclose(model.stiffness * (eq.phi[q] - model.phi0), model.torques(eq.phi[q], W[q]),
                                       atol=1e-8 * (model.stiffness.max() * (1 + np.abs(eq.phi[q]).max())))
        else:  # failed: no converged equilibrium, or only unstable ones (issue 14: success means stable)
            assert (not np.isfinite(eq.residual[q]) or eq.residual[q] > prbcas.ChainOptions().residual_tol
                    or (eq.status[q] is prbcas.Status.UNSTABLE and not eq.stable[q]))
