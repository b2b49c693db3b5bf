"""The PRB chain and Algorithm 2 (issue 3)."""

import numpy as np
import pytest

import prbcas


def _model(n=4, seed=0, base=0.0):
    rng = np.random.default_rng(seed)
    return prbcas.PRBModel(rng.uniform(1, 3, n), rng.uniform(0.5, 2, n), rng.uniform(-0.4, 0.4, n),
                           tip_offset=0.1, base_length=base)


@pytest.mark.parametrize("n,base", [(1, 0.0), (3, 0.0), (7, 0.0), (3, 1.5)])
def test_jacobian_matches_central_differences(n, base):
    model = _model(n, seed=n, base=base)
    rng = np.random.default_rng(1)
    phi = rng.uniform(-1, 1, n)
    J = model.jacobian(phi)
    h = 1e-6
    fd = np.column_stack([(model.tip(phi + h * e) - model.tip(phi - h * e)) / (2 * h) for e in np.eye(n)])
    assert J.shape == (3, n)
    assert np.abs(J - fd).max() < 1e-7
    batch = model.jacobian(np.vstack([phi, phi]))
    assert batch.shape == (2, 3, n) and np.abs(batch[1] - J).max() == 0


def test_tip_is_eq6():
    model = _model(3, base=0.7)
    phi = np.array([0.2, -0.1, 0.3])
    th = np.cumsum(phi)
    x = 0.7 + (model.lengths * np.cos(th)).sum()
    y = (model.lengths * np.sin(th)).sum()
    assert np.allclose(model.tip(phi), [x, y, th[-1] + 0.1], atol=1e-14)
    pts = model.joints(phi)
    assert pts.shape == (5, 2) and np.allclose(pts[-1], [x, y]) and np.allclose(pts[1], [0.7, 0])


def test_equilibrium_satisfies_statics_and_zero_wrench_gives_phi0():
    model = _model(5)
    W = np.array([[0.3, -0.2, 0.1], [0.0, 0.5, -0.3], [0, 0, 0]])
    eq = model.equilibrium(W)
    assert eq.success.all()
    for q in range(3):
        J = model.jacobian(eq.phi[q])
        r = model.stiffness * (eq.phi[q] - model.phi0) - J.T @ W[q]
        assert np.abs(r).max() < 1e-10
    assert np.abs(eq.phi[2] - model.phi0).max() < 1e-14
    single = model.equilibrium(W[0])
    assert single.success and np.allclose(single.phi, eq.phi[0], atol=1e-13)


def test_wrench_estimate_inverts_the_statics():
    model = _model(3)
    w = np.array([0.2, -0.1, 0.05])
    phi = model.equilibrium(w).phi
    assert np.allclose(model.estimate_wrench(phi), w, atol=1e-10)
    model5 = _model(5)
    phi5 = model5.equilibrium(w).phi
    assert np.allclose(model5.estimate_wrench(phi5), w, atol=1e-10)  # consistent over-determined system


def test_cartesian_stiffness_matches_finite_differences_of_equilibrium():
    model = _model(4)
    w = np.array([0.1, 0.2, 0.05])
    phi = model.equilibrium(w).phi
    C = model.cartesian_compliance(phi, w)
    h = 1e-6
    fd = np.column_stack([(model.equilibrium(w + h * e).tip - model.equilibrium(w - h * e).tip) / (2 * h)
                          for e in np.eye(3)])
    assert np.abs(C - fd).max() < 1e-6 * np.abs(C).max()
    K = model.cartesian_stiffness(phi, w)
    assert np.allclose(K @ C, np.eye(3), atol=1e-9)
    with pytest.raises(ValueError, match="singular"):
        _model(2).cartesian_stiffness(np.zeros(2))


def test_roundtrip_dict():
    model = _model(6, base=0.3)
    clone = prbcas.PRBModel.from_dict(model.to_dict())
    phi = np.linspace(-0.3, 0.3, 6)
    assert np.array_equal(clone.tip(phi), model.tip(phi))
    assert np.array_equal(clone.parameters, model.parameters)


