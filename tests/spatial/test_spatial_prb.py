"""The spatial PRB chain and the 3D decoupled fit against independent references."""

import numpy as np
import pytest
from paths import CONFIGS, STUDIES
from scipy.optimize import minimize

import prbcas
from prbcas.spatial import Rod, SpatialLoadSet, SpatialPRBModel, evaluate, fit_prb, solve_rods

CTR = Rod.ctr_inner_tube()


def random_model(n=4, seed=1):
    rng = np.random.default_rng(seed)
    return SpatialPRBModel(rng.uniform(4, 9, n), rng.uniform(5, 20, (n, 3)), rng.normal(0, 0.2, (n, 3)),
                           rng.normal(0, 0.1, 3))


def test_jacobian_matches_finite_differences_of_the_tip_pose():
    """Central differences (step 1e-5, error ~1e-10·|J''|) of p̂ and of R̂ (ω̂ = Ṙ Rᵀ)."""
    m = random_model()
    q = m.phi0 + np.random.default_rng(2).normal(0, 0.3, m.phi0.shape)
    J = m.jacobian(q)
    assert J.shape == (6, 12)
    eps = 1e-5
    _, R = m.tip(q)
    Jfd = np.zeros_like(J)
    for j in range(12):
        dq = np.zeros(12)
        dq[j] = eps
        (p1, R1), (p0, R0) = m.tip(q.ravel() + dq), m.tip(q.ravel() - dq)
        Jfd[:3, j] = (p1 - p0) / (2 * eps)
        W = (R1 - R0) / (2 * eps) @ R.T
        Jfd[3:, j] = [W[2, 1], W[0, 2], W[1, 0]]
    assert np.abs(J - Jfd).max() <= 1e-7 * np.abs(J).max()


def test_equilibrium_under_a_force_minimises_the_potential():
    """For a pure tip force the chain has the potential V = ½ΔφᵀKΔφ − F·p̂; SciPy's BFGS on V must
    land on the Newton equilibrium (tolerance from BFGS's gradient tolerance)."""
    m = random_model()
    F = np.array([0.2, -0.3, 0.25])
    eq = m.equilibrium(np.concatenate([F, np.zeros(3)]))
    assert eq.success and eq.stable

    def V(x):
        d = x - m.phi0.ravel()
        return 0.5 * np.dot(m.stiffness.ravel() * d, d) - F @ m.tip(x)[0]

    ref = minimize(V, m.phi0.ravel(), method="BFGS", options={"gtol": 1e-10})
    assert np.abs(ref.x - eq.phi.ravel()).max() <= 1e-6


def test_equilibrium_with_moments_solves_the_statics_and_estimates_its_wrench():
    m = random_model()
    w = np.array([0.1, 0.2, -0.1, 0.5, -0.8, 0.3])
    eq = m.equilibrium(w)
    assert eq.success and eq.residual <= 1e-10
    # τ = Jᵀw must equal K Δφ (independent evaluation through the Jacobian and the torque function)
    assert np.allclose(m.jacobian(eq.phi).T @ w, m.stiffness.ravel() * (eq.phi - m.phi0).ravel(), rtol=0, atol=1e-10)
    assert np.abs(m.estimate_wrench(eq.phi) - w).max() <= 1e-9


def test_one_joint_chain_buckles_at_k_over_l():
    """One joint, straight, axial compression P: the bending tangent stiffness is k − P·l."""
    k, l = 2.0, 10.0
    m = SpatialPRBModel([l], [[k, k, 1.0]], np.zeros((1, 3)))
    below = m.equilibrium([-0.9 * k / l, 0, 0, 0, 0, 0])
    above = m.equilibrium([-1.1 * k / l, 0, 0, 0, 0, 0])
    assert below.success and below.stable
    assert not above.stable


def test_cartesian_compliance_matches_finite_differences_of_equilibria():
    m = random_model()
    w = np.array([0.1, -0.1, 0.05, 0.2, 0.1, -0.2])
    q = m.equilibrium(w).phi
    C = m.cartesian_compliance(q, w)
    h = 1e-6
    for j in range(3):  # force directions: the translational response
        dw = np.zeros(6)
        dw[j] = h
        p1 = m.equilibrium(w + dw, guess=q).tip_position
        p0 = m.equilibrium(w - dw, guess=q).tip_position
        assert np.abs((p1 - p0) / (2 * h) - C[:3, j]).max() <= 1e-5 * np.abs(C[:3, :3]).max()


