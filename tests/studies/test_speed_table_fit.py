"""Row 4 of the speed table (issue 30): fit_prb at n = 100 from a solution, sped up, the same numbers.

The fit now takes the link directions' cosines and sines from the chords of Eq. (10) (Δx/r, Δy/r)
instead of cos/sin of the summed joint angles; the shapes at the joint arcs are those of before, bit
for bit (the half-angle cos/sin in their whole-interval sums too would save another ~15% of the fit,
but moves the stiffnesses by ~1e-12 relative, and Table IV's spread of k5-k10, a difference of
nearly equal stiffnesses, by 4e-9 relative: past the studies' 1e-9). The reference is the previous
computation, kept here: the shapes by the tip path (``tips=True``, NumPy's cos/sin), Eq. (10) by
:func:`inverse_kinematics`, the torques τ = J(φ)ᵀw of Eq. (7) from cos/sin of θ = cumsum φ
(:meth:`PRBModel.torques`) and Eq. (14). Required: joint angles within 1e-12 rad, stiffness within
1e-10 relative (issue 30); the two torque paths differ by round-off, ~n·ε·|θ|.
"""

from __future__ import annotations

import numpy as np
import pytest

import prbcas
from prbcas.planar.chain import PRBModel
from prbcas.planar.chain.closed_form import ChainArrays
from prbcas.planar.fit.decoupled import eq14_stiffness
from prbcas.planar.fit.joints import inverse_kinematics, joint_arc_lengths


def _previous_fit(sol, n: int, links: str):
    """(φ per load, k) by the previous formulas (module notes)."""
    S = sol.beam.length
    s = joint_arc_lengths(np.full(n, S / n))  # the fit's joint arcs to the last bit: k at n = 100 feels 1e-16 in s
    s[-1] = S
    shapes = sol.collocation.shape(sol.Z, s, tips=True)[0]  # NumPy cos/sin in every interval sum
    unloaded = sol.unloaded.collocation.shape(sol.unloaded.z, s, tips=True)[0][0]
    phi0 = inverse_kinematics(unloaded)
    phi = inverse_kinematics(shapes)
    l = np.diff(s) if links == "arc" else np.hypot(*np.diff(unloaded[:, :2], axis=0).T)
    tau = PRBModel(l, np.ones(n), phi0, 0.0).torques(phi, sol.loads.wrenches)  # cos/sin of cumsum(φ)
    return phi, eq14_stiffness(tau, phi - phi0)


@pytest.fixture(scope="module")
def ctr_solution():
    beam = prbcas.Beam.ctr_inner_tube()
    return prbcas.solve_beams(beam, prbcas.LoadSet.polar(f=(0, 0.0075, 4), psi=(0, 2 * np.pi, 9), m=(0, 0.2, 4)))


@pytest.mark.parametrize("n, links", [(100, "arc"), (100, "chord"), (10, "arc")])
def test_fit_prb_matches_the_previous_formulas(ctr_solution, n, links):
    phi_ref, k_ref = _previous_fit(ctr_solution, n, links)
    model = prbcas.fit_prb(ctr_solution.beam, dof=n, solution=ctr_solution, links=links)
    phi = inverse_kinematics(ctr_solution.shape(np.asarray(model.info["joint_arc_lengths"])))
    np.testing.assert_allclose(phi, phi_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(model.stiffness, k_ref, rtol=1e-10, atol=0)


def test_shapes_the_fit_uses_are_the_tip_path_s_bit_for_bit(ctr_solution):
    s = np.linspace(0.0, ctr_solution.beam.length, 101)
    ref = ctr_solution.collocation.shape(ctr_solution.Z, s, tips=True)[0]
    np.testing.assert_array_equal(ctr_solution.shape(s), ref)


def test_torques_from_chords_equal_the_trigonometric_closed_form():
    rng = np.random.default_rng(3)
    n, N = 30, 200
    theta = np.cumsum(rng.uniform(-0.5, 0.5, (N, n)), axis=1)
    r = rng.uniform(0.1, 3.0, (N, n))  # chords of any length along the links
    W = rng.normal(size=(N, 3))
    chain = ChainArrays(rng.uniform(0.5, 2.0, n), np.ones(n), np.zeros(n), 0.0, 0.0)
    ref = chain.torques(theta, W)  # cos/sin of the angles
    got = chain.torques_from_chords(r * np.cos(theta), r * np.sin(theta), W)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-13 * np.abs(ref).max())
