"""Spatial PRB models in the rigid-robot engines: MJCF (ball joints) in MuJoCo, URDF (revolute triplets)
in Pinocchio.

The engines are the references: MuJoCo's and Pinocchio's own forward kinematics, Jacobians, passive
forces and ``mj_applyFT`` are compared with :class:`prbcas.spatial.SpatialPRBModel` (CasADi), never
our XML read back by us. What is exact is tested at rounding level (the files hold every number at
full double precision, so the two sides differ by the engines' rounding, ~1e-15 relative; the
tolerances are the planar issue's, 1e-9·S for positions, 1e-9 relative for forces, 1e-10 for
Jacobians). What is only first order (per-axis springs on Cardan angles, the Gazebo blocks) is tested
by its order of convergence, not by a tolerance fitted to a measurement.
"""

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from paths import STUDIES
from scipy.optimize import root

import prbcas
from prbcas.io.export import robot_model_texts
from prbcas.io.urdf import NAMESPACE
from prbcas.spatial import Rod, SpatialLoadSet, SpatialPRBModel, fit_prb, solve_rods
from prbcas.spatial.mjcf import SpatialSprings, phi_of, qpos_of
from prbcas.spatial.robot_layout import right_jacobian
from prbcas.spatial.urdf import MIDDLE_LIMIT, phi_of_urdf, phi_rate_map, urdf_configuration


@pytest.fixture(scope="module")
def mujoco():
    return pytest.importorskip("mujoco", reason="mujoco is not installed (pip install '.[robotics]')")


@pytest.fixture(scope="module")
def pin():
    return pytest.importorskip("pinocchio", reason="pinocchio is not installed (pip install '.[robotics]')")


def random_model(n=4, seed=1):
    """Anisotropic unequal joints, non-zero φ0 in every component, a tip offset."""
    rng = np.random.default_rng(seed)
    return SpatialPRBModel(rng.uniform(4, 9, n), rng.uniform(5, 20, (n, 3)), rng.normal(0, 0.2, (n, 3)),
                           rng.normal(0, 0.1, 3))


def ctr_model():
    """The CTR inner tube (Table III) fitted by the 3D Algorithm 2 on a small spherical load set."""
    loads = SpatialLoadSet.spherical(f=(0, 7.5e-3, 2), directions=6, m=(0, 0.2, 2))
    rod = Rod.ctr_inner_tube()
    sol = solve_rods(rod, loads)
    assert sol.n_failed == 0
    return fit_prb(rod, solution=sol, dof=4)


MODELS = {"random4": random_model, "random1": lambda: random_model(1, seed=5), "ctr4": ctr_model}


@pytest.fixture(scope="module", params=list(MODELS))
def model(request):
    return MODELS[request.param]()


def wrenches(model):
    """Forces and moments in every direction, scaled to deflect each model by a few tenths of a radian."""
    k, S = model.stiffness.mean(), model.lengths.sum()
    unit = np.array([[0.3, -0.2, 0.25, 0.1, -0.2, 0.15], [0.0, 0.4, -0.3, 0.0, 0.0, 0.0],
                     [0.0, 0.0, 0.0, 0.3, 0.2, -0.25], [-0.35, 0.1, 0.3, -0.1, 0.15, 0.2]])
    return unit * np.array([k / S] * 3 + [k] * 3)


def configurations(model, count=3, spread=0.5, seed=7):
    rng = np.random.default_rng(seed)
    return [model.phi0 + rng.normal(0, spread, model.phi0.shape) for _ in range(count)]


def load(mujoco, model, **options):
    m = mujoco.MjModel.from_xml_string(prbcas.to_mjcf(model, **options))
    return m, mujoco.MjData(m)


def apply_tip_wrench(mujoco, m, d, w, scale=1.0):
    """Dead tip wrench w = (F, M) in the base frame at the ``tip`` site, added to qfrc_applied."""
    sid = m.site("tip").id
    mujoco.mj_applyFT(m, d, np.array(w[:3], float), np.array(w[3:], float) * scale, d.site_xpos[sid].copy(),
                      int(m.site_bodyid[sid]), d.qfrc_applied)