def test_pure_moments_on_a_uniform_straight_rod_give_the_closed_form_stiffness():
    """Pure moments bend a uniform straight rod into arcs and twist it uniformly; chords of an arc
    are parallel to its mid-segment tangent, so Eq. (14) gives k_1 = 2·EI/l and k_i = EI/l per
    axis (prbcas.spatial.member conventions), with GJ for the twist, exactly."""
    EI1, EI2, GJ, S, n = 80.0, 60.0, 50.0, 30.0, 4
    rod = Rod(S, (EI1, EI2), GJ)
    mags = [-0.3, -0.1, 0.1, 0.3]
    loads = SpatialLoadSet(np.array([[0, 0, 0, a * (i == 0), a * (i == 1), a * (i == 2)]
                                     for i in range(3) for a in mags], dtype=float))
    model = fit_prb(rod, loads, n)
    l = S / n
    # bending about d1 = y is a moment about y; about d2 = z a moment about z; twist about x
    expected = np.array([GJ, EI1, EI2])[[1, 2, 0]] / l
    expected = np.repeat(expected[None], n, axis=0)
    expected[0] *= 2
    assert np.allclose(model.stiffness, expected, rtol=1e-9, atol=0)


def test_in_plane_fit_reduces_to_the_planar_fit():
    """In-plane loads: φ = (0, φ_planar, 0), so the d2-bending stiffness, φ0 and the tip offset are the
    planar fit's (both continuum models agree to ~1e-12·S, tolerance 1e-9 relative)."""
    beam = prbcas.Beam.ctr_inner_tube()
    planar = prbcas.LoadSet.grid(fx=(-7.5e-3, 7.5e-3, 3), fy=(-7.5e-3, 7.5e-3, 3), m=(-0.2, 0.2, 3))
    ref = prbcas.fit_prb(beam, planar, 3)
    model = fit_prb(CTR, SpatialLoadSet.from_planar(planar), 3, undetermined="continuum")
    assert np.allclose(model.stiffness[:, 1], ref.stiffness, rtol=1e-9, atol=0)
    assert np.allclose(model.phi0[:, 1], ref.phi0, rtol=0, atol=1e-11)
    assert np.allclose(model.phi0[:, [0, 2]], 0, atol=1e-12)
    assert abs(model.tip_offset[1] - ref.tip_offset) <= 1e-11
    assert {tuple(a) for a in model.info["undetermined"]} == {(i, ax) for i in (1, 2, 3) for ax in ("bend_d1", "twist")}
    with pytest.raises(ValueError, match="undetermined"):
        fit_prb(CTR, SpatialLoadSet.from_planar(planar), 3)


def test_spherical_fit_errors_fall_with_dof_and_are_counted():
    loads = SpatialLoadSet.spherical(f=(0, 7.5e-3, 2), directions=8, m=(0, 0.2, 2))
    sol = solve_rods(CTR, loads)
    assert sol.n_failed == 0
    m3, m10 = fit_prb(CTR, solution=sol, dof=[3, 10])
    e3, e10 = evaluate(m3, CTR, solution=sol), evaluate(m10, CTR, solution=sol)
    for e in (e3, e10):
        assert e["n_loads"] == len(loads) and e["n_used"] + e["n_failed_equilibrium"] == len(loads)
    for key in ("e_x", "e_y", "e_z", "e_dir"):
        assert e10[key] < e3[key]


def test_model_round_trips_through_plain_data():
    m = random_model()
    again = SpatialPRBModel.from_dict(m.to_dict())
    q = m.phi0 + 0.1
    assert np.array_equal(again.tip(q)[0], m.tip(q)[0])
    with pytest.raises(ValueError, match="spatial PRB"):
        SpatialPRBModel.from_dict({"lengths": [1]})


@pytest.mark.parametrize("kwargs, match", [
    ({"dof": 0}, "dof"), ({"dof": 3, "lengths": [1, 2]}, "lengths"), ({"dof": 3, "undetermined": "x"}, "undetermined"),
])
def test_bad_fit_arguments_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        fit_prb(CTR, np.zeros((1, 6)), **kwargs)


