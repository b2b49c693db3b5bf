"""The classic PRB models (prbcas.planar.fit.classic) against their sources' claims and closed-form elastica.

References are independent of prbcas's continuum solver: the Bisshopp–Drucker elliptic integrals
and solve_ivp shooting of tests/references.py, the circular arc of a pure end moment, and the
scalar equilibrium equation of a 1R chain. The tolerances are the published claims where a source
states one (Howell: 0.5% of the deflection on the tip path for Θ <= 64.3°; Su: 2% of L up to
α² = 10 under a vertical force), bounds derived from the model's closed form (Howell under its
load; the 3R chains under a pure moment), or are stated next to the measured value (ψ = 45°).
"""

from __future__ import annotations

import numpy as np
import pytest
from references import bisshopp_drucker, shooting
from scipy.optimize import brentq

import prbcas
from prbcas.planar.chain import chain_functions
from prbcas.planar.fit.classic import CHEN_3R, HOWELL_1R, SU_3R, chen_3r, howell_1r, su_3r

L, EI = 50.0, 17.185  # the V-A catheter; every check below is dimensionless
BEAM = prbcas.Beam(L, EI)
MODELS = {"howell_1r": howell_1r, "su_3r": su_3r, "chen_3r": chen_3r}


def vertical(alpha2):
    return np.array([0.0, alpha2 * EI / L**2, 0.0])


def inclined(alpha2, psi_deg):
    t = np.radians(psi_deg)
    return alpha2 * EI / L**2 * np.array([np.cos(t), np.sin(t), 0.0])


def continuation(model, wrenches):
    """Chain equilibria along a load path, each from the previous one (the loaded branch)."""
    phi, out = model.phi0.copy(), []
    for w in wrenches:
        eq = model.equilibrium(w, guess=phi)
        assert eq.success, f"chain equilibrium failed at w = {w}"
        phi = eq.phi
        out.append(eq)
    return out


def is_stable(model, phi, w):
    h = np.asarray(chain_functions(model.dof)["residual_jacobian"](phi, w, model.parameters))
    return np.linalg.eigvalsh(0.5 * (h + h.T)).min() > 0


# -- the API boundary --------------------------------------------------------------------------------
@pytest.mark.parametrize("name", MODELS)
@pytest.mark.parametrize(
    "beam, words",
    [(prbcas.Beam.ctr_inner_tube(), "straight beams only"),
     (prbcas.Beam(50.0, EI, "1/(100 + s)"), "straight beams only"),
     (prbcas.Beam.variable_stiffness_catheter(), "uniform EI only")],
)
def test_refuses_curved_or_nonuniform_beams(name, beam, words):
    with pytest.raises(ValueError, match=words):
        MODELS[name](beam)


@pytest.mark.parametrize("name", MODELS)
def test_refuses_a_non_beam(name):
    with pytest.raises(ValueError, match="must be a prbcas.Beam"):
        MODELS[name](50.0)


def test_uniform_ei_given_as_expression_is_accepted():
    assert np.allclose(su_3r(prbcas.Beam(L, f"{EI!r} + 0*s")).stiffness, su_3r(BEAM).stiffness, rtol=1e-12)


# -- the published layout -----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "model, gammas, kbar",
    [(howell_1r(BEAM), (1 - HOWELL_1R["gamma"], HOWELL_1R["gamma"]), (HOWELL_1R["gamma"] * HOWELL_1R["K_theta"],)),
     (su_3r(BEAM), SU_3R["gamma"], SU_3R["k"]),
     (chen_3r(BEAM), np.array(CHEN_3R["gamma"]) / sum(CHEN_3R["gamma"]), CHEN_3R["k"])],
)
def test_joints_sit_at_the_published_fractions_of_L(model, gammas, kbar):
    xy = model.joints(np.zeros(model.dof))
    np.testing.assert_allclose(xy[:, 0], L * np.concatenate([[0.0], np.cumsum(gammas)]), atol=1e-12)
    np.testing.assert_allclose(xy[:, 1], 0.0, atol=1e-15)
    np.testing.assert_allclose(model.stiffness, np.asarray(kbar) * EI / L, rtol=1e-12)
    assert model.total_length == pytest.approx(L, rel=1e-12)


def test_chen_gammas_as_quoted_sum_to_0999_and_are_normalised():
    assert sum(CHEN_3R["gamma"]) == pytest.approx(0.999, abs=1e-12)
    m = chen_3r(BEAM)
    np.testing.assert_allclose(m.lengths / m.lengths[0], np.array(CHEN_3R["gamma"][1:]) / 0.35, rtol=1e-12)


