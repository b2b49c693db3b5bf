"""A PRB model with inertia in MuJoCo: its mass matrix, and its free vibration at the chain's first frequency.

MuJoCo is the reference: its composite-rigid-body mass matrix (``mj_fullM``) is compared with
:func:`prbcas.planar.chain.inertia.mass_matrix` (both exact for rigid links: rounding only), and the
exported MJCF, released without damping from the chain's static equilibrium under a small tip force,
is integrated by MuJoCo's RK4 at a step of 1/40 of the chain's highest period (≤ T1/200 too); the
first period measured from the tip's zero crossings of y − y0 must be model.modes(1) within 1 % (the
issue's bound; RK4's phase error at that step is ~1e-7 and the other modes, a few per cent of the
static deflection, shift single crossings but not the mean period over several cycles).
"""

import numpy as np
import pytest

import prbcas
from prbcas.planar.chain.inertia import mass_matrix

MU = 0.01


@pytest.fixture(scope="module")
def mujoco():
    return pytest.importorskip("mujoco", reason="mujoco is not installed (pip install '.[robotics]')")


def chain(beam, n):
    l = beam.length / n
    k = np.full(n, float(beam.EI(0.0)) / l)
    k[0] *= 2
    return prbcas.PRBModel(np.full(n, l), k, np.zeros(n))


@pytest.fixture(scope="module")
def model():
    beam = prbcas.Beam.catheter()
    return chain(beam, 10).with_inertia(beam, MU, n_modes=3)


def full_mass_matrix(mujoco, m, d):
    """MuJoCo's dense M(q) (mj_fullM takes d from MuJoCo 3.3 on, d.qM before)."""
    M = np.zeros((m.nv, m.nv))
    try:
        mujoco.mj_fullM(m, d, M)
    except TypeError:
        mujoco.mj_fullM(m, M, d.qM)
    return M


@pytest.mark.parametrize("units", ["mm", "si"])
def test_mujoco_mass_matrix_is_the_chains(mujoco, model, units):
    m = mujoco.MjModel.from_xml_string(prbcas.to_mjcf(model, units=units))
    d = mujoco.MjData(m)
    d.qpos[:] = model.phi0 + np.linspace(0.1, -0.3, model.dof)
    mujoco.mj_forward(m, d)
    M = full_mass_matrix(mujoco, m, d)
    to_units = 1.0 if units == "mm" else 1e3 * 1e-6  # t·mm² → kg·m²
    assert np.allclose(M, mass_matrix(model, d.qpos) * to_units, rtol=1e-10, atol=0)
    assert not m.dof_damping.any()  # a model with inertia: no default damping
    assert m.body_mass[1:].sum() == pytest.approx(model.inertia.masses.sum() * (1e-3 if units == "mm" else 1.0))


def test_damping_stays_available(mujoco, model):
    m = mujoco.MjModel.from_xml_string(prbcas.to_mjcf(model, damping=1e-4))
    assert np.allclose(m.dof_damping, 1e-4)
    with pytest.raises(ValueError, match="carries its own"):
        prbcas.to_mjcf(model, linear_density=MU)


def tip_crossing_period(t, y):
    """Mean period from the upward zero crossings (linear interpolation between samples)."""
    i = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    tc = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
    return (tc[-1] - tc[0]) / (len(tc) - 1)


def test_free_vibration_in_mujoco_is_at_the_chains_first_frequency(mujoco, model):
    f = model.modes(model.dof)
    T1 = 1.0 / f[0]
    dt = min(T1 / 200, 1.0 / (40 * f[-1]))
    xml = prbcas.to_mjcf(model, timestep=dt).replace('integrator="implicitfast"', 'integrator="RK4"')
    m = mujoco.MjModel.from_xml_string(xml)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 and not m.dof_damping.any()
    d = mujoco.MjData(m)
    load = 1e-3 * model.stiffness.min() / model.total_length  # a small static deflection
    d.qpos[:] = model.equilibrium([0.0, load, 0.0]).phi
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tip")
    steps = int(round(6.2 * T1 / dt))
    t, y = np.empty(steps), np.empty(steps)
    y0 = model.tip(model.phi0)[1]
    for k in range(steps):
        mujoco.mj_step(m, d)
        t[k], y[k] = d.time, d.site_xpos[sid][1] - y0
    assert y.max() > 0.1 and y.min() < -0.1  # a deflection of a few tenths of a mm, both ways
    assert tip_crossing_period(t, y) * f[0] == pytest.approx(1.0, abs=1e-2)