def test_export_writes_functions_that_reproduce_the_model(tmp_path):
    import shutil
    import subprocess

    import casadi as ca

    from prbcas.spatial.export import export_spatial_model, read_spatial_model, write_spatial_model

    m = random_model(n=3)
    paths = export_spatial_model(m, tmp_path)
    q = (m.phi0 + 0.05).ravel()
    w = np.array([0.1, -0.2, 0.3, 0.4, -0.5, 0.6])
    fk = ca.Function.load(str(paths["sprb_fk"]))
    p, R = m.tip(q)
    assert np.allclose(np.asarray(fk(q)).ravel(), np.concatenate([p, R.T.ravel()]), rtol=0, atol=1e-14)
    J = np.asarray(ca.Function.load(str(paths["sprb_jacobian"]))(q))
    assert np.allclose(J, m.jacobian(q), rtol=0, atol=1e-13)
    r = np.asarray(ca.Function.load(str(paths["sprb_equilibrium_residual"]))(q, w)).ravel()
    assert np.allclose(r, m.stiffness.ravel() * (q - m.phi0.ravel()) - m.jacobian(q).T @ w, rtol=0, atol=1e-12)
    C = np.asarray(ca.Function.load(str(paths["sprb_cartesian_compliance"]))(m.phi0.ravel()))
    assert np.allclose(C, m.cartesian_compliance(m.phi0), rtol=1e-10, atol=1e-12)
    write_spatial_model(m, tmp_path / "model.json")
    assert np.array_equal(read_spatial_model(tmp_path / "model.json").stiffness, m.stiffness)
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc:  # the generated C compiles on its own
        subprocess.run([cc, "-O0", "-c", str(paths["spatial_prb_model.c"]), "-o", str(tmp_path / "m.o")],
                       check=True, capture_output=True)


def test_spatial_study_quick_run_writes_its_tables_and_figures(tmp_path, monkeypatch):
    import csv
    import importlib.util

    monkeypatch.setenv("PRBCAS_STUDIES_OUT", str(tmp_path))
    path = STUDIES / "spatial_ctr.py"
    spec = importlib.util.spec_from_file_location("study_spatial_ctr", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    summary = mod.main(quick=True, progress=False)
    assert summary["n_loads"] == (1 + 6) * (1 + 6) and summary["n_failed"] == 0
    for stem in ("spatial_ctr_stiffness", "spatial_ctr_errors"):
        assert (tmp_path / "results" / f"{stem}.csv").is_file() and (tmp_path / "results" / f"{stem}.md").is_file()
    for fig in ("spatial_ctr_shapes.png", "spatial_ctr_errors.png"):
        assert (tmp_path / "figures" / fig).stat().st_size > 10_000
    with open(tmp_path / "results" / "spatial_ctr_stiffness.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 3 + 4  # one row per joint of the n = 3 and n = 4 models
    with open(tmp_path / "results" / "spatial_ctr_errors.csv", newline="") as fh:
        errs = list(csv.DictReader(fh))
    assert [int(r["loads used"]) + int(r["equilibrium failures"]) for r in errs] == [summary["n_loads"]] * 2


def test_spatial_config_builds_the_study_member_and_refuses_bad_entries(tmp_path):

    from prbcas.io.config import ConfigError
    from prbcas.spatial.config import is_spatial, load_spatial_config, parse_spatial_config

    path = CONFIGS / "spatial_ctr.toml"
    cfg = load_spatial_config(path)
    s = np.linspace(0, 27, 5)
    assert np.allclose(cfg.rod.stiffness(s), CTR.stiffness(s), rtol=1e-14, atol=0)
    assert np.allclose(cfg.rod.curvature(s), CTR.curvature(s), rtol=1e-14, atol=0)
    assert len(cfg.loads) == 1027 and cfg.dof == [3, 4, 10, 20]
    assert is_spatial({"member": {"kind": "spatial"}}) and not is_spatial({"beam": {}})
    base = {"member": {"kind": "spatial", "length": 27, "EI": 1, "GJ": 1}, "loads": {"kind": "grid", "fz": 1}}
    for patch, match in [
        ({"member": {"kind": "spatial", "length": 27, "EI": 1}}, "member.GJ is missing"),
        ({"member": {"kind": "spatial", "length": 27, "EI": 1, "GJ": "1 - s"}}, "member.GJ = '1 - s'"),
        ({"loads": {"kind": "spherical", "f": [-1, 1, 3], "directions": 3}}, "magnitudes must be >= 0"),
        ({"loads": {"kind": "grid", "fq": 1}}, "loads.fq = 1: unknown key"),
        ({"prb": {"dof": 0}}, "prb.dof = 0"),
    ]:
        with pytest.raises(ConfigError, match=match):
            parse_spatial_config({**base, **patch})
    bad = tmp_path / "bad.toml"
    bad.write_text("[member\n")
    with pytest.raises(ConfigError, match="invalid TOML"):
        load_spatial_config(bad)
