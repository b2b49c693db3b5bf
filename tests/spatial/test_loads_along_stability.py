"""Stability with loads along the rod: buckling under an axial point load at midspan and under self-weight.

Closed forms: a cantilever with an axial compressive point load at a buckles at P = π²EI/(4a²) (the part beyond
a carries no load); one under a uniform axial load q at q·S³/EI = 7.837 (Greenhill's self-weight column,
Timoshenko & Gere, Theory of Elastic Stability, §2.10). Below the critical load the straight rod is a stable
success; above it the straight equilibrium the solver reaches is unstable, and the stable buckled state is
returned (SUCCESS_STABILISED), never the straight one as a plain success.
"""

from __future__ import annotations

import numpy as np
import pytest

from prbcas import Status
from prbcas.spatial import Rod, solve_rod

EI, S = 100.0, 20.0
ROD = Rod(S, EI, 80.0)


@pytest.mark.parametrize("factor", [0.9, 1.1])
@pytest.mark.parametrize("case", ["point at S/2", "self-weight"])
def test_buckling_under_loads_along(case, factor):
    if case == "point at S/2":
        a = S / 2
        kwargs = {"point_loads": [(a, -factor * np.pi**2 * EI / (4 * a * a), 0, 0, 0, 0, 0)]}
    else:
        kwargs = {"distributed": (-factor * 7.837 * EI / S**3, 0.0, 0.0)}
    sol = solve_rod(ROD, np.zeros(6), solver="newton", **kwargs)
    assert sol.success, sol.message
    straight = np.abs(sol.tip_position - [S, 0, 0]).max() <= 1e-9 * S
    if factor < 1:
        assert sol.status is Status.SUCCESS and straight
    else:
        assert sol.status is Status.SUCCESS_STABILISED and not straight, sol.message
        if case == "point at S/2":  # beyond the load the rod carries nothing: a straight segment
            d3 = sol.frames([S / 2])[0][:, 2]
            np.testing.assert_allclose(sol.tip_position, sol.shape([S / 2])[0] + (S / 2) * d3, atol=1e-8 * S)