# -- MuJoCo: kinematics --------------------------------------------------------------------------------
def rate_map(phi, joints):
    """dq/dφ of MuJoCo's dofs: blockdiag(J_r(φ_i)) for balls (ω = J_r φ̇ in the body frame), E⁻¹J_r for hinges."""
    if joints == "hinge":
        return phi_rate_map(phi)
    out = np.zeros((phi.size, phi.size))
    for i, f in enumerate(np.reshape(phi, (-1, 3))):
        out[3 * i:3 * i + 3, 3 * i:3 * i + 3] = right_jacobian(f)
    return out


@pytest.mark.parametrize("joints", ["ball", "hinge"])
@pytest.mark.parametrize("units, scale", [("mm", 1.0), ("si", 1e-3)])
def test_mujoco_chain_has_the_prb_kinematics_exactly(mujoco, model, units, scale, joints):
    """qpos = quaternions of exp(φ̂_i) (balls) or its Cardan angles (hinges): the tip site's pose is
    SpatialPRBModel.tip(φ), and MuJoCo's site Jacobian times dq/dφ is model.jacobian(φ)."""
    m, d = load(mujoco, model, units=units, spatial_joints=joints)
    sid = m.site("tip").id
    S = model.lengths.sum()
    mujoco.mj_resetDataKeyframe(m, d, m.key("unloaded").id)
    for phi in [model.phi0, *configurations(model)]:
        d.qpos[:] = qpos_of(phi, joints)
        mujoco.mj_forward(m, d)
        p, R = model.tip(phi)
        assert np.abs(d.site_xpos[sid] / scale - p).max() <= 1e-9 * S
        assert np.abs(d.site_xmat[sid].reshape(3, 3) - R).max() <= 1e-12
        assert np.abs(phi_of(d.qpos, joints) - phi).max() <= 1e-12  # the coordinate round trip
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jp, jr, sid)
        J = np.vstack([jp / scale, jr]) @ rate_map(phi, joints)
        assert np.abs(J - model.jacobian(phi)).max() <= 1e-10 * np.abs(model.jacobian(phi)).max()


@pytest.mark.parametrize("joints", ["ball", "hinge"])
def test_mujoco_unloaded_key_is_phi0_and_qpos0_is_the_straight_chain(mujoco, model, joints):
    m, d = load(mujoco, model, spatial_joints=joints)
    assert np.abs(phi_of(m.key("unloaded").qpos, joints) - model.phi0).max() <= 1e-15
    assert np.array_equal(m.qpos0, qpos_of(np.zeros_like(model.phi0), joints))


# -- MuJoCo: springs -------------------------------------------------------------------------------------
def test_native_ball_spring_is_the_prb_spring_for_isotropic_straight_joints(mujoco):
    """Joint 1 isotropic with φ0 = 0 gets MuJoCo's own ball stiffness, and MuJoCo's qfrc_spring there
    equals the PRB spring (*) −J_r⁻ᵀK(φ − φ0); joint 2 (anisotropic) gets none: the correction supplies
    all of it. MuJoCo is the reference for joint 1."""
    model = SpatialPRBModel([5.0, 6.0], [[12.0, 12.0, 12.0], [10.0, 11.0, 7.5]], [[0, 0, 0], [0.1, -0.2, 0.05]])
    m, d = load(mujoco, model)
    assert m.jnt_stiffness.tolist() == [12.0, 0.0]
    springs = SpatialSprings(m)
    for phi in configurations(model, spread=0.8):
        d.qpos[:] = qpos_of(phi)
        mujoco.mj_forward(m, d)
        torque = springs.torque(d.qpos)
        assert np.abs(d.qfrc_spring[:3] - torque[:3]).max() <= 1e-12 * np.abs(torque[:3]).max()
        assert np.abs(d.qfrc_spring[3:]).max() == 0.0
        assert np.abs(d.qfrc_spring + springs.correction(d.qpos) - torque).max() <= 1e-12 * np.abs(torque).max()


