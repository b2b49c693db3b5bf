"""Vibration modes: the continuum's (prbcas.modes) and the chain's (PRBModel.with_inertia, PRBModel.modes).

References: the Euler–Bernoulli cantilever's closed form (βL and the mode shape); for a precurved and a
loaded member, which have no closed form, an independent discretisation: a fine Hencky chain of rigid
links (joints on the curve, exact rigid-link kinetic energy of each arc) whose O(n⁻²) error is removed
by Richardson extrapolation of n and 2n links (the remainder, O(n⁻⁴), is ~1e-6 at n = 40/80). The
chain's mass matrix is checked against finite differences of the links' positions, a 1-DoF chain
against the spring-pendulum closed form.
"""

import json

import numpy as np
import pytest

import prbcas
from prbcas.planar.chain.inertia import _curve, mass_matrix

BETA_L = np.array([1.87510407, 4.69409113, 7.85475744])
MU = 0.01  # kg/m


def closed_form(beam, mu):
    EI, L = float(beam.EI(0.0)), beam.length
    return BETA_L**2 / (2 * np.pi) * np.sqrt(EI / (mu * 1e-6 * L**4))


def hencky(beam, n):
    """n equal arcs, links their chords, k_i = EI/l (2EI/l for the clamped joint: half an arc)."""
    l = beam.length / n
    s = np.arange(n + 1) * l
    p = _curve(beam)(s)
    d = np.diff(p, axis=0)
    k = beam.EI(s[:-1]) / l
    k[0] *= 2
    return prbcas.PRBModel(np.hypot(d[:, 0], d[:, 1]), k, np.diff(np.concatenate([[0], np.arctan2(d[:, 1], d[:, 0])])))


def richardson(beam, mu, n, wrench=None):
    f1 = hencky(beam, n).with_inertia(beam, mu).modes(3, wrench=wrench)
    f2 = hencky(beam, 2 * n).with_inertia(beam, mu).modes(3, wrench=wrench)
    return (4 * f2 - f1) / 3


def test_straight_cantilever_matches_the_closed_form():
    beam = prbcas.Beam.catheter()
    f = prbcas.modes(beam, MU, 3)
    assert np.abs(f / closed_form(beam, MU) - 1).max() <= 1e-4
    assert np.abs(f / closed_form(beam, MU) - 1).max() <= 1e-8  # the βL constants' 9 digits


def test_first_mode_shape_is_euler_bernoulli():
    beam = prbcas.Beam.catheter()
    _, shapes = prbcas.modes(beam, MU, 3, return_shapes=True)
    b, x = BETA_L[0], shapes.s / beam.length
    sig = (np.cosh(b) + np.cos(b)) / (np.sinh(b) + np.sin(b))
    y = np.cosh(b * x) - np.cos(b * x) - sig * (np.sinh(b * x) - np.sin(b * x))
    assert np.abs(shapes.y[0] - y / np.abs(y).max()).max() < 1e-7
    assert np.abs(shapes.x).max() < 1e-12  # straight: no axial motion to first order


def test_precurved_member_matches_a_fine_rigid_link_chain():
    beam = prbcas.Beam.ctr_inner_tube()
    f = prbcas.modes(beam, 6.3e-4, 3)
    assert np.abs(f / richardson(beam, 6.3e-4, 40) - 1).max() < 1e-5
    straight = prbcas.modes(prbcas.Beam(beam.length, float(beam.EI(0.0))), 6.3e-4, 3)
    assert np.abs(f / straight - 1).min() > 1e-2  # the curvature's tangential-normal coupling matters
    _, shapes = prbcas.modes(beam, 6.3e-4, 1, return_shapes=True)
    assert np.abs(shapes.x).max() > 0.1  # a curved member's mode moves its points tangentially too


def test_loaded_equilibrium_matches_a_fine_chain_about_its_equilibrium():
    beam = prbcas.Beam.catheter()
    w = [0.0, 0.02, 0.0]
    f = prbcas.modes(beam, MU, 3, wrench=w)
    assert np.abs(f / richardson(beam, MU, 20, w) - 1).max() < 1e-4
    assert prbcas.modes(beam, MU, 1, wrench=[-0.01, 0, 0])[0] < prbcas.modes(beam, MU, 1)[0]  # compression softens


def test_density_profile_scales_as_one_over_root_mu():
    beam = prbcas.Beam.catheter()
    assert np.allclose(prbcas.modes(beam, "0.04 + 0*s", 3), 0.5 * prbcas.modes(beam, MU, 3), rtol=1e-10)


@pytest.mark.parametrize("density", [0.0, -1.0, float("nan"), float("inf"), True, "-1 + 0*s", [0.01, 0.02]])
def test_bad_density_is_one_line(density):
    with pytest.raises(ValueError, match="linear_density") as err:
        prbcas.modes(prbcas.Beam.catheter(), density, 3)
    assert "\n" not in str(err.value)


