"""Algorithm 1 (prbcas.planar.fit.coupled): convergence, the reduced against the full formulation, the
structured Hessian against CasADi's own, objectives against independent NumPy evaluations."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest
from paths import STUDIES

import prbcas
from prbcas.planar.fit.coupled import fit_prb_coupled, objectives
from prbcas.planar.fit.coupled_nlp import CoupledNLP
from prbcas.planar.fit.joints import inverse_kinematics


@pytest.fixture(scope="module")
def ctr():
    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(f=(0, 0.0075, 3), psi=(0, 2 * np.pi, 5), m=(0, 0.2, 2))
    return beam, prbcas.solve_beams(beam, loads)


@pytest.fixture(scope="module")
def ctr100():
    """CTR tube, 100 loads drawn (seeded) from the V-B grid, as in studies/alg1_vs_alg2.py."""
    beam = prbcas.Beam.ctr_inner_tube()
    grid = prbcas.LoadSet.polar(f=(0, 0.0075, 11), psi=(0, 2 * np.pi, 31), m=(0, 0.2, 20))
    idx = np.sort(np.random.default_rng(0).choice(len(grid), 100, replace=False))
    return beam, prbcas.solve_beams(beam, grid.subset(idx))


@pytest.fixture(scope="module")
def ctr_fit(ctr):
    beam, sol = ctr
    return fit_prb_coupled(beam, dof=3, solution=sol, full_output=True)


def test_converges_and_reports_its_outcome(ctr_fit):
    model, out = ctr_fit
    info = model.info
    assert info["converged"] is True and info["return_status"] == "Solve_Succeeded"
    assert info["status"] == prbcas.Status.SUCCESS.value
    assert info["kkt_error"] <= 1e-8  # IPOPT's tol, which convergence means it met
    assert 0 < info["iterations"] < 3000
    assert info["n_unknowns"] == 3 * info["n_loads"] + 2 * 3
    assert info["wall_time_s"] > 0
    assert out["phi"].shape == (info["n_loads"], 3)
    for key in ("objective", "kkt_error", "wall_time_s", "E_f", "E_x"):
        assert type(info[key]) is float, key


@pytest.mark.parametrize("hessian", ["exact", "gauss-newton"])
def test_converges_on_ctr_n5_from_the_unloaded_start(ctr100, hessian):
    """The case where the full formulation ends in Infeasible_Problem_Detected (issue 13)."""
    beam, sol = ctr100
    model = fit_prb_coupled(beam, dof=5, solution=sol, start="unloaded", hessian=hessian)
    assert model.info["converged"], (model.info["return_status"], model.info["kkt_error"])
    # a converged fit is no worse on Eq. (8) than the point it started from
    assert model.info["objective"] < model.info["objective_start"]
    # and fits the tips far better than Algorithm 2 does (Algorithm 2's E_x* at its own IK is ~6e-6)
    assert model.info["E_x_scaled"] < 1e-8


def test_no_load_chain_is_chords_of_the_centreline(ctr, ctr_fit):
    beam, sol = ctr
    model, _ = ctr_fit
    sigma = np.asarray(model.info["joint_arc_lengths"])
    ends = model.joints(model.phi0)[2:]
    on_curve = sol.unloaded.shape(sigma)[:, :2]  # the continuum's own shape, not the spline
    assert np.abs(ends - on_curve).max() < 1e-8
    assert np.all(np.diff(np.concatenate([[0.0], sigma])) > 0) and sigma[-1] <= beam.length + 1e-12
    chords = np.linalg.norm(np.diff(np.vstack([[0.0, 0.0], on_curve]), axis=0), axis=1)
    assert model.lengths == pytest.approx(chords, rel=1e-10)
    assert model.tip_offset == pytest.approx(sol.unloaded.tip[2] - model.phi0.sum(), abs=1e-12)


def test_reported_objectives_match_numpy(ctr_fit):
    model, out = ctr_fit
    phi, W, tips = out["phi"], out["wrenches"], out["tips"]
    r = model.stiffness * (phi - model.phi0) - model.torques(phi, W)
    assert model.info["E_f"] == pytest.approx((r**2).sum() / len(W), rel=1e-9, abs=1e-18)
    d = tips - model.tip(phi)
    assert model.info["E_x"] == pytest.approx((d**2).sum() / len(W), rel=1e-9, abs=1e-18)


def test_reduced_and_full_formulations_agree(ctr):
    """Both forms of Eq. (8), unregularised, from the same start, on a case where both converge (n = 3).

    The full form runs with its historical absolute tol 1e-10 on the unscaled objective (~2e-10 here),
    which stops it a few percent above the optimum; so the reduced form must reach an objective no
    higher, and the parameters agree to the precision that objective gap allows on this flat optimum
    (a 3 % objective gap of a ~1e-10 least-squares fit moves k by a few 1e-3, stated before running).

    The full form's IPOPT path is chaotic in its input: one-ulp changes of the continuum solutions
    (measured: 2.2e-16 relative on every θ node) change its iteration count from 475 to 2293 and
    sometimes end it in ``Infeasible_Problem_Detected``, while the reduced form converges every time.
    So the full form is run on the solutions and on two one-ulp perturbations of them, and the
    comparison is made with the lowest objective among those that converged (at least one must).
    """
    beam, sol = ctr
    red = fit_prb_coupled(beam, dof=3, solution=sol, regularization=0.0)
    assert red.info["converged"], red.info["return_status"]
    fulls = []
    for seed in range(3):
        flip = np.random.default_rng(seed).choice([-1.0, 1.0], sol.Z.shape)
        perturbed = dataclasses.replace(sol, Z=sol.Z * (1 + (seed > 0) * np.finfo(float).eps * flip))
        fit = fit_prb_coupled(beam, dof=3, solution=perturbed, formulation="full", tol=1e-10)
        if fit.info["converged"]:
            fulls.append(fit)
    assert fulls, "the full formulation converged on none of the three inputs"
    full = min(fulls, key=lambda m: m.info["objective"])
    assert red.info["objective"] <= full.info["objective"] * (1 + 1e-9)
    assert red.info["objective"] >= 0.9 * full.info["objective"]  # the same problem, not a different one
    assert red.stiffness == pytest.approx(full.stiffness, rel=5e-3)
    assert np.asarray(red.info["joint_arc_lengths"]) == pytest.approx(full.info["joint_arc_lengths"], rel=2e-3)
    # the full form's φ0 are free unknowns of a periodic problem: equal modulo 2π (IPOPT may land a turn away)
    assert np.abs(np.angle(np.exp(1j * (red.phi0 - full.phi0)))).max() <= 2e-3


def test_same_inputs_same_bits(ctr):
    beam, sol = ctr
    a = fit_prb_coupled(beam, dof=2, solution=sol, hessian="gauss-newton")
    b = fit_prb_coupled(beam, dof=2, solution=sol, hessian="gauss-newton")
    for attr in ("lengths", "stiffness", "phi0"):
        assert getattr(a, attr).tobytes() == getattr(b, attr).tobytes(), attr
    assert a.info["iterations"] == b.info["iterations"]


def test_decoupled_start_begins_at_algorithm2(ctr):
    """start='decoupled' starts from Algorithm 2's k and IK: its E_f* is Algorithm 2's own residual."""
    beam, sol = ctr
    m2 = prbcas.fit_prb(beam, dof=3, solution=sol)
    s = np.linspace(0.0, beam.length, 4)
    phi = inverse_kinematics(sol.shape(s)[:, :, :2])
    m1 = fit_prb_coupled(beam, dof=3, solution=sol, start="decoupled", max_iter=0, regularization=0.0)
    # the start: the chord chain through Algorithm 2's joints (s_i = i·S/n), Algorithm 2's k and IK
    chords = np.linalg.norm(np.diff(sol.unloaded.shape(s)[:, :2], axis=0), axis=1)
    start = prbcas.PRBModel(chords, m2.stiffness, m2.phi0, m2.tip_offset)
    ref = objectives(start, phi, sol.loads.wrenches, sol.tips, beam.length)
    assert m1.info["objective_start"] == pytest.approx(ref["E_f_scaled"] + ref["E_x_scaled"], rel=1e-8)
    assert chords.sum() < beam.length  # chords of a curved member are shorter than its arcs


@pytest.mark.parametrize("n, hessian", [(1, "exact"), (3, "exact"), (4, "exact"), (3, "gauss-newton")])
def test_structured_hessian_equals_casadi_automatic(ctr, n, hessian):
    beam, sol = ctr
    nlp = CoupledNLP(beam, sol, n, regularization=0.3, hessian=hessian)
    rng = np.random.default_rng(3)
    sigma = np.linspace(0, beam.length, n + 1)[1:] * 0.97
    x = nlp.pack(0.05 * rng.standard_normal((nlp.N, n)), sigma, np.full(n, 1.3 * nlp.k_ref))
    lam_g = rng.standard_normal(nlp.ng)
    Hc = np.array(ca.densify(nlp.hess_lag(x, 0.7, 1.3, lam_g)))
    if hessian == "exact":
        auto = nlp.solver(1e-8, 10, custom_hessian=False).get_function("nlp_hess_l")
        Ha = np.triu(np.array(ca.densify(auto(x, 0.7, 1.3, lam_g))))
    else:  # 2·1.3·JᵀJ of the stacked residuals, from CasADi's Jacobian of the whole residual vector
        Ha = _gauss_newton_reference(nlp, x, 0.7, 1.3)
    assert np.abs(Ha - Hc).max() <= 1e-10 * np.abs(Ha).max()


def _gauss_newton_reference(nlp, x, weight, lam_f):
    from prbcas.planar.fit.coupled_terms import THETA_REF, load_terms

    n, N, nN = nlp.n, nlp.N, nlp.nN
    X = ca.MX.sym("x", nlp.nx)
    phi0, l, offset = nlp.geometry(X[nN:nN + n])
    R, E = load_terms(n).map(N)(ca.reshape(X[:nN], n, N), ca.DM(nlp.W.T), ca.DM(nlp.tips.T), phi0, l,
                                nlp.k_ref * ca.exp(X[nN + n:]), offset, ca.DM([nlp.tau_ref, nlp.S, THETA_REF]))
    res = ca.vertcat(ca.vec(R) / np.sqrt(N * n), np.sqrt(weight) * ca.vec(E) / np.sqrt(3 * N))
    Jr = np.array(ca.Function("jr", [X], [ca.jacobian(res, X)])(x))
    H = 2 * lam_f * Jr.T @ Jr
    # the θ–θ block of the structured GN keeps G's first derivatives only, as Jr does; add the regulariser
    H[nN + n:, nN + n:] += lam_f * 2 * nlp.regularization / n * np.eye(n)
    return np.triu(H)


def test_both_starts_reach_the_flat_optimum(ctr100):
    """With ρ > 0 both starts end on the same flat optimum, to the precision its flatness allows.

    Measured (six inputs: the solutions and five one-ulp perturbations, 2.2e-16 relative on every θ
    node): ρ = 1e-8 does not make the optimum unique. IPOPT ends on one of two neighbouring optima,
    E = 1.033737e-9 (σ1 = 11.314 mm) or 1.033868e-9 (σ1 = 11.285 mm), from either start, as the last
    bits of the input decide; once in six, the unloaded start stops with Error_In_Step_Computation.
    So the test runs three inputs from both starts and asserts what holds: most fits converge, and
    all that do agree within the two optima's spread (objective 1.3e-4, k 4e-4, σ 2.6e-3 relative),
    bounds set at about twice that.
    """
    beam, sol = ctr100
    fits = []
    for seed in range(3):
        flip = np.random.default_rng(seed).choice([-1.0, 1.0], sol.Z.shape)
        data = dataclasses.replace(sol, Z=sol.Z * (1 + (seed > 0) * np.finfo(float).eps * flip))
        for start in ("unloaded", "decoupled"):
            fits.append(fit_prb_coupled(beam, dof=4, solution=data, hessian="gauss-newton", start=start))
    done = [f for f in fits if f.info["converged"]]
    assert len(done) >= 4, [f.info["return_status"] for f in fits]
    best = min(done, key=lambda f: f.info["objective"])
    for f in done:
        assert f.info["objective"] <= best.info["objective"] * (1 + 3e-4)
        assert f.stiffness == pytest.approx(best.stiffness, rel=1e-3)
        assert np.asarray(f.info["joint_arc_lengths"]) == pytest.approx(best.info["joint_arc_lengths"], rel=5e-3)


def test_weight_sequence_trades_off(ctr):
    beam, sol = ctr
    lo, hi = fit_prb_coupled(beam, dof=3, solution=sol, weight=[1e-1, 1e1], hessian="gauss-newton")
    assert lo.info["weight"] == 1e-1 and hi.info["weight"] == 1e1
    assert lo.info["converged"] and hi.info["converged"], (lo.info["return_status"], hi.info["return_status"])
    # a larger price on E_x* cannot give a larger E_x* at both optima (standard weighted-sum argument)
    assert hi.info["E_x_scaled"] <= lo.info["E_x_scaled"] * (1 + 1e-6)
    assert hi.info["E_f_scaled"] >= lo.info["E_f_scaled"] * (1 - 1e-6)


def test_iteration_budget_reports_status(ctr):
    beam, sol = ctr
    model = fit_prb_coupled(beam, dof=3, solution=sol, max_iter=2)
    assert not model.info["converged"]
    assert model.info["status"] == prbcas.Status.MAX_ITERATIONS.value
    assert model.info["iterations"] == 2


@pytest.mark.parametrize("kwargs, word", [({"weight": 0.0}, "weight"), ({"weight": float("nan")}, "weight"),
                                          ({"weight": []}, "weight"), ({"dof": 0}, "dof"),
                                          ({"start": "alg2"}, "start"), ({"hessian": "bfgs"}, "hessian"),
                                          ({"formulation": "x"}, "formulation"),
                                          ({"formulation": "full", "start": "decoupled"}, "full"),
                                          ({"regularization": -1.0}, "regularization"),
                                          ({"max_wall_time": -1.0}, "max_wall_time"),
                                          ({"k_max": 0.0}, "k_max"), ({"max_iter": -1}, "max_iter")])
def test_bad_arguments_raise(ctr, kwargs, word):
    beam, sol = ctr
    args = {"dof": 2, "solution": sol, **kwargs}
    with pytest.raises(ValueError, match=word):
        fit_prb_coupled(beam, **args)


def test_options_object_gives_the_keyword_fit_and_keywords_override_it(ctr):
    """options= and the keyword arguments are two spellings of one fit: the same model bits, with a
    keyword winning over the options' field of its name."""
    from prbcas.planar.fit.coupled_options import CoupledOptions

    beam, sol = ctr
    by_keywords = fit_prb_coupled(beam, dof=2, solution=sol, hessian="gauss-newton", max_iter=40)
    options = CoupledOptions(hessian="gauss-newton", max_iter=40)
    by_options = fit_prb_coupled(beam, dof=2, solution=sol, options=options)
    overridden = fit_prb_coupled(beam, dof=2, solution=sol, options=CoupledOptions(hessian="exact", max_iter=5),
                                 hessian="gauss-newton", max_iter=40)
    for model in (by_options, overridden):
        for attr in ("lengths", "stiffness", "phi0"):
            assert getattr(model, attr).tobytes() == getattr(by_keywords, attr).tobytes(), attr
        assert model.info["hessian"] == "gauss-newton" and model.info["max_iter"] == 40
    assert options.regularization is None and options.rho == 1e-8  # the reduced form's default ρ
    assert CoupledOptions(formulation="full").rho == 0.0