@pytest.mark.parametrize("joints", ["ball", "hinge"])
@pytest.mark.parametrize("units, scale", [("mm", 1.0), ("si", 1e-3)])
def test_mujoco_springs_balance_the_tip_wrench_at_the_prb_equilibrium(mujoco, model, units, scale, joints):
    """At prbcas's equilibrium under forces and moments, MuJoCo's passive force plus the SpatialSprings
    correction balances mj_applyFT's tip wrench to 1e-9 relative (qvel = 0, no gravity: no bias force);
    away from it (φ + 0.05) it does not, so the check can fail."""
    m, d = load(mujoco, model, units=units, spatial_joints=joints)
    springs = SpatialSprings(m)
    assert springs.joints == joints
    for w in wrenches(model):
        eq = model.equilibrium(w)
        assert eq.success and eq.stable
        for phi, balanced in ((eq.phi, True), (eq.phi + 0.05, False)):
            d.qpos[:], d.qvel[:], d.qfrc_applied[:] = qpos_of(phi, joints), 0.0, 0.0
            mujoco.mj_forward(m, d)
            apply_tip_wrench(mujoco, m, d, w, scale)
            total = d.qfrc_passive + springs.correction(d.qpos) + d.qfrc_applied - d.qfrc_bias
            relative = np.abs(total).max() / np.abs(d.qfrc_applied).max()
            assert (relative <= 1e-9) == balanced, relative


def test_passive_callback_adds_the_anisotropic_springs(mujoco):
    """mujoco.set_mjcb_passive(springs): qfrc_passive then is the whole PRB spring (*)."""
    model = random_model()
    m, d = load(mujoco, model)
    springs = SpatialSprings(m)
    phi = configurations(model, 1)[0]
    try:
        mujoco.set_mjcb_passive(springs)
        d.qpos[:] = qpos_of(phi)
        mujoco.mj_forward(m, d)
        passive = d.qfrc_passive.copy()
    finally:
        mujoco.set_mjcb_passive(None)
    torque = springs.torque(qpos_of(phi))
    assert np.abs(passive - torque).max() <= 1e-12 * np.abs(torque).max()
    # the same spring on φ: J_rᵀ τ_ω = −K(φ − φ0)
    tau_phi = np.concatenate([right_jacobian(f).T @ torque[3 * i:3 * i + 3] for i, f in enumerate(phi)])
    expected = -(model.stiffness * (phi - model.phi0)).ravel()
    assert np.abs(tau_phi - expected).max() <= 1e-12 * np.abs(expected).max()


@pytest.mark.parametrize("joints", ["ball", "hinge"])
def test_damped_mujoco_simulation_settles_at_the_prb_equilibrium(mujoco, model, joints):
    """From the unloaded key under a constant wrench, damped MuJoCo (implicitfast, the correction in
    qfrc_applied each step) relaxes to prbcas's equilibrium. The flow's slowest time constant is about
    τ = d_max/λ_min(A) (d the ball damping, A the tangent stiffness at the equilibrium); running 20τ
    shrinks an initial error below S by e^{-20} ≈ 2e-9, so the tip must agree to 1e-6·S."""
    w = wrenches(model)[0]
    eq = model.equilibrium(w)
    A = np.asarray(model._fn("residual_jacobian")(eq.phi.ravel(), w, model.parameters))  # noqa: SLF001 (test)
    damping = 1e-2 * model.stiffness.max()  # the default τ_d·max k
    tau = damping / np.linalg.eigvals(A).real.min()
    m, d = load(mujoco, model, timestep=1e-3, spatial_joints=joints)
    springs = SpatialSprings(m)
    sid = m.site("tip").id
    mujoco.mj_resetDataKeyframe(m, d, m.key("unloaded").id)
    for _ in range(int(np.ceil(20 * tau / m.opt.timestep))):
        mujoco.mj_step1(m, d)  # positions of this step: where the wrench acts now
        d.qfrc_applied[:] = springs.correction(d.qpos)
        apply_tip_wrench(mujoco, m, d, w)
        mujoco.mj_step2(m, d)
    mujoco.mj_forward(m, d)
    assert d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number == 0
    assert np.abs(d.site_xpos[sid] - eq.tip_position).max() <= 1e-6 * model.lengths.sum()