def test_bad_mode_counts_and_members():
    beam = prbcas.Beam.catheter()
    with pytest.raises(ValueError, match="beyond what the mesh resolves"):
        prbcas.modes(beam, MU, 20, nodes=64)
    with pytest.raises(ValueError, match="positive integer"):
        prbcas.modes(beam, MU, 0)
    rod = prbcas.spatial.Rod(50.0, 17.185, 13.2)
    with pytest.raises(ValueError, match="Rod has no modal analysis"):
        prbcas.modes(rod, MU, 3)


# -- the chain ------------------------------------------------------------------------------------------
def test_one_link_is_a_spring_pendulum():
    beam = prbcas.Beam(10.0, 100.0)
    model = prbcas.PRBModel([10.0], [3.0], [0.0]).with_inertia(beam, MU)
    m = MU * 1e-6 * 10.0  # t
    assert model.modes(1)[0] == pytest.approx(np.sqrt(3.0 / (m * 10.0**2 / 3)) / (2 * np.pi), rel=1e-12)


def test_mass_matrix_is_the_kinetic_energy_of_the_links():
    beam = prbcas.Beam.ctr_inner_tube()
    model = hencky(beam, 4).with_inertia(beam, 6.3e-4)
    assert np.abs(model.inertia.centres[:, 1]).max() > 1e-3  # curved arcs: centres off the chords
    phi = model.phi0 + np.array([0.3, -0.2, 0.5, 0.1])
    inertia = model.inertia

    def points(p):  # centres of mass, world frame
        th = np.cumsum(p)
        joints = np.vstack([[0, 0], np.cumsum(model.lengths[:, None] * np.column_stack([np.cos(th), np.sin(th)]),
                                              axis=0)])[:-1]
        a, b = inertia.centres.T
        return joints + np.column_stack([np.cos(th) * a - np.sin(th) * b, np.sin(th) * a + np.cos(th) * b])

    rng = np.random.default_rng(0)
    h = 1e-6
    for _ in range(3):
        v = rng.normal(size=4)
        cdot = (points(phi + h * v) - points(phi - h * v)) / (2 * h)
        T2 = (inertia.masses * 1e-3) @ np.sum(cdot**2, axis=1) + (inertia.inertias * 1e-3) @ np.cumsum(v) ** 2
        assert v @ mass_matrix(model, phi) @ v == pytest.approx(T2, rel=1e-8)


def test_ten_dof_chain_with_inertia_matches_the_first_three_frequencies():
    beam = prbcas.Beam.catheter()
    target = prbcas.modes(beam, MU, 3)
    chain = hencky(beam, 10)
    fitted = chain.with_inertia(beam, MU, n_modes=3)
    assert np.abs(fitted.modes(3) / target - 1).max() < 1e-2
    assert fitted.info["inertia"]["method"] == "fitted"
    lumped = chain.with_inertia(beam, MU)
    err10 = np.abs(lumped.modes(3) / target - 1)
    err20 = np.abs(hencky(beam, 20).with_inertia(beam, MU).modes(3) / target - 1)
    assert 3.5 < (err10 / err20).min() and (err10 / err20).max() < 4.5  # lumping: O(n^-2)
    phi = chain.phi0 + 0.1
    assert np.array_equal(fitted.tip(phi), chain.tip(phi))  # statics untouched
    assert np.array_equal(fitted.equilibrium([0, 0.02, 0]).phi, chain.equilibrium([0, 0.02, 0]).phi)


def test_inertia_is_kept_in_the_model_json():
    beam = prbcas.Beam.catheter()
    chain = hencky(beam, 5)
    model = chain.with_inertia(beam, MU, n_modes=2)
    back = prbcas.PRBModel.from_dict(json.loads(model.to_json()))
    assert np.array_equal(back.inertia.masses, model.inertia.masses)
    assert np.array_equal(back.modes(3), model.modes(3))
    assert back.to_dict()["units"]["inertias"] == "kg*mm^2"
    assert "masses" not in chain.to_dict() and back.to_json() == model.to_json()
    data = model.to_dict()
    del data["inertias"]
    with pytest.raises(ValueError, match="inertias missing"):
        prbcas.PRBModel.from_dict(data)
    data = model.to_dict()
    data["units"]["masses"] = "g"
    with pytest.raises(ValueError, match="units.masses"):
        prbcas.PRBModel.from_dict(data)


def test_chain_bad_input():
    beam = prbcas.Beam.catheter()
    chain = hencky(beam, 3)
    with pytest.raises(ValueError, match="no inertia"):
        chain.modes(1)
    with pytest.raises(ValueError, match="exceed"):
        chain.with_inertia(beam, MU).modes(4)
    with pytest.raises(ValueError, match="exceed"):
        chain.with_inertia(beam, MU, n_modes=4)
    with pytest.raises(ValueError, match="linear_density"):
        chain.with_inertia(beam, -1.0)
