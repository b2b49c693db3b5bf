"""Solver failure and numerics (issues 8 and 15, causes 7 and 8): fits on partly failed solves,
no unstable or unresolved equilibrium marked success, meshes beyond the solver or memory refused
before allocating, members the mesh cannot resolve refused with the mesh that would.
"""

from __future__ import annotations

import numpy as np
import pytest

import prbcas
from prbcas import Beam, LoadSet, Mesh, fit_prb, solve_beam, solve_beams


def test_fit_uses_converged_loads_and_counts_the_failed():
    """Loads marked failed are left out of Eq. (14) and counted, in fit_prb and evaluate."""
    beam = Beam(30.0, 40.0, 1 / 60)
    loads = LoadSet.polar(f=(0.0, 0.05, 3), psi=(0.0, 2 * np.pi, 7), m=(-0.5, 0.5, 3))
    sol = solve_beams(beam, loads)
    assert sol.n_failed == 0
    failed = np.zeros(len(loads), bool)
    failed[[3, 10, 11, 40]] = True
    sol.success = sol.success & ~failed
    sol.Z = np.where(failed[:, None], np.nan, sol.Z)
    sol.status = ["forced failure" if f else s for f, s in zip(failed, sol.status)]
    model = fit_prb(beam, dof=3, solution=sol)
    reference = fit_prb(beam, loads.subset(~failed), dof=3)
    np.testing.assert_allclose(model.stiffness, reference.stiffness, rtol=1e-9)
    assert model.info["n_failed"] == 4 and model.info["n_loads"] == len(loads) - 4
    errors = prbcas.evaluate(model, beam, solution=sol)
    assert errors["n_failed_continuum"] == 4 and errors["n_used"] <= len(loads) - 4
    assert all(np.isfinite(errors[k]) for k in ("e_x", "e_y", "e_theta", "e_fx", "e_fy", "e_m"))
    sol.success[:] = False
    with pytest.raises(ValueError, match="continuum solves failed"):
        fit_prb(beam, dof=3, solution=sol)


# -- bugs this suite found in the continuum solver (fixed: a-posteriori stability and resolution checks)
def test_newton_does_not_return_an_unstable_equilibrium():
    beam = Beam.catheter()  # EI = 17.185 N·mm², S = 50 mm: Euler load π²EI/(4S²) = 0.017 N
    w = [-0.1, 1e-4, 0.0]  # axial compression 6× the Euler load, a small lateral force
    from prbcas.planar.collocation import discretise

    col = discretise(beam)
    newton = solve_beam(beam, w, solver="newton")
    ipopt = solve_beam(beam, w, solver="ipopt")
    assert newton.success and ipopt.success
    eig_newton = np.linalg.eigvalsh(np.array(col.hessian(newton.z, w))).min()
    assert np.linalg.eigvalsh(np.array(col.hessian(ipopt.z, w))).min() > 0  # IPOPT: a minimum
    # a success must be a stable equilibrium: the energy Hessian positive definite (and the solvers agree)
    assert eig_newton > 0, f"Newton's solution is a saddle (min eigenvalue {eig_newton:.3g})"
    assert np.abs(newton.tip - ipopt.tip).max() < 1e-9 * beam.length
    assert newton.status is prbcas.Status.SUCCESS_STABILISED and "unstable" in newton.message


def test_unresolved_deformation_is_not_marked_success():
    beam = Beam(50.0, 17.185)
    theta = 291.0  # pure end moment: exact circle θ(s) = m·s/EI
    m = theta * 17.185 / 50.0
    sol = solve_beam(beam, [0.0, 0.0, m])
    R = 17.185 / m
    exact = np.array([R * np.sin(theta), R * (1 - np.cos(theta))])
    accurate = np.abs(sol.tip[:2] - exact).max() <= 1e-6 * beam.length
    assert accurate or not sol.success, f"success with a tip error of {np.abs(sol.tip[:2] - exact).max():.3g} mm"
    assert not sol.success and sol.status is prbcas.Status.MESH_TOO_COARSE
    fine = solve_beam(beam, [0.0, 0.0, m], mesh=Mesh(160, 6))  # 1.8 rad per interval: resolved
    assert fine.success and np.abs(fine.tip[:2] - exact).max() <= 1e-6 * beam.length