# -- Pinocchio ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("units, scale", [("mm", 1.0), ("si", 1e-3)])
def test_pinocchio_triplet_chain_has_the_prb_kinematics_exactly(pin, model, units, scale):
    """q_i = Cardan angles of exp(φ̂_i): Pinocchio's tip frame is model.tip(φ), and its frame Jacobian
    (LOCAL_WORLD_ALIGNED, rows [v; ω]) times dq/dφ = blockdiag(E(q_i)⁻¹J_r(φ_i)) is model.jacobian(φ)."""
    pm = pin.buildModelFromXML(prbcas.to_urdf(model, units))
    pd = pm.createData()
    assert pm.nq == pm.nv == 3 * model.dof
    fid = pm.getFrameId("tip")
    S = model.lengths.sum()
    for phi in [model.phi0, *configurations(model)]:
        q = urdf_configuration(phi)
        assert np.abs(phi_of_urdf(q) - phi).max() <= 1e-12
        J = np.asarray(pin.computeFrameJacobian(pm, pd, q, fid, pin.LOCAL_WORLD_ALIGNED)).reshape(6, pm.nv)
        pin.updateFramePlacements(pm, pd)
        p, R = model.tip(phi)
        assert np.abs(pd.oMf[fid].translation / scale - p).max() <= 1e-9 * S
        assert np.abs(pd.oMf[fid].rotation - R).max() <= 1e-12
        J[:3] /= scale
        Jp = model.jacobian(phi)
        assert np.abs(J @ phi_rate_map(phi) - Jp).max() <= 1e-10 * np.abs(Jp).max()


def test_pinocchio_forward_kinematics_differentiate_to_the_prb_jacobian(pin):
    """Independent of the rate map: central differences (step 1e-5, error ~1e-10·|J''|) of
    φ ↦ Pinocchio's tip pose at q(φ) give model.jacobian(φ)."""
    model = random_model()
    pm = pin.buildModelFromXML(prbcas.to_urdf(model))
    pd = pm.createData()
    fid = pm.getFrameId("tip")

    def pose(phi):
        pin.framesForwardKinematics(pm, pd, urdf_configuration(phi))
        return pd.oMf[fid].translation.copy(), pd.oMf[fid].rotation.copy()

    phi = configurations(model, 1)[0].ravel()
    _, R = pose(phi)
    J = np.zeros((6, phi.size))
    h = 1e-5
    for j in range(phi.size):
        e = np.zeros(phi.size)
        e[j] = h
        (p1, R1), (p0, R0) = pose(phi + e), pose(phi - e)
        J[:3, j] = (p1 - p0) / (2 * h)
        W = (R1 - R0) / (2 * h) @ R.T
        J[3:, j] = [W[2, 1], W[0, 2], W[1, 0]]
    Jp = model.jacobian(phi)
    assert np.abs(J - Jp).max() <= 1e-7 * np.abs(Jp).max()