@pytest.mark.parametrize("n", [1, 3, 10])
def test_eq14_pure_moments_uniform_straight_beam(n):
    S, EI = 50.0, 17.185
    beam = prbcas.Beam(S, EI)
    loads = prbcas.LoadSet.grid(m=(-0.25, 0.25, 6))
    model = prbcas.fit_prb(beam, loads, n)
    l = S / n
    expected = np.full(n, EI / l)
    expected[0] = 2 * EI / l
    assert np.abs(model.stiffness / expected - 1).max() < 1e-6
    assert np.allclose(model.phi0, 0, atol=1e-14) and abs(model.tip_offset) < 1e-14


def test_fit_many_dofs_from_one_solve_and_solution_reuse(monkeypatch):
    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(f=(0, 0.0075, 3), psi=(0, 2 * np.pi, 5), m=(0, 0.2, 3))
    sol = prbcas.solve_beams(beam, loads)
    from prbcas.planar import solve as continuum

    def no_solve(*a, **k):
        raise AssertionError("fit_prb must reuse the given solution")

    monkeypatch.setattr(continuum, "solve_beams", no_solve)
    models = prbcas.fit_prb(beam, dof=[3, 4, 10], solution=sol)
    assert [m.dof for m in models] == [3, 4, 10]
    single = prbcas.fit_prb(beam, dof=4, solution=sol)
    assert np.array_equal(single.stiffness, models[1].stiffness)
    # the no-load chain lies on the continuum and reproduces its unloaded tip pose
    for m in models:
        assert np.abs(m.tip(m.phi0)[2] - sol.unloaded.tip[2]) < 1e-12
        eq0 = m.equilibrium([0, 0, 0])
        assert np.abs(eq0.phi - m.phi0).max() < 1e-14


def test_fit_matches_table_iv_within_two_percent():
    """Table IV (CTR inner tube, 6820 loads): k1 and k2 within 2% of every entry the paper gives."""
    paper = {3: (0.0205, 0.0099), 4: (0.0271, 0.0132), 10: (0.0666, 0.0329), 15: (0.0995, 0.0493),
             20: (0.1323, 0.0658)}  # N·m/rad, Molaei et al. Table IV: targets, not library constants
    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(f=(0, 0.0075, 11), psi=(0, 2 * np.pi, 31), m=(0, 0.2, 20))
    assert len(loads) == 6820
    models = prbcas.fit_prb(beam, loads, dof=list(paper))
    for m in models:
        k = m.stiffness / 1000.0
        k1, k2 = paper[m.dof]
        print(m.dof, k[:2], (k1, k2))
        assert k[0] == pytest.approx(k1, rel=0.02)
        assert np.all(np.abs(k[1:] / k2 - 1) < 0.02)


def test_user_defined_members_fit_and_evaluate():
    tapered = prbcas.Beam(40.0, "50*(1 - 0.6*s/40)")
    s_shaped = prbcas.Beam(30.0, 20.0, "0.06*sin(2*pi*s/30)")
    for beam in (tapered, s_shaped):
        loads = prbcas.LoadSet.grid(fx=(-0.01, 0.01, 3), fy=(-0.01, 0.01, 3), m=(-0.1, 0.1, 3))
        model = prbcas.fit_prb(beam, loads, 6)
        assert (model.stiffness > 0).all()
        err = prbcas.evaluate(model, beam, loads)
        assert err["n_used"] == len(loads)
        for key in ("e_x", "e_y", "e_theta", "e_fx", "e_fy", "e_m"):
            assert np.isfinite(err[key]) and err[key] >= 0
        assert err["e_x"] < 1.0 and err["e_y"] < 1.0