# -- cause 7: mesh limits ----------------------------------------------------------------------------------
@pytest.mark.parametrize("make, fragment", [
    (lambda: Mesh(16, 10), "mesh degree must be an integer in [1, 9]"),
    (lambda: Mesh(16, 11), "CasADi's Legendre collocation supports degree <= 9"),
    (lambda: Mesh(30000, 5), "needs about"),
    (lambda: Mesh(100000, 9), "at most 2 GiB"),
    (lambda: Mesh(100000, 2), "use intervals*degree <= 134217"),  # variant: the bound is on K·d, not on K
    (lambda: Mesh(100001, 1), "mesh intervals must be an integer in [1, 100000]"),
], ids=["degree 10", "degree 11", "30000x5", "100000x9", "100000x2", "100001x1"])
def test_meshes_beyond_the_solver_or_memory_are_refused_before_allocating(make, fragment):
    with pytest.raises(ValueError) as info:
        make()
    assert fragment in str(info.value)


def test_the_mesh_memory_bound_follows_its_documented_formula():
    import re

    with pytest.raises(ValueError, match=r"use intervals\*degree <= (\d+)") as info:
        Mesh(100000, 9)
    n_max = int(re.search(r"<= (\d+)", str(info.value)).group(1))
    a, b = Mesh.BYTES_PER_UNKNOWN_SQUARED, Mesh.BYTES_PER_UNKNOWN
    assert a * n_max**2 + b * n_max <= Mesh.MEMORY_BUDGET < a * (n_max + 1) ** 2 + b * (n_max + 1)
    k = n_max // 9
    m = Mesh(k, 9)  # the largest mesh of degree 9 accepted, and one more interval is refused
    assert m.memory_estimate() == a * (9 * k) ** 2 + b * 9 * k
    with pytest.raises(ValueError, match="needs about"):
        Mesh(k + 1, 9)


# -- cause 8: large curvature --------------------------------------------------------------------------------
@pytest.mark.parametrize("length, curvature", [(5.0, 1e5), (5.0, 1e10), (5.0, 1e300), (4.0, "exp(exp(s))"),
                                               (5.0, -1e5), (5.0, "1e5*sin(s)")],
                         ids=["1e5", "1e10", "1e300", "exp(exp(s))", "-1e5", "1e5 sin(s)"])
def test_a_member_the_mesh_cannot_resolve_is_refused_with_the_reason(length, curvature):
    """Issue: `RuntimeError: the unloaded shape could not be solved` as a traceback."""
    with pytest.raises(ValueError, match="turns by .* rad within one mesh interval.*no mesh within the limits"):
        solve_beam(Beam(length, 1.0, curvature), [0.0, 0.0, 0.0])


def test_the_suggested_mesh_solves_the_member_it_was_suggested_for():
    """Variant: 400 rad on 16 intervals is refused with a mesh size that then solves (closed form:
    under a pure moment m the tip angle is κ·S + m·S/EI)."""
    beam = Beam(5.0, 1.0, 80.0)
    with pytest.raises(ValueError, match=r"use at least (\d+) intervals") as info:
        solve_beam(beam, [0.0, 0.0, 0.01])
    import re

    need = int(re.search(r"use at least (\d+) intervals", str(info.value)).group(1))
    sol = solve_beam(beam, [0.0, 0.0, 0.01], mesh=Mesh(need, 5))
    assert sol.success
    assert abs(sol.tip[2] - (80.0 * 5.0 + 0.01 * 5.0)) < 1e-9 * 400.0
    radius = 1.0 / (80.0 + 0.01)  # constant curvature: the tip lies on a circle
    phi = 5.0 / radius
    # a success promises the tip to the resolution tolerance (ContinuumOptions.resolution_tol·S)
    tol = prbcas.ContinuumOptions().resolution_tol * 5.0
    np.testing.assert_allclose(sol.tip[:2], [radius * np.sin(phi), radius * (1 - np.cos(phi))], rtol=0, atol=tol)