@pytest.mark.parametrize("fields, word", [({"weight": -1.0}, "weight"), ({"start": "alg2"}, "start"),
                                          ({"tol": 0.0}, "tol"), ({"ipopt_options": ["mu_init"]}, "ipopt_options"),
                                          ({"formulation": "full", "hessian": "gauss-newton"}, "full")])
def test_coupled_options_refuse_bad_fields(fields, word):
    from prbcas.planar.fit.coupled_options import CoupledOptions

    with pytest.raises(ValueError, match=word):
        CoupledOptions(**fields)


def test_options_must_be_coupled_options(ctr):
    beam, sol = ctr
    with pytest.raises(ValueError, match="CoupledOptions"):
        fit_prb_coupled(beam, dof=2, solution=sol, options={"hessian": "exact"})


def test_all_zero_loads_raise():
    beam = prbcas.Beam.catheter()
    with pytest.raises(ValueError, match="zero"):
        fit_prb_coupled(beam, prbcas.LoadSet(np.zeros((3, 3))), dof=2)


def test_straight_member_chain_stays_on_axis():
    beam = prbcas.Beam.catheter()
    loads = prbcas.LoadSet.grid(fx=(-0.004, 0.004, 3), fy=(-0.004, 0.004, 3), m=(-0.25, 0.25, 3))
    model = fit_prb_coupled(beam, loads, dof=3)
    assert model.info["converged"], model.info["return_status"]
    assert np.abs(model.phi0).max() < 1e-8
    assert model.info["centreline_violation"] < 1e-8


