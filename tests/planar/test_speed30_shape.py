"""Shapes at many points from one half-angle tangent: the same numbers as cos and sin.

References: NumPy's cos and sin; the unloaded CTR tube, a circle of curvature 1/27 mm⁻¹
(x = sin κs/κ, y = (1 − cos κs)/κ, θ = κs, whose collocation θ is exact), and its chord directions
θ_i = κ(s_{i−1} + s_i)/2 for the inverse kinematics of Eq. (10).
"""

from __future__ import annotations

import numpy as np

import prbcas
from prbcas.planar.collocation_shape import cos_sin
from prbcas.planar.fit.joints import inverse_kinematics

KAPPA = 1 / 27


def test_cos_sin_is_cos_and_sin_to_round_off():
    rng = np.random.default_rng(0)
    a = np.concatenate([rng.uniform(-10, 10, 100_000), np.pi * np.arange(-8, 9), np.pi / 2 * np.arange(-9, 10),
                        [0.0, 1e-300, -1e-300, 1e-8, 1e3, -1e5], np.nextafter(np.pi, 0) * np.array([1, -1, 3])])
    c, s = cos_sin(a)
    assert np.abs(c - np.cos(a)).max() <= 4 * np.finfo(float).eps
    assert np.abs(s - np.sin(a)).max() <= 4 * np.finfo(float).eps
    c, s = cos_sin(np.array([np.nan, np.inf, -np.inf]))
    assert np.isnan(c).all() and np.isnan(s).all()


def test_shape_at_101_points_is_the_circle_and_its_chords_give_the_joint_angles():
    beam = prbcas.Beam.ctr_inner_tube()
    sol = prbcas.solve_beam(beam, np.zeros(3))
    s = np.linspace(0.0, beam.length, 101)
    sh = sol.shape(s)
    np.testing.assert_allclose(sh[:, 0], np.sin(KAPPA * s) / KAPPA, rtol=0, atol=1e-12 * beam.length)
    np.testing.assert_allclose(sh[:, 1], (1 - np.cos(KAPPA * s)) / KAPPA, rtol=0, atol=1e-12 * beam.length)
    np.testing.assert_allclose(sh[:, 2], KAPPA * s, rtol=0, atol=1e-12)
    chord = KAPPA * 0.5 * (s[1:] + s[:-1])
    np.testing.assert_allclose(inverse_kinematics(sh), np.diff(chord, prepend=0.0), rtol=0, atol=1e-12)
    model = prbcas.fit_prb(beam, prbcas.LoadSet.polar(f=(0, 0.0075, 3), psi=(0, 2 * np.pi, 5), m=(0, 0.2, 3)),
                           dof=100)
    np.testing.assert_allclose(model.phi0, np.diff(chord, prepend=0.0), rtol=0, atol=1e-12)
