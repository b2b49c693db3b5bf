"""PRB models in the rigid-robot engines: MJCF loaded by MuJoCo, URDF loaded by Pinocchio.

The engines are the references: their own kinematics, Jacobians and passive forces are compared with
prbcas's chain (:class:`PRBModel`), never our XML read back by us. Tolerances are the issue's (1e-9·S
for MuJoCo's tip, 1e-9 relative for the force balance, 1e-10 for Pinocchio's Jacobian): the files carry
every number at full double precision (shortest round-trip repr), so the two sides differ only by
rounding in the engines' kinematics, ~1e-15 relative. The gravity check has a closed-form reference
(a 1-DoF pendulum on a torsional spring, solved by SciPy's brentq). The engine tests skip when mujoco
or pinocchio (the optional ``robotics`` extra) is not importable; ``pytest`` prints both versions in
its header (tests/conftest.py).
"""

import csv
import importlib.util
import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from paths import CONFIGS, STUDIES
from scipy.linalg import eigh
from scipy.optimize import brentq

import prbcas
from prbcas import PRBModel, cli, to_mjcf, to_urdf, write_model
from prbcas.io.urdf import NAMESPACE
from prbcas.planar.chain import chain_functions

#: Tip wrenches in units of (k̄/S, k̄/S, k̄): deflections of a few tenths of a radian for every model.
UNIT_WRENCHES = 0.5 * np.array([[0.5, -0.8, 0.6], [-0.6, 1.0, -0.4], [0.0, 0.0, 0.8], [-1.0, -0.3, 0.0]])


def wrenches(model):
    """:data:`UNIT_WRENCHES` in N, N, N·mm for ``model``."""
    k, S = model.stiffness.mean(), model.total_length
    return UNIT_WRENCHES * np.array([k / S, k / S, k])


@pytest.fixture(scope="module")
def mujoco():
    return pytest.importorskip("mujoco", reason="mujoco is not installed (pip install '.[robotics]')")


@pytest.fixture(scope="module")
def pin():
    return pytest.importorskip("pinocchio", reason="pinocchio is not installed (pip install '.[robotics]')")


def random_model(n=4, base_length=1.5, seed=0):
    """Unequal lengths and stiffness, non-zero no-load angles, tip offset and a rigid base."""
    rng = np.random.default_rng(seed)
    return PRBModel(rng.uniform(2.0, 8.0, n), rng.uniform(5.0, 30.0, n), rng.uniform(-0.3, 0.4, n),
                    tip_offset=0.0731, base_length=base_length)


def ctr_model(dof=5):
    """The CTR inner tube of Section V-B fitted by Algorithm 2 on a small polar load set."""
    cfg = prbcas.load_config(CONFIGS / "ctr_inner_tube.toml")
    loads = prbcas.LoadSet.polar(f=(0, 0.0075, 3), psi=(0, 2 * np.pi, 5), m=(0, 0.2, 3))
    return prbcas.fit_prb(cfg.beam, loads, dof=dof)


MODELS = {"random4": lambda: random_model(), "random1_nobase": lambda: random_model(1, 0.0, 3),
          "ctr5": lambda: ctr_model()}


@pytest.fixture(scope="module", params=list(MODELS))
def model(request):
    return MODELS[request.param]()


def tip_pose(mujoco, m, d):
    """(x, y, z, angle about z) of MuJoCo's ``tip`` site."""
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
    R = d.site_xmat[sid].reshape(3, 3)
    return np.array([*d.site_xpos[sid], np.arctan2(R[1, 0], R[0, 0])])


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def applied_wrench(mujoco, m, d, wrench, scale=1.0):
    """Generalised force of the tip wrench [fx, fy, m] at the ``tip`` site (mj_applyFT).

    ``scale`` converts the moment to the file's units (1e-3: N·mm → N·m)."""
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
    qfrc = np.zeros(m.nv)
    mujoco.mj_applyFT(m, d, np.array([wrench[0], wrench[1], 0.0]), np.array([0.0, 0.0, wrench[2] * scale]),
                      d.site_xpos[sid].copy(), int(m.site_bodyid[sid]), qfrc)
    return qfrc