def _study():
    import importlib.util

    path = STUDIES / "alg1_vs_alg2.py"
    spec = importlib.util.spec_from_file_location("study_alg1_vs_alg2", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_study_quick_tables_are_byte_identical_run_to_run(tmp_path, monkeypatch):
    study = _study()
    texts = []
    for run in ("a", "b"):
        monkeypatch.setenv("PRBCAS_STUDIES_OUT", str(tmp_path / run))
        rows, unreg = study.main(quick=True, progress=False)
        res = tmp_path / run / "results"
        texts.append({p.name: p.read_bytes() for p in sorted(res.glob("alg1_vs_alg2*"))
                      if "timings" not in p.name})
        assert (tmp_path / run / "figures" / "alg1_vs_alg2_errors.png").stat().st_size > 10_000
    assert texts[0] == texts[1] and len(texts[0]) == 6  # main, unregularised, verdict: csv + md
    assert {r["method"] for r in rows} == set(study.METHODS)
    # every method under every protocol, errors from prbcas.evaluate (no study-side Eq. 16)
    for r in rows:
        for key in ("e_x", "e_fx[ik]", "e_fx[tip]", "e_fx[tip tared]"):
            assert isinstance(r[key], float), (r["method"], key)
    # every method on the same loads: N less the union of the methods' failures (none here)
    assert {r["n_common"] for r in rows} == {40}
    assert all(r[k] == 0 for r in rows for k in ("left_out_equilibrium", "left_out_tip", "left_out_tip tared"))
    a2 = next(r for r in rows if r["method"] == "Algorithm 2")
    assert a2["e_fx[tip tared]"] < a2["e_fx[tip]"]  # Algorithm 2's unloaded tip offset, tared away