def test_more_dofs_reduce_position_error():
    beam = prbcas.Beam.ctr_inner_tube()
    loads = prbcas.LoadSet.polar(f=(0, 0.0075, 3), psi=(0, 2 * np.pi, 7), m=(0, 0.2, 3))
    sol = prbcas.solve_beams(beam, loads)
    errs = [prbcas.evaluate(m, beam, solution=sol)["e_x"] for m in prbcas.fit_prb(beam, dof=[3, 10, 20], solution=sol)]
    assert errs[0] > errs[1] > errs[2]


def test_bad_fit_input():
    beam = prbcas.Beam(10.0, 2.0)
    loads = prbcas.LoadSet.grid(m=(0.1, 0.2, 2))
    with pytest.raises(ValueError, match="dof"):
        prbcas.fit_prb(beam, loads, 0)
    with pytest.raises(ValueError, match="dof"):
        prbcas.fit_prb(beam, loads, 2.5)
    with pytest.raises(ValueError, match="entries"):
        prbcas.fit_prb(beam, loads, 3, lengths=[5, 5])
    with pytest.raises(ValueError, match="positive"):
        prbcas.fit_prb(beam, loads, 2, lengths=[12, -2])
    with pytest.raises(ValueError, match="sum"):
        prbcas.fit_prb(beam, loads, 2, lengths=[4, 4])
    with pytest.raises(ValueError, match="N×3"):
        prbcas.fit_prb(beam, prbcas.LoadSet(np.zeros((0, 3))), 2)
    with pytest.raises(ValueError, match="another beam"):
        prbcas.fit_prb(prbcas.Beam(10.0, 2.0), dof=2, solution=prbcas.solve_beams(beam, loads))


def test_failed_loads_are_left_out_and_counted(monkeypatch):
    from prbcas.planar import solvers

    beam = prbcas.Beam(10.0, 2.0)
    loads = prbcas.LoadSet.grid(m=(0.1, 0.4, 4))
    real = solvers.Solvers.accepted
    monkeypatch.setattr(solvers.Solvers, "accepted",
                        lambda self, Z, W, r: real(self, Z, W, r) & ~(np.atleast_2d(W)[:, 2] > 0.35))
    sol = prbcas.solve_beams(beam, loads)
    assert sol.n_failed == 1
    model = prbcas.fit_prb(beam, dof=3, solution=sol)
    assert model.info["n_failed"] == 1 and model.info["n_loads"] == 3
    assert np.isfinite(model.stiffness).all()
    monkeypatch.setattr(solvers.Solvers, "accepted",
                        lambda self, Z, W, r: real(self, Z, W, r) & np.all(np.atleast_2d(W) == 0, axis=1))
    with pytest.raises(ValueError, match="all 4 continuum solves failed"):
        prbcas.fit_prb(beam, loads, 3)


@pytest.mark.parametrize("n", [1, 2, 3, 6, 15])
def test_stability_pivots_agree_with_eigenvalues(n):
    """The O(n²) LDL-pivot test of ∇²V (prbcas.planar.chain.symbolic) against NumPy's eigenvalues of the AD Hessian."""
    from prbcas.planar.chain import chain_functions, equilibrium

    rng = np.random.default_rng(n)
    seen = set()
    for _ in range(150):
        model = prbcas.PRBModel(rng.uniform(0.5, 3, n), rng.uniform(0.1, 2, n), rng.uniform(-1, 1, n), 0.1,
                                base_length=float(rng.choice([0.0, 1.0])))
        phi, w = rng.uniform(-2, 2, n), rng.normal(0, 1.5, 3)
        A = np.asarray(chain_functions(n)["residual_jacobian"](phi, w, model.parameters))
        lam = np.linalg.eigvalsh(0.5 * (A + A.T))[0]
        if abs(lam) < 1e-8:
            continue
        stable = bool(equilibrium.stable(model, phi[None], w[None])[0])
        assert stable == (lam > 0), (lam, stable)
        seen.add(stable)
    assert seen == {True, False}  # both cases were exercised