# -- MuJoCo -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("units, scale", [("mm", 1.0), ("si", 1e-3)])
def test_mujoco_tip_site_is_the_prb_tip(mujoco, model, units, scale):
    m = mujoco.MjModel.from_xml_string(to_mjcf(model, units))
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)  # qpos0: the unloaded configuration
    np.testing.assert_allclose(d.qpos, model.phi0, rtol=0, atol=1e-15)
    S = model.total_length * scale
    rng = np.random.default_rng(1)
    for phi in [model.phi0, *(model.phi0 + rng.uniform(-1.0, 1.0, (5, model.dof)))]:
        d.qpos[:] = phi
        mujoco.mj_forward(m, d)
        pose, ref = tip_pose(mujoco, m, d), model.tip(phi)
        assert np.abs(pose[:2] - scale * ref[:2]).max() <= 1e-9 * S
        assert abs(pose[2]) <= 1e-9 * S
        assert abs(wrap(pose[3] - ref[2])) <= 1e-9


@pytest.mark.parametrize("units, scale", [("mm", 1.0), ("si", 1e-3)])
def test_mujoco_spring_force_balances_the_tip_wrench(mujoco, model, units, scale):
    m = mujoco.MjModel.from_xml_string(to_mjcf(model, units))
    d = mujoco.MjData(m)
    W = wrenches(model)
    eq = model.equilibrium(W)
    assert eq.success.all() and eq.stable.all()
    for phi, w in zip(eq.phi, W):
        assert np.abs(phi - model.phi0).max() > 0.02  # a real deflection, not the unloaded chain
        d.qpos[:], d.qvel[:] = phi, 0.0
        mujoco.mj_forward(m, d)
        spring, load = d.qfrc_spring.copy(), applied_wrench(mujoco, m, d, w, scale)
        np.testing.assert_array_equal(d.qfrc_passive, spring)  # no damping written, at rest
        assert np.abs(spring + load).max() <= 1e-9 * (np.abs(spring).max() + np.abs(load).max())
        # and MuJoCo's whole smooth force (springs − bias + applied) vanishes: the chain is at rest
        d.qfrc_applied[:] = load
        mujoco.mj_forward(m, d)
        assert np.abs(d.qfrc_smooth).max() <= 1e-9 * np.abs(spring).max()
        # the same wrench through xfrc_applied, which acts at the last body's centre of mass: the
        # moment there is m + (p_tip − p_com) × f
        d.qfrc_applied[:] = 0.0
        body = m.nbody - 1
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
        force = np.array([w[0], w[1], 0.0])
        lever = d.site_xpos[sid] - d.xipos[body]
        d.xfrc_applied[body] = [*force, *(np.array([0.0, 0.0, w[2] * scale]) + np.cross(lever, force))]
        mujoco.mj_forward(m, d)
        assert np.abs(d.qfrc_smooth).max() <= 1e-9 * np.abs(spring).max()
        d.xfrc_applied[:] = 0.0


