"""A load takes the same route through the core in both member kinds.

``prbcas.solve_beams`` and ``prbcas.spatial.solve_rods`` both check their loads with
``core.checks.wrench_rows``, sweep them with ``core.sweep.run_sweep`` (chunks → the kind's chunk
solver → ``ChunkResult``), send each load down ``core.fallback.solve_load`` (and, when the first rung
fails, ``core.fallback.rescue`` with the same rungs in the same order) and end with the kind's
``post_check``. The spies here call through to the real functions, so the results are real too.
"""

from __future__ import annotations

import numpy as np
import pytest

import prbcas
from prbcas.core import checks, fallback, sweep
from prbcas.planar import solvers as planar_solvers
from prbcas.planar import sweep as planar_sweep
from prbcas.spatial import solve as spatial_solve
from prbcas.spatial import solvers as spatial_solvers


@pytest.fixture
def route(monkeypatch):
    """Record the core functions a solve passes through, and fail the first rung of the ladder once."""
    calls = []

    def spy(module, name, label=None):
        real = getattr(module, name)

        def wrapper(*args, **kwargs):
            calls.append(label or name)
            return real(*args, **kwargs)

        monkeypatch.setattr(module, name, wrapper)

    # each kind imports the core's functions by name: spy on the names it calls
    from prbcas.planar import loads as planar_loads
    from prbcas.planar import solve as planar_solve
    from prbcas.spatial import loads as spatial_loads

    for module in (checks, planar_loads, spatial_loads):
        spy(module, "wrench_rows")
    for module in (sweep, planar_solve, spatial_solve):
        spy(module, "run_sweep")
    for module in (fallback, planar_sweep, spatial_solve, planar_solvers, spatial_solvers):
        for name in ("solve_load", "rescue"):
            if hasattr(module, name):
                spy(module, name)
    spy(fallback, "continuation")
    def failing_run(cls):
        real = cls.run

        def run(self, solver, z0, w, memo=None):
            a = real(self, solver, z0, w, memo)
            calls.append(f"run {solver}")
            first = not any(c.startswith("run ") for c in calls[:-1])  # since the record was cleared
            if np.any(w) and first:  # the first rung of a loaded problem fails once
                return fallback.Attempt(a.z, False, prbcas.Status.RESIDUAL_TOO_LARGE, f"{solver}: injected", 0)
            return a

        monkeypatch.setattr(cls, "run", run)

    for cls in (planar_solvers.Solvers, spatial_solvers.RodSolvers):
        failing_run(cls)
        real_post = cls.post_check

        def post_check(self, out, w, _real=real_post):
            calls.append("post_check")
            return _real(self, out, w)

        monkeypatch.setattr(cls, "post_check", post_check)
    return calls


def core_route(calls):
    """The calls of a loaded solve after its set-up (the unloaded solution is cached)."""
    return [c for c in calls if c in ("wrench_rows", "run_sweep", "solve_load", "rescue", "continuation",
                                      "post_check") or c.startswith("run ")]


def test_one_load_takes_the_same_route_in_both_kinds(route):
    beam, rod = prbcas.Beam.ctr_inner_tube(), prbcas.spatial.Rod.ctr_inner_tube()
    w = np.array([0.002, 0.003, 0.05])
    # the unloaded solutions first, so that only the loaded solve is recorded
    prbcas.solve_beams(beam, [[0.0, 0.0, 0.0]], solver="ipopt")
    prbcas.spatial.solve_rods(rod, [[0.0] * 6], solver="ipopt")
    route.clear()
    planar = prbcas.solve_beams(beam, [w], solver="ipopt")
    planar_route = core_route(route)
    route.clear()
    spatial = prbcas.spatial.solve_rods(rod, [[w[0], w[1], 0.0, 0.0, 0.0, w[2]]], solver="ipopt")
    spatial_route = core_route(route)
    assert planar.success.all() and spatial.success.all()
    # the same route: the checks, the sweep driver, the ladder (first rung fails, the other solver
    # from the guess succeeds: the guess is the unloaded state, so the unloaded rung is skipped),
    # then the kind's post-check
    expected = ["wrench_rows", "run_sweep", "solve_load", "run ipopt", "rescue", "run newton", "post_check"]
    assert planar_route == expected, planar_route
    assert spatial_route == expected, spatial_route
    # and the same answer in the plane (the spatial rod reproduces the planar model for in-plane loads)
    np.testing.assert_allclose(spatial.tip_positions[0, :2], planar.tip_positions[0], atol=1e-9 * beam.length)
