"""The tip-load path is unchanged by loads along the member, and a zero load along it changes nothing.

* ``point_loads=None`` and a tip-only layout (``point_loads=[]``) both take the tip-load
  transcription: the same nodal values to the bit, for one load and for a sweep;
* a zero point load at an arc that is already a knot (S/2 on the default mesh), or at the tip,
  keeps the mesh: the same tip to round-off (1e-12·S);
* a zero point load at an arc that adds a knot changes the mesh only: the tip agrees to the
  discretisation error (superconvergent, below 1e-9·S here);
* the loaded collocation's structured Newton equations are CasADi's derivatives of its energy
  (checked when the engine is built) and its Hessian is the finite difference of its gradient.
"""

from __future__ import annotations

import numpy as np
import pytest

import prbcas
from prbcas.core.member_loads import PLANAR, one_load
from prbcas.planar.collocation_loads import LoadedCollocation, discretise_loaded
from prbcas.planar.solvers import solvers_for

S = 100.0
W = [0.3, -0.5, 2.0]


@pytest.fixture(scope="module")
def beam():
    return prbcas.Beam.tube(S, 50e3, 1.0, 0.5, curvature=0.004)


def test_tip_only_layout_is_the_tip_load_path(beam):
    plain = prbcas.solve_beam(beam, W)
    empty = prbcas.solve_beam(beam, W, point_loads=[])
    assert np.array_equal(plain.z, empty.z) and plain.collocation is empty.collocation
    assert plain.parameters is None and empty.point_loads == [] and empty.distributed is None
    loads = prbcas.LoadSet.polar(f=(0, 1, 3), psi=(0, 6.0, 4), m=(-2, 2, 2))
    a = prbcas.solve_beams(beam, loads, compiled=False)
    b = prbcas.solve_beams(beam, loads, compiled=False, point_loads={})
    assert np.array_equal(a.Z, b.Z, equal_nan=True)
    assert np.array_equal(a.tips, b.tips, equal_nan=True)


@pytest.mark.parametrize("arc", [S / 2, S])
def test_zero_point_load_on_a_knot(beam, arc):
    plain = prbcas.solve_beam(beam, W)
    zero = prbcas.solve_beam(beam, W, point_loads=[(arc, 0.0, 0.0, 0.0)])
    assert isinstance(zero.collocation, LoadedCollocation)
    assert np.abs(zero.tip - plain.tip).max() <= 1e-12 * S


def test_zero_point_load_off_the_knots(beam):
    plain = prbcas.solve_beam(beam, W)
    zero = prbcas.solve_beam(beam, W, point_loads=[(41.7, 0.0, 0.0, 0.0)])
    assert zero.collocation.n_intervals > plain.collocation.n_intervals or not zero.collocation.uniform
    assert np.abs(zero.tip - plain.tip).max() <= 1e-9 * S


def test_zero_distributed_load(beam):
    plain = prbcas.solve_beam(beam, W)
    zero = prbcas.solve_beam(beam, W, distributed=(0.0, 0.0))
    assert np.abs(zero.tip - plain.tip).max() <= 1e-12 * S


def test_knots_at_the_loads_and_hessian(beam):
    layout, p = one_load(S, PLANAR, W, [(41.7, 0.1, -0.2, 1.0), (77.0, 0.0, 0.1, 0.0)], (0.001, "0.002*s/100"))
    col = discretise_loaded(beam, None, layout)
    assert np.isin([41.7, 77.0], col.knot_s).all()
    assert np.isclose(col.widths.sum(), S) and np.isclose(col.quad_w.sum(), S)
    assert solvers_for(col).engine.structured  # the structure matched CasADi's derivatives
    # the residual scale: EI/S + (|F| + Σ|f_j| + ∫|q|)·S + |m| + Σ|m_j|, ∫|qx| = 0.1, ∫|qy| = 0.002·S/2 = 0.1 N
    force = (0.3 + 0.5) + (0.1 + 0.2) + (0.0 + 0.1) + 0.1 + 0.1
    expected = float(beam.EI(np.array([0.0]))[0]) / S + force * S + (2.0 + 1.0 + 0.0)
    assert col.parameter_scale(p) == pytest.approx(expected, rel=1e-13)
    rng = np.random.default_rng(5)
    z = col.z_unloaded + 0.2 * rng.standard_normal(col.n_unknowns)
    H = np.asarray(col.hessian(z, p))
    e, h = rng.standard_normal(col.n_unknowns), 1e-6
    fd = (np.asarray(col.gradient(z + h * e, p)) - np.asarray(col.gradient(z - h * e, p))).ravel() / (2 * h)
    assert np.abs(H @ e - fd).max() <= 1e-6 * np.abs(H @ e).max()