def test_damped_mujoco_simulation_settles_at_the_prb_equilibrium(mujoco, model):
    """Gradient flow D q̇ = −∇V (massless chain, implicit damping) from φ0 under the wrench.

    The relaxation rates are the generalised eigenvalues of (A, D), A = ∇²V at the equilibrium from
    prbcas's AD Hessian: the time step is 0.2/λ_max (stable below 2/λ_max) and the run lasts 35/λ_min,
    so the transient has decayed by e^-35 ≈ 6e-16 of the initial offset; what remains is rounding.
    """
    tau_d = 0.01  # s: damping d_i = k_i·tau_d
    w = wrenches(model)[0]
    eq = model.equilibrium(w)
    assert eq.success and eq.stable
    D = model.stiffness * tau_d
    A = np.asarray(chain_functions(model.dof)["residual_jacobian"](eq.phi, w, model.parameters))
    lam = eigh(A, np.diag(D), eigvals_only=True)
    assert lam.min() > 0
    dt = 0.2 / lam.max()
    m = mujoco.MjModel.from_xml_string(to_mjcf(model, damping=D, timestep=dt))
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    for _ in range(int(np.ceil(35.0 / lam.min() / dt))):
        mujoco.mj_step1(m, d)  # positions of this step: the tip site where the wrench acts now
        d.qfrc_applied[:] = applied_wrench(mujoco, m, d, w)
        mujoco.mj_step2(m, d)
    mujoco.mj_forward(m, d)
    assert np.abs(d.qpos - eq.phi).max() <= 1e-9
    assert np.abs(d.qvel).max() <= 1e-9 * lam.max()
    assert np.abs(tip_pose(mujoco, m, d)[:2] - eq.tip[:2]).max() <= 1e-9 * model.total_length


def test_default_mjcf_relaxes_to_the_unloaded_shape(mujoco, model):
    """The default MJCF (massless, damping k·τ_d, τ_d = 10 ms) stepped with plain mj_step, unloaded.

    Without load the potential's Hessian is K and the damping τ_d·K, so every mode relaxes at the rate
    1/τ_d: after 2000 steps of 0.1 ms (20 τ_d) an offset of 0.3 rad is down to 0.3·e^-20 ≈ 6e-10 rad."""
    m = mujoco.MjModel.from_xml_string(to_mjcf(model))
    np.testing.assert_allclose(m.dof_damping, 0.01 * model.stiffness, rtol=1e-15)
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    d.qpos[:] += 0.3
    for _ in range(2000):
        mujoco.mj_step(m, d)
    assert np.abs(d.qpos - model.phi0).max() <= 1e-8
    heavy = mujoco.MjModel.from_xml_string(to_mjcf(model, linear_density=1.0))
    assert (heavy.dof_damping == 0).all()  # a member with its own mass keeps its own dynamics


def test_mujoco_settles_where_prbcas_newton_from_phi0_fails(mujoco):
    """A large load on the pre-curved CTR model: PRBModel.equilibrium from φ0 (Newton, then load
    continuation) reports failure (residual 0.02 with prbcas 0.1.0), yet the damped MuJoCo chain
    settles; its rest state must be a stable prbcas equilibrium (residual and Hessian from prbcas's AD).
    Only the MuJoCo side is asserted: the test holds whether or not prbcas's solver learns this load."""
    model = ctr_model()
    k, S = model.stiffness.mean(), model.total_length
    w = np.array([0.5 * k / S, -0.8 * k / S, 0.6 * k])
    m = mujoco.MjModel.from_xml_string(to_mjcf(model, damping=0.01 * model.stiffness, timestep=2e-4))
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    for _ in range(20000):  # 4 s = 400 relaxation times d/k
        mujoco.mj_step1(m, d)
        d.qfrc_applied[:] = applied_wrench(mujoco, m, d, w)
        mujoco.mj_step2(m, d)
    fns = chain_functions(model.dof)
    r = np.asarray(fns["residual"](d.qpos, w, model.parameters)).ravel()
    tau = np.asarray(fns["torque"](d.qpos, w, model.parameters)).ravel()
    assert np.abs(r).max() <= 1e-10 * (np.abs(model.stiffness * (d.qpos - model.phi0)).max() + np.abs(tau).max())
    assert np.linalg.eigvalsh(np.asarray(fns["residual_jacobian"](d.qpos, w, model.parameters))).min() > 0
    assert np.abs(d.qpos - model.phi0).max() > 0.5  # far from the unloaded shape