# -- Howell's 1R model --------------------------------------------------------------------------------
def test_howell_tip_path_within_half_percent_of_deflection_up_to_64_3_deg():
    """Howell & Midha (1995): with γ = 0.8517 the pseudo-rigid link's tip follows the beam's tip
    path within 0.5% of the tip deflection for Θ <= 64.3°. Θ is the angle of the beam tip seen from
    the pivot; the chain placed at that Θ must reach the elliptic-integral tip."""
    m = howell_1r(BEAM)
    l0 = m.base_length
    worst, n_checked = 0.0, 0
    for a2 in np.linspace(0.05, 7.2, 60):
        _, x, y = bisshopp_drucker(a2)
        tip = np.array([x, y]) * L
        theta = np.arctan2(tip[1], tip[0] - l0)
        if np.degrees(theta) > 64.3:
            continue
        err = np.linalg.norm(m.tip(np.array([theta]))[:2] - tip) / np.hypot(L - tip[0], tip[1])
        worst, n_checked = max(worst, err), n_checked + 1
    assert n_checked > 50
    assert worst <= 0.005, f"largest relative path error {100 * worst:.3f}%"
    # ... and the range matters: at Θ ≈ 70° (α² = 10) the path error exceeds 1% of the deflection.
    _, x, y = bisshopp_drucker(10.0)
    tip = np.array([x, y]) * L
    theta = np.arctan2(tip[1], tip[0] - l0)
    assert np.linalg.norm(m.tip(np.array([theta]))[:2] - tip) / np.hypot(L - tip[0], tip[1]) > 0.01


@pytest.mark.parametrize("rounded", [False, True])
def test_howell_equilibrium_solves_the_1r_closed_form(rounded):
    """A 1R chain under a vertical force P: K_Θ·Θ = α²·cos Θ (Howell's F_t L²/EI = K_Θ Θ) — this
    checks the stiffness convention K = γ K_Θ EI/L and the rigid base segment of the chain."""
    m = howell_1r(BEAM, rounded=rounded)
    g, K = (0.85, 2.65) if rounded else (0.8517, 2.67617)
    for a2, eq in zip((0.5, 2.0, 5.0, 10.0), continuation(m, [vertical(a) for a in (0.5, 2.0, 5.0, 10.0)])):
        theta = brentq(lambda t, a=a2: K * t - a * np.cos(t), 0.0, np.pi / 2, xtol=1e-15)
        assert eq.phi[0] == pytest.approx(theta, abs=1e-10)
        np.testing.assert_allclose(eq.tip[:2], L * np.array([1 - g + g * np.cos(theta), g * np.sin(theta)]),
                                   atol=1e-9 * L)


def test_howell_load_deflection_within_the_bound_its_constant_stiffness_implies():
    """Under the load itself the 1R tip is off by the path error plus the error of a constant K_Θ.

    Bound, per load (derived, not measured): let Θ_e be the angle of the exact (Bisshopp–Drucker)
    tip seen from the pivot and K_e = α² cos Θ_e / Θ_e the stiffness coefficient that would put the
    link on that ray. The model solves g(Θ) = K_Θ Θ − α² cos Θ = 0, and g(Θ_e) = (K_Θ − K_e)·Θ_e;
    since g′ = K_Θ + α² sin Θ >= K_Θ on [0, π/2], |Θ_m − Θ_e| <= |K_Θ − K_e|·Θ_e / K_Θ. A chord is
    no longer than its arc, so |p_m − p_e| <= | |p_e − pivot| − γL | + γL·|Θ_m − Θ_e|.
    Checked for Θ <= 58.5° (Howell's range for K_Θ); the bound grows from 0.15% of L at α² = 0.1
    to about 2.3% at 58.5°. (The exact solution at α² = 0 gives Θ = 0 and the bound 0.)"""
    m = howell_1r(BEAM)
    g, K = HOWELL_1R["gamma"], HOWELL_1R["K_theta"]
    pivot = np.array([(1 - g) * L, 0.0])
    a2s = np.linspace(0.1, 5.2, 40)
    checked = 0
    for a2, eq in zip(a2s, continuation(m, [vertical(a) for a in a2s])):
        if np.degrees(eq.phi[0]) > 58.5:
            break
        _, x, y = bisshopp_drucker(a2)
        p_e = np.array([x, y]) * L
        theta_e = np.arctan2(*(p_e - pivot)[::-1])
        K_e = a2 * np.cos(theta_e) / theta_e
        bound = abs(np.linalg.norm(p_e - pivot) - g * L) + g * L * abs(K - K_e) * theta_e / K
        assert np.linalg.norm(eq.tip[:2] - p_e) <= bound * (1 + 1e-9) + 1e-12 * L, a2
        checked += 1
    assert checked > 30


# -- the 3R models ------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["su_3r", "chen_3r"])
def test_3r_vertical_force_tip_within_2_percent_of_L_up_to_alpha2_10(name):
    """Su (2009): the 3R tip stays within about 2% of L of the exact tip up to α² = 10 (measured:
    Su 1.91%, Chen 1.44%). Every equilibrium on the path must also be stable."""
    m = MODELS[name](BEAM)
    a2s = np.linspace(0.1, 10.0, 34)
    worst = 0.0
    for a2, eq in zip(a2s, continuation(m, [vertical(a) for a in a2s])):
        _, x, y = bisshopp_drucker(a2)
        worst = max(worst, np.hypot(eq.tip[0] / L - x, eq.tip[1] / L - y))
        assert is_stable(m, eq.phi, vertical(a2))
    assert worst <= 0.02, f"{name}: largest tip error {100 * worst:.3f}% of L"