# -- issue 14: load sets, chord angles, fit quality -------------------------------------------------
def test_polar_grid_repeats_and_unique():
    """V-B's grid: f = 0 repeats at every ψ, ψ = 2π repeats ψ = 0; distinct = 20 + 10·30·20 = 6020."""
    paper = prbcas.LoadSet.polar(f=(0, 0.0075, 11), psi=(0, 2 * np.pi, 31), m=(0, 0.2, 20))
    assert len(paper) == 11 * 31 * 20 == 6820
    distinct = paper.unique()
    assert len(distinct) == 20 * 1 + 10 * 30 * 20
    from scipy.spatial import cKDTree

    scale = paper.max_abs
    tree = cKDTree(distinct.wrenches / scale)
    # every load of the grid is one of the distinct ones, and no two distinct ones coincide
    assert tree.query(paper.wrenches / scale, p=np.inf)[0].max() < 1e-12
    assert tree.query(distinct.wrenches / scale, k=2, p=np.inf)[0][:, 1].min() > 1e-3
    # endpoint=False leaves ψ = 2π out: 11·30·20 loads, of which only the f = 0 ones repeat
    open_grid = prbcas.LoadSet.polar(f=(0, 0.0075, 11), psi=(0, 2 * np.pi, 30), m=(0, 0.2, 20), endpoint=False)
    psi = np.unique(np.round(np.arctan2(open_grid.wrenches[:, 1], open_grid.wrenches[:, 0]) % (2 * np.pi), 12))
    assert len(open_grid) == 6600 and len(open_grid.unique()) == 6020
    assert np.allclose(psi[psi > 0], np.arange(1, 30) * 2 * np.pi / 30, atol=1e-12)
    with pytest.raises(ValueError, match="rtol"):
        paper.unique(rtol=0.0)


def test_polar_refuses_degrees():
    with pytest.raises(ValueError, match="radians"):
        prbcas.LoadSet.polar(f=(0, 1, 2), psi=(0, 360, 25))
    with pytest.raises(ValueError, match="radians"):
        prbcas.LoadSet.polar(f=1.0, psi=156.0)
    assert len(prbcas.LoadSet.polar(f=1.0, psi=(-np.pi, np.pi, 5))) == 5  # a full turn, not more
    from prbcas.io.config import ConfigError, parse_config

    data = {"beam": {"length": 10.0, "EI": 2.0}, "loads": {"kind": "polar", "f": [0.0, 1.0, 2], "psi": [0, 360, 25]}}
    with pytest.raises(ConfigError, match="radians"):
        parse_config(data)


def test_chord_angles_follow_the_tangent_beyond_pi_per_segment():
    """A circular arc turning 10 rad over 3 equal segments: φ = (θ/6, θ/3, θ/3) in closed form.

    Each chord turns 10/3 rad > π from the previous one, which chord-to-chord unwrapping cannot follow.
    """
    from prbcas.planar.fit.joints import inverse_kinematics

    S, turn = 50.0, 10.0
    r = S / turn
    s = np.linspace(0, S, 4)
    shape = np.column_stack([r * np.sin(s / r), r * (1 - np.cos(s / r)), s / r])
    assert np.allclose(inverse_kinematics(shape), [turn / 6, turn / 3, turn / 3], atol=1e-12)


def test_fit_under_moments_turning_ten_radians():
    """The 50 mm wire (EI = 300 N·mm²) under m up to 60 N·mm (tip rotation 10 rad), 3 DoF: pure moments
    bend it into arcs, so Eq. (14) gives exactly k1 = 2EI/l, k2 = k3 = EI/l = 18 N·mm/rad (Eq. 14 on arcs)."""
    beam = prbcas.Beam(50.0, 300.0)
    loads = prbcas.LoadSet.grid(m=(0, 60, 13))
    sol = prbcas.solve_beams(beam, loads)
    assert abs(sol.tips[-1, 2] - 10.0) < 1e-9
    model = prbcas.fit_prb(beam, dof=3, solution=sol)
    l = 50.0 / 3
    assert np.allclose(model.stiffness, [600 / l, 300 / l, 300 / l], rtol=1e-6)
    assert max(model.info["relative_residual"]) < 1e-6 and "fit_warning" not in model.info