def test_per_axis_cardan_springs_agree_with_the_prb_to_first_order_only(pin):
    """The <gazebo> per-axis springs diag(k)(q − q0) on the Cardan angles (what a hinge-triplet spring
    can express) against the PRB spring K(φ − φ0), for a straight member (φ0 = 0) under ε·w: the
    equilibria agree to first order, so the tip error falls as ε² (ratio 100 for ε 10× smaller,
    accepted within [50, 200]); it is not zero (≥ 1e-6·ε·S at ε = 0.1). Equilibria in Pinocchio:
    diag(k)(q − q0) = J_pin(q)ᵀw by SciPy's root."""
    model = SpatialPRBModel([5.0, 6.0, 7.0], [[12.0, 11.0, 8.0], [10.0, 9.0, 7.0], [9.0, 9.5, 6.0]],
                            np.zeros((3, 3)))
    pm = pin.buildModelFromXML(prbcas.to_urdf(model))
    pd = pm.createData()
    fid = pm.getFrameId("tip")
    k = model.stiffness.ravel()
    w0 = wrenches(model)[0]
    S = model.lengths.sum()

    def hinge_tip(w):
        def residual(q):
            J = np.asarray(pin.computeFrameJacobian(pm, pd, q, fid, pin.LOCAL_WORLD_ALIGNED)).reshape(6, pm.nv)
            return k * q - J.T @ w

        sol = root(residual, np.zeros(pm.nq), tol=1e-14)
        assert sol.success
        pin.framesForwardKinematics(pm, pd, sol.x)
        return pd.oMf[fid].translation.copy()

    errors = []
    for eps in (0.1, 0.01):
        eq = model.equilibrium(eps * w0)
        errors.append(np.abs(hinge_tip(eps * w0) - eq.tip_position).max())
    assert errors[0] >= 1e-6 * 0.1 * S
    assert 50 <= errors[0] / errors[1] <= 200


@pytest.mark.parametrize("precurved", [False, True])
def test_native_hinge_springs_agree_with_the_prb_to_first_order_only_when_straight(mujoco, precurved):
    """spatial_joints="hinge" without SpatialSprings: MuJoCo's own per-axis hinge springs. Equilibria in
    MuJoCo (qfrc_spring + mj_applyFT's generalised force = 0, SciPy's root) against prbcas's under ε·w.
    Straight member (φ0 = 0): the tip error falls as ε² (ratio 100 for ε 10× smaller, accepted within
    [50, 200]) and is not zero. Precurved (φ0 = (0, 0.25, 0) per joint): the per-axis stiffness misses
    the off-diagonal terms of (∂φ/∂q)ᵀK(∂φ/∂q), so the error is first order in ε (ratio 10, accepted
    within [5, 20]). With the correction the same root is prbcas's equilibrium (1e-9·S) in both cases."""
    phi0 = np.tile([0.0, 0.25, 0.0], (3, 1)) if precurved else np.zeros((3, 3))
    model = SpatialPRBModel([5.0, 6.0, 7.0], [[12.0, 11.0, 8.0], [10.0, 9.0, 7.0], [9.0, 9.5, 6.0]], phi0)
    m, d = load(mujoco, model, spatial_joints="hinge")
    springs = SpatialSprings(m)
    sid = m.site("tip").id
    S = model.lengths.sum()
    w0 = wrenches(model)[0]

    def mujoco_tip(w, exact):
        def residual(q):
            d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q, 0.0, 0.0
            mujoco.mj_forward(m, d)
            apply_tip_wrench(mujoco, m, d, w)
            return d.qfrc_spring + d.qfrc_applied + (springs.correction(d.qpos) if exact else 0.0)

        sol = root(residual, m.key("unloaded").qpos.copy(), options={"xtol": 1e-13})
        assert np.abs(residual(sol.x)).max() <= 1e-10 * np.abs(d.qfrc_applied).max()
        return d.site_xpos[sid].copy()

    errors = []
    for eps in (0.1, 0.01):
        eq = model.equilibrium(eps * w0)
        errors.append(np.abs(mujoco_tip(eps * w0, exact=False) - eq.tip_position).max())
        assert np.abs(mujoco_tip(eps * w0, exact=True) - eq.tip_position).max() <= 1e-9 * S
    assert errors[0] >= 1e-6 * 0.1 * S
    assert (5 <= errors[0] / errors[1] <= 20) if precurved else (50 <= errors[0] / errors[1] <= 200)


