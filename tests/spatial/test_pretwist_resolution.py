"""Red team 3: a pretwisted rod whose frame the mesh does not resolve is not reported as a success.

A straight rod with pretwist u0 = (0, 0, u3) under a torque mx about its axis stays straight and twists
uniformly at u3 + mx/GJ (a point torque along it changes the rate beyond its arc): its tip frame is
R(S) = R_base·Rz(∫ rate ds) in closed form, while the tip position does not depend on the twist at all,
so the tip-position check alone passes every mesh. Over a class of twists, meshes and degrees, with the
torque at the tip or along the rod: where the collocation's tip frame is off by more than twice the
resolution tolerance the solve is refused as too coarse, naming a mesh that resolves it (and that mesh
does); where it is within half the tolerance it succeeds.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from prbcas import Mesh, RodOptions, Status
from prbcas.core.fallback import UnloadedShapeError
from prbcas.core.member_loads import SPATIAL, one_load
from prbcas.spatial import Rod, solve_rod
from prbcas.spatial.collocation import discretise_rod
from prbcas.spatial.collocation_loads import discretise_loaded_rod
from prbcas.spatial.rotations import BASE_FRAME, quat_to_matrix
from prbcas.spatial.solvers import solvers_for

S, EI, GJ = 27.0, 88.78, 66.75
TOL = RodOptions().resolution_tol
MX, MID = 0.05, 0.08  # tip torque and a point torque at S/2 (N·mm)


def exact_tip_frame(u3: float, along: bool) -> np.ndarray:
    angle = u3 * S + MX / GJ * S + (MID / GJ * S / 2 if along else 0.0)
    c, s = np.cos(angle), np.sin(angle)
    return BASE_FRAME @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def attempt(u3: float, mesh: Mesh, along: bool):
    """(success, tip frame or None, message) of the solve on ``mesh``."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rod = Rod(S, EI, GJ, curvature=(0.0, 0.0, u3))
    kwargs = {"point_loads": [(S / 2, 0, 0, 0, MID, 0, 0)]} if along else {}
    try:
        sol = solve_rod(rod, [0, 0, 0, MX, 0, 0], mesh=mesh, solver="newton", **kwargs)
    except UnloadedShapeError as exc:  # the unloaded pretwisted rod is already unresolved
        return False, None, str(exc)
    if not sol.success:
        assert sol.status is Status.MESH_TOO_COARSE, sol.message
    return sol.success, sol.tip_rotation if sol.success else None, sol.message


def collocation_frame_error(u3: float, mesh: Mesh, along: bool) -> float:
    """The collocation's own tip frame error: its equations solved by Newton alone, no a-posteriori checks."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rod = Rod(S, EI, GJ, curvature=(0.0, 0.0, u3))
    w = np.array([0, 0, 0, MX, 0, 0.0])
    if along:
        layout, p = one_load(S, SPATIAL, w, [(S / 2, 0, 0, 0, MID, 0, 0)])
        col = discretise_loaded_rod(rod, mesh, layout)
    else:
        col, p = discretise_rod(rod, mesh), w
    attempt = solvers_for(col, RodOptions()).run_newton(col.straight_guess(), p)
    if not attempt.ok:  # pragma: no cover - the equations themselves were not solved: nothing to compare
        return np.inf
    return float(np.abs(quat_to_matrix(col.tip_states(attempt.z[None])[0, :4]) - exact_tip_frame(u3, along)).max())


CASES = [(u3, K, d, along) for u3 in (1.0, 2.0, 5.0, 10.0) for K, d in ((8, 5), (16, 5), (16, 3), (32, 4))
         for along in (False, True) if not (along and u3 == 1.0)]


@pytest.mark.parametrize("u3, K, d, along", CASES, ids=[f"u3={c[0]}-K={c[1]}-d={c[2]}-{'along' if c[3] else 'tip'}"
                                                         for c in CASES])
def test_pretwist_frame_resolution_class(u3, K, d, along):
    mesh = Mesh(intervals=K, degree=d)
    ok, frame, message = attempt(u3, mesh, along)
    error = collocation_frame_error(u3, mesh, along)
    if error > 2 * TOL:
        assert not ok, f"frame off by {error:.3g} reported as success"
        assert "mesh too coarse" in message and "frame" in message and "\n" not in message, message
        need = int(re.search(r"use at least (\d+) intervals", message).group(1))
        if need <= 120:
            ok2, frame2, message2 = attempt(u3, Mesh(intervals=need, degree=d), along)
            assert ok2, message2
            assert np.abs(frame2 - exact_tip_frame(u3, along)).max() <= TOL
    elif error < TOL / 2:
        assert ok, message
        assert np.abs(frame - exact_tip_frame(u3, along)).max() <= TOL / 2


def test_the_reported_case_u3_5_default_mesh():
    """The red team's input: u3 = 5 1/mm on the default mesh (tip frame off by 0.016) is not a success."""
    ok, _, message = attempt(5.0, Mesh(), False)
    assert not ok and "mesh too coarse" in message and "use at least" in message