@pytest.mark.parametrize("units", ["mm", "si"])
def test_mujoco_gravity_and_linear_density_against_a_pendulum(mujoco, units):
    """One segment of mass ρl under gravity −y: k(φ − φ0) = −ρ l g (l/2) cos φ (SI), by brentq."""
    l_mm, k_nmm, phi0, rho, g = 20.0, 5.0, 0.2, 40.0, 9.81  # mm, N·mm/rad, rad, kg/m, m/s²
    model = PRBModel([l_mm], [k_nmm], [phi0])
    l, k = l_mm * 1e-3, k_nmm * 1e-3  # m, N·m/rad
    phi = brentq(lambda p: k * (p - phi0) + rho * l * g * 0.5 * l * np.cos(p), -np.pi / 2, np.pi / 2, xtol=1e-15)
    assert abs(phi - phi0) > 0.1  # gravity matters here
    m = mujoco.MjModel.from_xml_string(to_mjcf(model, units, linear_density=rho, gravity=(0, -g, 0)))
    d = mujoco.MjData(m)
    d.qpos[:] = phi
    mujoco.mj_forward(m, d)
    scale = 1.0 if units == "si" else 1e3  # N·m → N·mm
    assert abs(d.qfrc_spring[0] - d.qfrc_bias[0]) <= 1e-9 * abs(d.qfrc_spring[0])
    np.testing.assert_allclose(d.qfrc_spring[0], -k * (phi - phi0) * scale, rtol=1e-12)
    np.testing.assert_allclose(m.body_mass[1], rho * l * (1e-3 if units == "mm" else 1.0), rtol=1e-14)


# -- Pinocchio ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("units, scale", [("mm", 1.0), ("si", 1e-3)])
def test_pinocchio_tip_jacobian_and_kinematics(pin, model, units, scale):
    pm = pin.buildModelFromXML(to_urdf(model, units))
    pd = pm.createData()
    assert pm.nq == pm.nv == model.dof
    fid = pm.getFrameId("tip")
    S = model.total_length
    rng = np.random.default_rng(2)
    for phi in [model.phi0, *(model.phi0 + rng.uniform(-1.5, 1.5, (10, model.dof)))]:
        J6 = np.asarray(pin.computeFrameJacobian(pm, pd, phi, fid, pin.LOCAL_WORLD_ALIGNED)).reshape(6, pm.nv)
        pin.updateFramePlacements(pm, pd)  # computeFrameJacobian ran the forward kinematics at phi
        J = model.jacobian(phi)
        assert np.abs(J6[:2] / scale - J[:2]).max() <= 1e-10 * S
        assert np.abs(J6[5] - J[2]).max() <= 1e-10
        assert np.abs(J6[2:5]).max() <= 1e-10  # planar: no z motion, no tilt
        placement, ref = pd.oMf[fid], model.tip(phi)
        assert np.abs(placement.translation[:2] / scale - ref[:2]).max() <= 1e-10 * S
        R = placement.rotation
        assert abs(wrap(np.arctan2(R[1, 0], R[0, 0]) - ref[2])) <= 1e-10 and abs(R[2, 2] - 1) <= 1e-12


def test_pinocchio_reads_limits_and_damping(pin):
    model = random_model()
    damping = np.array([0.1, 0.2, 0.3, 0.4])  # N·mm·s/rad
    pm = pin.buildModelFromXML(to_urdf(model, "si", damping=damping))
    np.testing.assert_allclose(pm.lowerPositionLimit, model.phi0 - np.pi, rtol=0, atol=1e-15)
    np.testing.assert_allclose(pm.upperPositionLimit, model.phi0 + np.pi, rtol=0, atol=1e-15)
    np.testing.assert_allclose(pm.damping, damping * 1e-3, rtol=1e-15)
    np.testing.assert_allclose(pm.effortLimit, model.stiffness * 1e-3 * np.pi, rtol=1e-15)
    lower, upper = model.phi0 - 0.5, model.phi0 + 0.7
    pm = pin.buildModelFromXML(to_urdf(model, joint_limits=(lower, upper)))
    np.testing.assert_array_equal(pm.lowerPositionLimit, lower)
    np.testing.assert_array_equal(pm.upperPositionLimit, upper)