def test_poor_fit_warns_and_says_so_in_the_json(tmp_path):
    """Moments to 120 N·mm coil each of 3 segments by 6.7 rad, more than a full turn: no chord follows
    it. The fit warns and records it; 6 DoF (3.3 rad a segment) represents the member exactly."""
    from prbcas.planar.fit import FitWarning
    from prbcas.planar.fit.errors import POOR_FIT_RESIDUAL

    beam = prbcas.Beam(50.0, 300.0)
    sol = prbcas.solve_beams(beam, prbcas.LoadSet.grid(m=(0, 120, 13)))
    with pytest.warns(FitWarning, match="more DoF or a narrower load range"):
        poor = prbcas.fit_prb(beam, dof=3, solution=sol)
    assert max(poor.info["relative_residual"]) > POOR_FIT_RESIDUAL
    back = prbcas.read_model(prbcas.write_model(poor, tmp_path / "poor.json"))
    assert back.info["fit_warning"] == poor.info["fit_warning"]
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", FitWarning)
        good = prbcas.fit_prb(beam, dof=6, solution=sol)
    assert np.allclose(good.stiffness[1:], 300 / (50 / 6), rtol=1e-6)


def test_fit_failures_raise_fit_error():
    from prbcas.planar.fit import FitError
    from prbcas.planar.fit.decoupled import eq14_stiffness

    beam = prbcas.Beam(10.0, 2.0)
    with pytest.raises(FitError, match="never deflect"):  # axial tension bends nothing
        prbcas.fit_prb(beam, prbcas.LoadSet.grid(fx=(0.1, 0.5, 3)), 3)
    tau = np.array([[1.0, -1.0, 2.0], [2.0, -1.5, 1.0]])
    dphi = np.array([[0.1, 0.1, 0.2], [0.2, 0.1, 0.1]])
    with pytest.raises(FitError, match=r"joints \[2\].*more DoF") as info:
        eq14_stiffness(tau, dphi)
    assert isinstance(info.value, ValueError)
    assert np.allclose(eq14_stiffness(tau[:, [0, 2]], dphi[:, [0, 2]]), [10.0, 10.0])
    noise = dphi.copy()
    noise[:, 1] = [3e-15, -2e-15]  # round-off, not a deflection: Σ τΔφ / ΣΔφ² would be a meaningless number
    with pytest.raises(FitError, match=r"joints \[2\] never deflect"):
        eq14_stiffness(np.abs(tau), noise)


def test_cli_reports_a_fit_failure_with_exit_1(tmp_path, capsys):
    from prbcas import cli

    config = tmp_path / "tension.toml"
    config.write_text('[beam]\nlength = 10.0\nEI = 2.0\n[loads]\nkind = "grid"\nfx = [0.1, 0.5, 3]\n'
                      '[prb]\ndof = 3\n[mesh]\nintervals = 4\ndegree = 3\n')
    assert cli.main(["fit", str(config), "--out", str(tmp_path), "-q"]) == 1
    err = capsys.readouterr().err
    assert "the fit failed" in err and "never deflect" in err and not list(tmp_path.glob("*.json"))


def test_cli_prints_a_poor_fit_warning_and_writes_it(tmp_path, capsys):
    from prbcas import cli

    config = tmp_path / "wire.toml"
    config.write_text('[beam]\nlength = 50.0\nEI = 300.0\n[loads]\nkind = "grid"\nm = [0.0, 120.0, 13]\n'
                      '[prb]\ndof = [3, 6]\n')
    assert cli.main(["fit", str(config), "--out", str(tmp_path), "-q"]) == 0  # models written: not a failure
    err = capsys.readouterr().err
    assert err.count("prbcas: warning:") == 1 and "3-DoF fit represents the member poorly" in err
    import json

    assert "fit_warning" in json.loads((tmp_path / "prb_n3.json").read_text())["info"]
    assert "fit_warning" not in json.loads((tmp_path / "prb_n6.json").read_text())["info"]
