"""Members from material and section (Beam.tube, Rod.tube) and the warning for a radius given as a curvature.

References are the textbook section properties written out here (I = πD⁴/64 of a solid circle, J = 2I,
G = E/(2(1 + ν)), A = π(D² − d²)/4) and the paper's Table III numbers, not the library's own helpers.
"""

import math
import warnings

import numpy as np
import pytest

import prbcas
from prbcas import Beam
from prbcas.planar.member import CurvatureWarning
from prbcas.spatial import Rod


def test_a_solid_wire_from_E_in_mpa_has_EI_equal_to_E_pi_d4_over_64():
    """The issue's user: E = 60 GPa (= 60e3 N/mm²) and a 0.5 mm wire, EI by hand."""
    beam = Beam.tube(40.0, E=60e3, outer_diameter=0.5)
    assert beam.EI(0.0) == pytest.approx(60e3 * math.pi * 0.5**4 / 64, rel=1e-15)
    assert beam.is_straight and beam.length == 40.0 and beam.linear_density is None


def test_the_ctr_tube_from_its_material_is_the_table_iii_preset():
    beam = Beam.tube(27.0, E=71e3, outer_diameter=0.406, inner_diameter=0.203, curvature=1 / 27,
                     name="CTR inner tube (V-B)")
    preset = Beam.ctr_inner_tube()
    s = np.linspace(0.0, 27.0, 5)
    np.testing.assert_allclose(beam.EI(s), 71e3 * math.pi * (0.406**4 - 0.203**4) / 64, rtol=1e-15)
    np.testing.assert_allclose(beam.EI(s), preset.EI(s), rtol=1e-15)
    np.testing.assert_allclose(beam.curvature(s), 1 / 27, rtol=1e-15)
    # the same member solves the same: the tip under a moment is the preset's
    w = [0.0, 0.0, 0.1]
    np.testing.assert_allclose(prbcas.solve_beam(beam, w).tip, prbcas.solve_beam(preset, w).tip, atol=1e-12)


def test_density_is_kept_as_mass_per_length_in_kg_per_m():
    beam = Beam.tube(27.0, E=71e3, outer_diameter=0.406, inner_diameter=0.203, density=6450.0)
    area_m2 = math.pi * (0.406e-3**2 - 0.203e-3**2) / 4
    assert beam.linear_density == pytest.approx(6450.0 * area_m2, rel=1e-14)


@pytest.mark.parametrize("kwargs, words", [
    ({"E": 0.0}, "E must be a positive finite number in N/mm²"),
    ({"E": "60 GPa"}, "N/mm² = MPa"),
    ({"outer_diameter": -1.0}, "outer_diameter must be a positive"),
    ({"inner_diameter": 0.6}, "inner_diameter < outer_diameter"),
    ({"inner_diameter": float("nan")}, "inner_diameter must be a finite number"),
    ({"density": -1.0}, "density must be a positive finite number in kg/m³"),
    ({"density": True}, "density must be"),
])
def test_bad_material_or_section_is_refused_in_one_line_naming_the_unit(kwargs, words):
    args = {"length": 10.0, "E": 60e3, "outer_diameter": 0.5, **kwargs}
    with pytest.raises(ValueError, match=words.replace("(", r"\(")) as info:
        Beam.tube(**args)
    assert "\n" not in str(info.value)


def test_a_rod_from_poisson_ratio_has_GJ_equal_to_G_pi_d4_over_32():
    E, nu, D, d = 71e3, 0.33, 0.406, 0.203
    rod = Rod.tube(27.0, E=E, outer_diameter=D, inner_diameter=d, poisson=nu, curvature=1 / 27)
    I = math.pi * (D**4 - d**4) / 64
    np.testing.assert_allclose(rod.stiffness([0.0, 27.0]), [[E * I, E * I, E / (2 * (1 + nu)) * 2 * I]] * 2,
                               rtol=1e-15)
    np.testing.assert_allclose(rod.stiffness(3.0), Rod.ctr_inner_tube().stiffness(3.0), rtol=1e-15)
    np.testing.assert_allclose(rod.curvature(3.0), [[0.0, 1 / 27, 0.0]], rtol=1e-15)


def test_a_rod_from_shear_modulus_and_its_density():
    rod = Rod.tube(30.0, E=200e3, outer_diameter=1.0, G=79e3, density=7850.0)
    np.testing.assert_allclose(rod.stiffness(0.0)[0, 2], 79e3 * math.pi / 32, rtol=1e-15)
    assert rod.linear_density == pytest.approx(7850.0 * math.pi * 1e-6 / 4, rel=1e-14)


@pytest.mark.parametrize("kwargs, words", [({}, "exactly one"), ({"G": 1e3, "poisson": 0.3}, "exactly one"),
                                           ({"poisson": 0.7}, r"poisson must be a number in \(-1, 0.5\]"),
                                           ({"G": -5.0}, "G must be a positive")])
def test_rod_tube_needs_exactly_one_valid_shear_input(kwargs, words):
    with pytest.raises(ValueError, match=words):
        Rod.tube(10.0, 60e3, 0.5, **kwargs)


# -- item 7: a radius given as a curvature ---------------------------------------------------------------------
def test_a_radius_given_as_curvature_warns_that_curvature_is_one_over_r():
    """curvature=100 meant R = 100 mm: 5000 rad of unloaded turning over 50 mm."""
    with pytest.warns(CurvatureWarning, match=r"curvature is κ0 = 1/R in 1/mm; did you give a radius\? "
                                               r"\(curvature=100 means R = 0.01 mm") as record:
        Beam(50.0, 17.185, curvature=100.0)
    assert "5e+03 rad" in str(record[0].message)  # ∫|κ0| ds = 100·50
    assert record[0].filename == __file__  # points at the user's line


def test_the_warning_comes_before_the_mesh_refusal():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(ValueError, match="mesh interval"):
            prbcas.solve_beam(Beam(50.0, 17.185, curvature=100.0), [0.0, 0.0, 0.0])
    assert any(issubclass(w.category, CurvatureWarning) and "1/R in 1/mm" in str(w.message) for w in caught)


def test_rod_curvatures_warn_naming_the_component():
    with pytest.warns(CurvatureWarning, match="curvature u3: .*1/R in 1/mm") as record:
        Rod(27.0, 1.0, 1.0, curvature=[0.0, 0.0, 10.0])
    assert record[0].filename == __file__


@pytest.mark.parametrize("curvature, length", [(1 / 27, 27.0), (2 * math.pi / 50, 50.0), ("0.2*s/50", 50.0),
                                               (4 * math.pi / 50 * 0.999, 50.0)])
def test_plausible_curvatures_up_to_two_turns_are_silent(curvature, length):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Beam(length, 17.185, curvature=curvature)
        Beam.variable_curvature_tube()
        Rod.ctr_inner_tube()


def test_just_over_two_turns_warns():
    with pytest.warns(CurvatureWarning):
        Beam(50.0, 17.185, curvature=4 * math.pi / 50 * 1.001)