def test_urdf_carries_the_exact_springs_and_the_limits(pin):
    model = random_model()
    text = prbcas.to_urdf(model, damping=0.5)
    root_el = ET.fromstring(text)
    springs = root_el.findall(f"{{{NAMESPACE}}}spherical_spring")
    assert len(springs) == model.dof
    for i, s in enumerate(springs):
        assert s.get("joints") == f"joint_{i + 1}_1 joint_{i + 1}_2 joint_{i + 1}_3"
        assert np.array_equal(np.array(s.get("stiffness").split(), float), model.stiffness[i])
        assert np.array_equal(np.array(s.get("reference").split(), float), model.phi0[i])
    gz = {g.get("reference"): float(g.find("springStiffness").text) for g in root_el.findall("gazebo")}
    assert gz["joint_2_3"] == model.stiffness[1, 2]
    pm = pin.buildModelFromXML(text)
    assert np.allclose(pm.upperPositionLimit, np.tile([np.pi, MIDDLE_LIMIT, np.pi], model.dof), rtol=0, atol=1e-15)
    assert np.allclose(pm.damping, 0.5)
    assert sum(pm.inertias[j].mass > 0 for j in range(1, pm.njoints)) == model.dof  # the a, b links are massless


def test_robot_exports_dispatch_on_the_spatial_model_and_refuse_bad_input(mujoco):
    """The hook that `prbcas export` uses (robot_model_texts) writes both formats for a spatial model."""
    model = random_model()
    texts = robot_model_texts(model, ("mjcf", "urdf"), "si")
    assert set(texts) == {"prb_model.xml", "prb_model.urdf"}
    mujoco.MjModel.from_xml_string(texts["prb_model.xml"])
    with pytest.raises(ValueError, match=r"PRBModel or a registered model type \(SpatialPRBModel\)"):
        prbcas.to_mjcf(object())
    with pytest.raises(ValueError, match=r"PRBModel or a registered model type \(SpatialPRBModel\)"):
        prbcas.to_urdf("model.json")
    with pytest.raises(ValueError, match="joint_limits applies to planar"):
        prbcas.to_urdf(model, joint_limits=(-1, 1))
    with pytest.raises(ValueError, match="gravity needs linear_density"):
        prbcas.to_mjcf(model, gravity=(0, 0, -9.81))
    with pytest.raises(ValueError, match="Cardan angles are singular"):
        prbcas.to_urdf(SpatialPRBModel([5.0], [[1.0, 1.0, 1.0]], [[0.0, np.pi / 2, 0.0]]))
    with pytest.raises(ValueError, match="spatial_joints must be one of"):
        prbcas.to_mjcf(model, spatial_joints="universal")
    with pytest.raises(ValueError, match="spatial_joints applies to spatial models"):
        prbcas.to_mjcf(prbcas.PRBModel([5.0, 6.0], [3.0, 4.0], [0.0, 0.1]), spatial_joints="hinge")
    with pytest.raises(ValueError, match="not a prbcas spatial MJCF"):
        SpatialSprings(mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>"))


def test_mujoco_spatial_study_quick(tmp_path, monkeypatch, mujoco, pin):
    """studies/mujoco_spatial.py --quick: MuJoCo settles (max|q̇| < 1e-10 rad/s, so the force residual
    is ~1e-10·d and the tip error far below 1e-9·S) on prbcas's equilibrium; the PRB-vs-continuum tip
    difference is the model's own error, a sanity bound of 2% of S as for the planar study."""
    import csv
    import importlib.util

    monkeypatch.setenv("PRBCAS_STUDIES_OUT", str(tmp_path))
    path = STUDIES / "mujoco_spatial.py"
    spec = importlib.util.spec_from_file_location("study_mujoco_spatial", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(quick=True, progress=False) == 0
    with open(tmp_path / "results" / "mujoco_spatial.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4
    S = 27.0
    for r in rows:
        assert r["MuJoCo settled"] == "True" and r["PRB equilibrium ok"] == "True"
        assert float(r["max|p_MuJoCo - p_PRB| (mm)"]) <= 1e-9 * S
        assert float(r["|p_MuJoCo - p_continuum| (mm)"]) <= 0.02 * S
    with open(tmp_path / "results" / "mujoco_spatial_agreement.csv", newline="") as fh:
        for r in csv.DictReader(fh):
            assert r["prbcas equilibrium failed/unstable"] == "0"
            assert float(r["MuJoCo force balance (rel.)"]) <= 1e-9
            assert float(r["MuJoCo Jacobian (rel.)"]) <= 1e-10 and float(r["Pinocchio Jacobian (rel.)"]) <= 1e-10
            assert float(r["MuJoCo FK (mm)"]) <= 1e-9 * S and float(r["Pinocchio FK (mm)"]) <= 1e-9 * S
    assert (tmp_path / "figures" / "mujoco_spatial.png").stat().st_size > 10_000


# -- mass and gravity ------------------------------------------------------------------------------------
@pytest.mark.parametrize("units", ["mm", "si"])
def test_mujoco_gravity_and_linear_density_against_a_pendulum(mujoco, units):
    """One straight segment (along x) with linear density ρ under gravity −z: it sags about d1 (= y)
    by θ with k1·θ = m·g·(l/2)·cos θ (SciPy's brentq), m = ρ·l. MuJoCo's root of
    qfrc_spring + correction − qfrc_bias = 0 (qvel = 0) must give that angle to 1e-10 rad."""
    from scipy.optimize import brentq

    rho, g, l, k1 = 0.8, 9.81, 30.0, 0.02  # kg/m, m/s², mm, N·mm/rad
    model = SpatialPRBModel([l], [[k1, 1.3 * k1, 0.7 * k1]], np.zeros((1, 3)))
    m, d = load(mujoco, model, units=units, linear_density=rho, gravity=(0, 0, -g))
    springs = SpatialSprings(m)
    mass, lever = rho * l * 1e-3, 0.5 * l * 1e-3  # kg, m
    theta = brentq(lambda t: k1 * 1e-3 * t - mass * g * lever * np.cos(t), 0.0, 0.5 * np.pi)

    def residual(phi):
        d.qpos[:], d.qvel[:] = qpos_of(phi), 0.0
        mujoco.mj_forward(m, d)
        return d.qfrc_spring + springs.correction(d.qpos) - d.qfrc_bias

    sol = root(residual, np.array([0.5 * theta, 0.0, 0.0]), options={"xtol": 1e-14})
    phi = sol.x
    assert np.abs(residual(phi)).max() <= 1e-10 * np.abs(d.qfrc_bias).max()
    assert abs(phi[0] - theta) <= 1e-10 and np.abs(phi[1:]).max() <= 1e-10


@pytest.mark.parametrize("linear_density", [None, 0.6])
def test_mjcf_and_urdf_have_the_same_dynamics(mujoco, pin, linear_density):
    """The two files carry the same bodies: with ω = E(q) q̇ per joint (G = blockdiag E), MuJoCo's
    ball-chain mass matrix and gravity map to Pinocchio's on the Cardan angles, M_q = GᵀM_ωG and
    g_q = −Gᵀ qfrc_bias (SI units, at random configurations), to 1e-9 relative."""
    from prbcas.spatial.robot_layout import cardan_rate_matrix

    model = random_model()
    gravity = (0.0, -9.81, -3.0) if linear_density else None
    m, d = load(mujoco, model, units="si", linear_density=linear_density, gravity=gravity)
    pm = pin.buildModelFromXML(prbcas.to_urdf(model, "si", linear_density=linear_density))
    if gravity:
        pm.gravity.linear = np.array(gravity)
    pd = pm.createData()
    for phi in configurations(model, 2):
        q = urdf_configuration(phi)
        G = np.zeros((m.nv, m.nv))
        for i in range(model.dof):
            G[3 * i:3 * i + 3, 3 * i:3 * i + 3] = cardan_rate_matrix(q[3 * i:3 * i + 3])
        d.qpos[:], d.qvel[:] = qpos_of(phi), 0.0
        mujoco.mj_forward(m, d)
        M_mj = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M_mj)
        M_pin = pin.crba(pm, pd, q)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        assert np.abs(G.T @ M_mj @ G - M_pin).max() <= 1e-9 * np.abs(M_pin).max()
        if gravity:
            g_pin = pin.computeGeneralizedGravity(pm, pd, q)
            assert np.abs(G.T @ d.qfrc_bias - g_pin).max() <= 1e-9 * np.abs(g_pin).max()