@pytest.mark.parametrize("linear_density", [None, [0.6, 0.8, 1.0, 1.2]])
def test_mjcf_and_urdf_have_the_same_dynamics(mujoco, pin, linear_density):
    """Mass matrix and gravity torques of the two files, each computed by its own engine (SI units)."""
    model = random_model()
    g = np.array([0.0, -9.81, 0.0]) if linear_density is not None else None
    m = mujoco.MjModel.from_xml_string(to_mjcf(model, "si", linear_density=linear_density, gravity=g))
    d = mujoco.MjData(m)
    pm = pin.buildModelFromXML(to_urdf(model, "si", linear_density=linear_density))
    pd = pm.createData()
    pm.gravity.linear = np.zeros(3) if g is None else g
    if linear_density is not None:
        np.testing.assert_allclose([pm.inertias[i + 1].mass for i in range(model.dof)],
                                   np.multiply(linear_density, model.lengths * 1e-3), rtol=1e-14)
    rng = np.random.default_rng(4)
    for phi in model.phi0 + rng.uniform(-1.0, 1.0, (5, model.dof)):
        d.qpos[:], d.qvel[:] = phi, 0.0
        mujoco.mj_forward(m, d)
        M_mj = np.zeros((m.nv, m.nv))
        column = np.zeros(m.nv)
        for j in range(m.nv):  # column by column with mj_mulM (the same call in MuJoCo 3 and 4)
            mujoco.mj_mulM(m, d, column, np.eye(m.nv)[j].copy())
            M_mj[:, j] = column
        M_pin = pin.crba(pm, pd, phi)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        np.testing.assert_allclose(M_mj, M_pin, rtol=1e-12, atol=1e-12 * np.abs(M_pin).max())
        G = pin.computeGeneralizedGravity(pm, pd, phi)
        np.testing.assert_allclose(d.qfrc_bias, G, rtol=0, atol=1e-12 * max(np.abs(G).max(), 1e-300))


def test_urdf_carries_the_springs_where_tools_read_them():
    model = random_model()
    root = ET.fromstring(to_urdf(model))
    springs = [j.find(f"{{{NAMESPACE}}}spring") for j in root.findall("joint") if j.get("type") == "revolute"]
    assert [float(s.get("stiffness")) for s in springs] == model.stiffness.tolist()  # exact: full precision
    assert [float(s.get("reference")) for s in springs] == model.phi0.tolist()
    gazebo = {g.get("reference"): g for g in root.findall("gazebo")}
    for i in range(model.dof):
        block = gazebo[f"joint_{i + 1}"]
        assert float(block.findtext("springStiffness")) == model.stiffness[i]
        assert float(block.findtext("springReference")) == model.phi0[i]
    meta = root.find(f"{{{NAMESPACE}}}model")
    assert meta.get("units") == "mm" and float(meta.get("tip_offset")) == model.tip_offset


# -- bad input ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("call, words", [
    (lambda m: to_mjcf(m, "cm"), "units must be one of"),
    (lambda m: to_urdf(m, units=3), "units must be one of"),
    (lambda m: to_mjcf(m, gravity=(0, -9.81, 0)), "gravity needs linear_density"),
    (lambda m: to_mjcf(m, linear_density=[1.0, 2.0]), "one per joint"),
    (lambda m: to_mjcf(m, linear_density=-1.0), "linear_density must be"),
    (lambda m: to_mjcf(m, damping=float("nan")), "damping must be finite"),
    (lambda m: to_mjcf(m, timestep=0), "timestep must be a positive"),
    (lambda m: to_mjcf(m, integrator="rk4"), "integrator must be one of"),
    (lambda m: to_mjcf(m, radius=-1), "radius must be a positive"),
    (lambda m: to_urdf(m, joint_limits=(0.0, 0.1)), "must contain the no-load angles"),
    (lambda m: to_urdf(m, joint_limits="wide"), "joint_limits must be a pair"),
    (lambda m: to_urdf(m, velocity_limit=0), "velocity_limit must be a positive"),
    (lambda m: to_mjcf(m.to_dict()), "needs a prbcas PRBModel"),
    (lambda m: to_urdf("model.json"), "needs a prbcas PRBModel"),
])
def test_bad_options_are_rejected_with_a_clear_message(call, words):
    with pytest.raises(ValueError, match=words):
        call(random_model())


