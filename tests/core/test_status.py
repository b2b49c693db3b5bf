"""Newton stops on the residual scale it is accepted on (EI/S + (|fx| + |fy|)·S + |m|).

Under a pure end moment the discrete energy Π_h = ∫ ½EI(θ′ − κ0)² ds − m θ(S) is exactly quadratic
in the nodal θ (no x, y terms), so one Newton step lands on the solution up to round-off and the
next evaluation must stop: at most 2 iterations, whatever m. When the stop test was scaled by EI/S
alone, a load-dominated moment (|m| ≫ EI/S) left ‖∇Π_h‖∞ at round-off of |m|, above
1e-12·EI/S, and Newton went on iterating (5 iterations at m = 200 N·mm on the CTR tube) until its
step-size test stopped it. The tip is compared with the circular arc θ(s) = κ0 s + m s/EI.
"""

from __future__ import annotations

import numpy as np
import pytest

import prbcas
from prbcas.planar import solvers
from prbcas.planar.collocation import discretise


@pytest.fixture(scope="module")
def ctr():
    return prbcas.Beam.ctr_inner_tube()


def arc_tip(S, kappa0, EI, m):
    k = kappa0 + m / EI
    return np.array([np.sin(k * S) / k, (1 - np.cos(k * S)) / k, k * S])


@pytest.mark.parametrize("m", [20.0, 50.0, 100.0, 200.0])
def test_load_dominated_pure_moment_stops_after_the_one_exact_step(ctr, m):
    col = discretise(ctr)
    S, EI = ctr.length, float(ctr.EI(0.0))
    assert m > 5 * EI / S  # load-dominated: the moment term dominates the residual scale
    eng = solvers.solvers_for(col).engine
    z, iterations, residual = eng.solve(col.z_unloaded, np.array([0.0, 0.0, m]))
    assert iterations <= 2
    assert residual <= prbcas.ContinuumOptions().residual_tol
    tip, ref = col.tips(z[None])[0], arc_tip(S, 1 / 27.0, EI, m)
    # θ is linear in s, which the degree-5 polynomials hold exactly: θ(S) to round-off
    assert tip[2] == pytest.approx(ref[2], rel=1e-11)
    # x, y carry the Gauss rule's error; for d = 5 points per interval of length h = S/16 it is of
    # order (k h)^10/10! relative: checked where that bound is below 1e-7
    k_h = ref[2] / 16
    if k_h**10 / 3628800 < 1e-7:
        np.testing.assert_allclose(tip[:2], ref[:2], atol=1e-6 * S)


def test_restarting_at_a_solution_stops_at_once(ctr):
    """From its own converged solution, a load-dominated solve must stop on the first check."""
    col = discretise(ctr)
    eng = solvers.solvers_for(col).engine
    for w in ([-1.0, 2.0, 100.0], [0.0, 50.0, 20.0], [0.0, 0.0, 200.0]):
        w = np.array(w)
        z, _, res = eng.solve(col.z_unloaded, w)
        assert res <= prbcas.ContinuumOptions().residual_tol
        _, it2, _ = eng.solve(z, w)
        assert it2 <= 1