def test_the_other_stiffness_reading_fails_the_2_percent_check():
    """k_i = k̄_i EI/(γ_i L) (per-segment length) would be ~3.4 times too stiff: the vertical-force
    check above then fails by far, so that check does tell the two conventions apart."""
    su = su_3r(BEAM)
    wrong = prbcas.PRBModel(su.lengths, su.stiffness * L / su.lengths, su.phi0, base_length=su.base_length)
    eq = wrong.equilibrium(vertical(5.0))
    _, x, y = bisshopp_drucker(5.0)
    assert np.hypot(eq.tip[0] / L - x, eq.tip[1] / L - y) > 0.10


@pytest.mark.parametrize("name", ["su_3r", "chen_3r"])
def test_3r_pure_moment_matches_its_closed_form_and_its_distance_to_the_arc(name):
    """Under a pure end moment M the chain is linear: φ_i = M/k_i = β/k̄_i (β = ML/EI), so its tip is
    the closed form p = (γ0 L + Σ γ_i L cos θ_i, Σ γ_i L sin θ_i) with θ_i = β Σ_{j<=i} 1/k̄_j, computed
    here from the published γ, k̄ alone. The equilibrium must match it to round-off; its distance to
    the circular arc of the elastica is then a property of the published model, shown by the same
    closed form (not a tolerance): θ̂ = β Σ 1/k̄ is within |Σ 1/k̄ − 1| of β."""
    m = MODELS[name](BEAM)
    src = SU_3R if name == "su_3r" else CHEN_3R
    gam = np.asarray(src["gamma"], dtype=float) / sum(src["gamma"])
    kbar = np.asarray(src["k"], dtype=float)
    for beta in np.linspace(0.1, 2.0, 12):
        eq = m.equilibrium(np.array([0.0, 0.0, beta * EI / L]))
        theta = beta * np.cumsum(1 / kbar)
        closed = L * np.array([gam[0] + np.sum(gam[1:] * np.cos(theta)), np.sum(gam[1:] * np.sin(theta)), theta[-1]])
        np.testing.assert_allclose(eq.tip[:2], closed[:2], atol=1e-10 * L)
        assert eq.tip[2] == pytest.approx(theta[-1], rel=1e-10)
        assert abs(eq.tip[2] - beta) == pytest.approx(beta * abs(np.sum(1 / kbar) - 1), rel=1e-8)


@pytest.mark.parametrize("name", ["su_3r", "chen_3r"])
def test_3r_tension_dominated_force_within_1_percent_of_L(name):
    """ψ = 45° (force pulling away from the clamp), α² up to 10, against solve_ivp shooting:
    measured Su 0.58%, Chen 0.78% of L; bound 1%."""
    m = MODELS[name](BEAM)
    a2s = np.linspace(1.0, 10.0, 6)
    for a2, eq in zip(a2s, continuation(m, [inclined(a, 45.0) for a in a2s])):
        ref = shooting(L, lambda s: EI, lambda s: 0.0, inclined(a2, 45.0))[-1]
        assert np.linalg.norm(eq.tip[:2] - ref[:2]) <= 0.01 * L


# -- use with the rest of prbcas ----------------------------------------------------------------------
def test_evaluate_accepts_classic_models_and_matches_direct_equilibria():
    """prbcas.evaluate (continuum IK guess, rigid base segment on the x axis) must find the same
    chain equilibria as load continuation, and the continuum tips must be Bisshopp–Drucker's."""
    a2s = np.array([1.0, 4.0, 8.0])
    loads = prbcas.LoadSet(np.array([vertical(a) for a in a2s]))
    sol = prbcas.solve_beams(BEAM, loads)
    for name, make in MODELS.items():
        m = make(BEAM)
        ev = prbcas.evaluate(m, BEAM, solution=sol, details=True)
        assert ev["n_used"] == len(a2s), name
        direct = np.array([eq.tip for eq in continuation(m, loads.wrenches)])
        np.testing.assert_allclose(ev["per_load"]["prb_tip"], direct, atol=1e-9 * L)
        ref = np.array([bisshopp_drucker(a)[1:] for a in a2s]) * L
        np.testing.assert_allclose(sol.tips[:, :2], ref, atol=1e-6 * L)
        e_x = 100 * np.mean(np.abs(ref[:, 0] - direct[:, 0])) / L
        assert ev["e_x"] == pytest.approx(e_x, rel=1e-4, abs=1e-9)


def test_serialised_classic_model_keeps_its_rigid_base():
    m = su_3r(BEAM)
    back = prbcas.PRBModel.from_dict(m.to_dict())
    assert back.base_length == m.base_length
    np.testing.assert_allclose(back.equilibrium(vertical(3.0)).tip, m.equilibrium(vertical(3.0)).tip, atol=1e-12)


def test_equilibrium_without_guess_finds_the_stable_branch():
    m = su_3r(BEAM)
    w = inclined(10.0, 135.0)
    eq = m.equilibrium(w)
    assert is_stable(m, eq.phi, w)