# -- the command ---------------------------------------------------------------------------------------
def test_cli_export_formats(tmp_path, capsys, mujoco, pin):
    model = random_model()
    src = write_model(model, tmp_path / "model.json")
    out = tmp_path / "out"
    assert cli.main(["export", str(src), "--out", str(out), "--format", "mjcf", "-q"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["prb_model.xml"]
    assert cli.main(["export", str(src), "--out", str(out), "--format", "urdf", "--units", "si", "-q"]) == 0
    # every export replaces the set exports own (issue 31): the MJCF of the first one is gone
    assert sorted(p.name for p in out.iterdir()) == ["prb_model.json", "prb_model.urdf"]
    assert PRBModel.from_dict(json.loads((out / "prb_model.json").read_text())).to_dict() == model.to_dict()
    pm = pin.buildModelFromUrdf(str(out / "prb_model.urdf"))
    assert pm.nq == model.dof
    every = tmp_path / "every"
    assert cli.main(["export", str(src), "--out", str(every), "--format", "all", "-q"]) == 0
    names = {p.name for p in every.iterdir()}
    assert {"prb_model.xml", "prb_model.urdf", "prb_model.json", "prb_fk.casadi", "prb_model.c"} <= names
    m = mujoco.MjModel.from_xml_path(str(every / "prb_model.xml"))
    assert m.nq == model.dof
    capsys.readouterr()


def test_cli_export_rejects_units_for_casadi_and_writes_nothing_on_failure(tmp_path, capsys, monkeypatch):
    src = write_model(random_model(), tmp_path / "model.json")
    out = tmp_path / "out"
    assert cli.main(["export", str(src), "--out", str(out), "--units", "si"]) == 2
    assert "--units applies to" in capsys.readouterr().err
    assert cli.main(["export", str(src), "--out", str(out), "--format", "sdf"]) == 2
    assert "invalid choice" in capsys.readouterr().err

    def broken(*args, **kwargs):
        raise ValueError("cannot build the URDF")

    from prbcas.io import urdf

    monkeypatch.setattr(urdf, "to_urdf", broken)
    assert cli.main(["export", str(src), "--out", str(out), "--format", "all"]) == 2
    assert "cannot build the URDF" in capsys.readouterr().err
    assert not out.exists() or not any(out.iterdir())  # nothing half-written: no .casadi, no XML


# -- the study ---------------------------------------------------------------------------------------
def test_mujoco_example_study_quick(tmp_path, monkeypatch, mujoco, pin):
    """studies/mujoco_example.py --quick: the MuJoCo tip settles on prbcas's equilibrium (1e-9·S) and the
    PRB-vs-continuum tip difference is the model error, below 2% of S for these loads (Fig. 3: 0.13 mm
    for 3 DoF at 10 mN, 0.5% of S)."""
    monkeypatch.setenv("PRBCAS_STUDIES_OUT", str(tmp_path))
    path = STUDIES / "mujoco_example.py"
    spec = importlib.util.spec_from_file_location("study_mujoco_example", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(quick=True, progress=False) == 0
    with open(tmp_path / "results" / "mujoco_ctr.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4
    S = 27.0
    for r in rows:
        assert r["MuJoCo settled"] == "True" and r["PRB equilibrium ok"] == "True"
        assert float(r["|p_MuJoCo - p_PRB| (mm)"]) <= 1e-9 * S
        assert float(r["|p_MuJoCo - p_continuum| (mm)"]) <= 0.02 * S
    assert (tmp_path / "figures" / "mujoco_ctr.png").stat().st_size > 10_000
    assert mujoco.MjModel.from_xml_path(str(tmp_path / "results" / "mujoco_ctr_prb_n10.xml")).nq == 10
