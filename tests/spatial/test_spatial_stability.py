"""Stability of spatial rod solutions (prbcas.spatial.stability, RodSolvers.post_check).

References, independent of the spatial stability code:

* energies Π = ∫ ½ (u − u0)ᵀK(u − u0) ds − F·p(S) computed here by quadrature of the curvature
  from the solution's frames (SciPy's rotation logarithm between neighbouring frames), and the planar
  energy ∫ m²/(2EI) ds − F·p(S) of ``prbcas.solve_beam`` (a minimiser that follows stable branches);
* Euler's π²EI/(4S²) for the straight cantilever and Timoshenko & Gere's lateral-torsional load
  P_cr = 4.013 √(EI_weak·GJ)/L² of a cantilever strip with a tip force at the centroid;
* CasADi's automatic derivatives of the spatial chain (``spatial_chain_functions``) for the
  closed-form tangent stiffness.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import prbcas
import prbcas.spatial.solve as spatial_solve
from prbcas.core.status import Status
from prbcas.spatial import Rod, SpatialLoadSet, fit_prb, solve_rod, solve_rods, spatial_chain_functions
from prbcas.spatial.collocation import discretise_rod
from prbcas.spatial.rotations import BASE_FRAME
from prbcas.spatial.solvers import solvers_for
from prbcas.spatial.stability import ChainTangent, joint_stiffness, load_term_bounds

EI, L = 100.0, 100.0
ROD = Rod(L, EI, EI / 1.33)
P_EULER = np.pi**2 * EI / (4 * L**2)
STRIP = Rod(L, (1.0, 100.0), 1.5)  # EI1/EI2 = 1/100: weak about d1; stiff plane x–y
P_LTB = 4.013 * np.sqrt(1.0 * 1.5) / L**2


def rod_energy(sol, samples=4000) -> float:
    """Π by the midpoint rule on the curvature log(R_iᵀR_{i+1})/Δs of the solution's frames."""
    s = np.linspace(0.0, sol.rod.length, samples + 1)
    R = sol.frames(s)
    u = Rotation.from_matrix(np.swapaxes(R[:-1], 1, 2) @ R[1:]).as_rotvec() / np.diff(s)[:, None]
    mid = 0.5 * (s[:-1] + s[1:])
    du = u - sol.rod.curvature(mid)
    bending = 0.5 * np.sum(sol.rod.stiffness(mid) * du * du, axis=1) @ np.diff(s)
    return float(bending - sol.wrench[:3] @ sol.tip_position)


def beam_energy(sol, samples=4000) -> float:
    """Planar Π = ∫ m²/(2EI) ds − F·p(S) of a ``prbcas.solve_beam`` solution (straight uniform beam)."""
    s = np.linspace(0.0, sol.beam.length, samples + 1)
    mid = 0.5 * (s[:-1] + s[1:])
    m = sol.moment(mid)
    return float(np.sum(m * m / (2 * sol.beam.EI(mid)) * np.diff(s)) - sol.wrench[:2] @ sol.tip_position)


def test_tangent_stiffness_is_casadis():
    """The closed-form A = K − ∂(Jᵀw)/∂φ, residual and tip Jacobian equal CasADi's AD of the chain."""
    rng = np.random.default_rng(3)
    for n in (1, 4, 12):
        l, k, phi0 = rng.uniform(1, 3, n), rng.uniform(1, 5, (n, 3)), rng.normal(0, 0.2, (n, 3))
        chain = ChainTangent(l, k, phi0, BASE_FRAME)
        f = spatial_chain_functions(n)
        par = np.concatenate([l, k.ravel(), phi0.ravel(), np.zeros(3)])
        for scale in (1e-6, 0.3, 1.2):
            phi, w = rng.normal(0, scale, (n, 3)), rng.normal(0, 1, 6)
            A, r, Jp, Jw = chain.tangent(phi, w)
            A_ref = np.asarray(f["residual_jacobian"](phi.ravel(), w, par))
            J_ref = np.asarray(f["jacobian"](phi.ravel(), par))
            assert np.abs(A - A_ref).max() <= 1e-13 * np.abs(A_ref).max()
            assert np.allclose(r, np.asarray(f["residual"](phi.ravel(), w, par)).ravel(), rtol=0, atol=1e-13)
            assert np.allclose(np.hstack(list(Jp)), J_ref[:3], rtol=0, atol=1e-13)
            assert np.allclose(np.hstack(list(Jw)), J_ref[3:], rtol=0, atol=1e-13)


def test_load_term_bound_holds():
    """‖K − A‖₂ <= |F|‖a‖₂ + |M|‖b‖₂ at any configuration (what lets small loads skip the test)."""
    rng = np.random.default_rng(4)
    n = 8
    l = rng.uniform(0.5, 2, n)
    chain = ChainTangent(l, np.ones((n, 3)), np.zeros((n, 3)), BASE_FRAME)
    fa, fb = load_term_bounds(l)
    for _ in range(200):
        phi = rng.normal(0, 1.0, (n, 3))
        w = rng.normal(0, 1, 6) * rng.uniform(0, 1, 6)
        B = np.eye(3 * n) - chain.tangent(phi, w)[0]
        assert np.linalg.norm(B, 2) <= np.linalg.norm(w[:3]) * fa + np.linalg.norm(w[3:]) * fb


def test_joint_stiffness_is_the_compliance_between_link_midpoints():
    l = np.array([2.0, 3.0, 5.0])
    k = joint_stiffness(Rod(10.0, (4.0, 6.0), 3.0), l)
    for a, K in enumerate((4.0, 6.0, 3.0)):
        assert np.allclose(k[:, a], [2 * K / l[0], 2 * K / (l[0] + l[1]), 2 * K / (l[1] + l[2])], rtol=1e-13)
    k = joint_stiffness(Rod(10.0, "1 + s", 1.0), l)  # ∫ ds/(1 + s) = log((1 + b)/(1 + a))
    spans = [(0.0, 1.0), (1.0, 3.5), (3.5, 7.5)]
    assert np.allclose(k[:, 0], [1 / np.log((1 + b) / (1 + a)) for a, b in spans], rtol=1e-10)


def test_continuum_fill_uses_the_rule_of_the_fitted_joints():
    """Item 6: a uniform rod's undetermined twist is filled with k_1 = 2GJ/l_1, k_i = 2GJ/(l_{i−1} + l_i),
    and equals Eq. (14)'s fit of the same joints under pure twisting moments."""
    rod = Rod(30.0, 50.0, 40.0)
    l = np.array([6.0, 10.0, 14.0])
    bending = SpatialLoadSet([[0, 0, 0, 0, 0.3, 0], [0, 0, 0, 0, 0, 0.4], [0, 0, 0, 0, -0.2, 0.1]])
    filled = fit_prb(rod, bending, 3, lengths=l, undetermined="continuum")
    assert {tuple(a) for a in filled.info["undetermined"]} == {(1, "twist"), (2, "twist"), (3, "twist")}
    assert np.allclose(filled.stiffness[:, 2], [2 * 40 / 6, 2 * 40 / 16, 2 * 40 / 24], rtol=1e-12)
    twisted = fit_prb(rod, SpatialLoadSet([[0, 0, 0, 0.3, 0, 0], [0, 0, 0, -0.5, 0, 0]]), 3, lengths=l,
                      undetermined="continuum")
    assert np.allclose(filled.stiffness[:, 2], twisted.stiffness[:, 2], rtol=1e-8)


@pytest.mark.parametrize("solver", ["ipopt", "newton"])
def test_compressed_rod_past_buckling_takes_the_buckled_branch(solver):
    """3× Euler: the straight state (Π = 3P_E·L = 7.402) is not returned; the stable buckled one is,
    with the planar elastica's energy (3.285) and tip, in one plane through the load axis."""
    w = [-3 * P_EULER, 0, 0, 0, 0, 0]
    sol = solve_rod(ROD, w, solver=solver)
    assert sol.success and sol.status is Status.SUCCESS_STABILISED, sol.message
    assert "symmetry-breaking" in sol.message
    straight = 3 * P_EULER * L
    buckled = rod_energy(sol)
    planar = prbcas.solve_beam(prbcas.Beam(L, EI), [-3 * P_EULER, 1e-9, 0])
    assert planar.success
    assert abs(straight - 7.402) < 1e-3 and abs(buckled - 3.285) < 1e-3
    assert abs(buckled - beam_energy(planar)) <= 1e-6 * straight
    tip = sol.tip_position
    assert abs(tip[0] - planar.tip_position[0]) <= 1e-6 * L
    assert abs(np.hypot(tip[1], tip[2]) - abs(planar.tip_position[1])) <= 1e-6 * L
    lateral = sol.shape(np.linspace(0, L, 21))[:, 1:]
    assert np.linalg.matrix_rank(lateral, tol=1e-8 * L) == 1  # planar buckling


@pytest.mark.parametrize("factor", [0.7, 0.99])
def test_compressed_rod_below_buckling_stays_straight(factor):
    sol = solve_rod(ROD, [-factor * P_EULER, 0, 0, 0, 0, 0], solver="newton")
    assert sol.status is Status.SUCCESS
    assert np.allclose(sol.tip_position, [L, 0, 0], rtol=0, atol=1e-9 * L)


def test_just_past_buckling_is_stabilised():
    """1 % above Euler's load (outside the decision band of 2e-4): the straight state is replaced."""
    sol = solve_rod(ROD, [-1.01 * P_EULER, 0, 0, 0, 0, 0], solver="newton")
    assert sol.status is Status.SUCCESS_STABILISED
    assert rod_energy(sol) < 1.01 * P_EULER * L
    assert np.hypot(*sol.tip_position[1:]) > 0.05 * L


def test_strip_below_lateral_torsional_buckling_stays_in_plane():
    sol = solve_rod(STRIP, [0, 0.7 * P_LTB, 0, 0, 0, 0])
    assert sol.status is Status.SUCCESS
    assert abs(sol.tip_position[2]) <= 1e-9 * L


@pytest.mark.parametrize("factor", [1.5, 3.0])
def test_strip_past_lateral_torsional_buckling_is_not_the_in_plane_state(factor):
    """At 1.5× and 3× Timoshenko's load the in-plane state (energy from the planar solver) is not
    returned as success: a stable out-of-plane state of lower energy is."""
    P = factor * P_LTB
    sol = solve_rod(STRIP, [0, P, 0, 0, 0, 0])
    in_plane = prbcas.solve_beam(prbcas.Beam(L, 100.0), [0, P, 0])
    assert in_plane.success
    if not sol.success:
        assert sol.status is Status.UNSTABLE and np.isnan(sol.z).all()
        return
    assert sol.status is Status.SUCCESS_STABILISED
    assert abs(sol.tip_position[2]) > 0.05 * L
    assert rod_energy(sol) < beam_energy(in_plane) - 1e-3 * P * L


def test_sweep_never_seeds_from_an_unstable_state(monkeypatch):
    """Compressions 0.5 … 3× Euler in one sweep: each load starts from the unloaded state or from a
    returned (stable) solution; past buckling every row is the buckled branch (the planar energy)."""
    factors = np.array([0.5, 0.9, 1.5, 2.0, 3.0])
    loads = SpatialLoadSet(np.column_stack([-factors * P_EULER, np.zeros((5, 5))]))
    seeds = []
    original = spatial_solve.solve_load

    def spy(sv, w, guess, z_unloaded, solver, *, previous=None, memo=None):
        seeds.append((np.array(w), np.array(guess if previous is None else previous), z_unloaded))
        return original(sv, w, guess, z_unloaded, solver, previous=previous, memo=memo)

    monkeypatch.setattr(spatial_solve, "solve_load", spy)
    batch = solve_rods(ROD, loads)
    assert batch.success.all()
    assert [batch.status[i] for i in range(3)] == [Status.SUCCESS] * 2 + [Status.SUCCESS_STABILISED]
    for w, seed, z_unloaded in seeds:
        rows = [i for i in range(5) if np.array_equal(batch.Z[i], seed)]
        assert np.array_equal(seed, z_unloaded) or rows, f"load {w[0]:.4g} seeded from a state not returned"
    for i, f in enumerate(factors):
        sol = batch[i]
        if f < 1:
            assert np.allclose(sol.tip_position, [L, 0, 0], atol=1e-9 * L)
            continue
        planar = prbcas.solve_beam(prbcas.Beam(L, EI), [-f * P_EULER, 1e-9, 0])
        assert abs(rod_energy(sol) - beam_energy(planar)) <= 1e-6 * f * P_EULER * L


def test_with_a_moment_the_test_is_quasi_static():
    """A twisting moment on the straight rod: the symmetric part of the chain's tangent stiffness
    (CasADi's) is indefinite, yet every eigenvalue has a positive real part: SUCCESS (quasi-static)."""
    w = np.array([0, 0, 0, 5.0, 0, 0])
    sol = solve_rod(ROD, w, solver="newton")
    assert sol.status is Status.SUCCESS
    test = solvers_for(discretise_rod(ROD)).stability
    phi = test.configuration(sol.z)
    n = test.links
    par = np.concatenate([test.chain.l, test.chain.k.ravel(), test.chain.phi0.ravel(), np.zeros(3)])
    A = np.asarray(spatial_chain_functions(n)["residual_jacobian"](phi.ravel(), w, par))
    assert np.linalg.eigvalsh(0.5 * (A + A.T))[0] < 0
    assert np.linalg.eigvals(A).real.min() > 0


def test_compression_with_a_small_moment_is_stabilised_too():
    sol = solve_rod(ROD, [-3 * P_EULER, 0, 0, 0, 0.01, 0], solver="newton")
    assert sol.success
    assert sol.status in (Status.SUCCESS, Status.SUCCESS_STABILISED)
    assert sol.tip_position[0] < 0  # the buckled branch (the straight-ish one has x ≈ L)


def test_stable_loads_are_unchanged(monkeypatch):
    """The check leaves stable loads bitwise as the ladder returned them."""
    rod = Rod.ctr_inner_tube()
    loads = SpatialLoadSet.spherical(f=(0, 0.0075, 2), directions=6, m=(0, 0.2, 2))
    with_check = solve_rods(rod, loads)
    import prbcas.spatial.stability as stability

    monkeypatch.setattr(stability.RodStability, "assess", lambda self, z, w, newton_steps=2: stability.Verdict(True))
    without = solve_rods(rod, loads)
    assert with_check.success.all()
    assert np.array_equal(with_check.Z, without.Z)


def test_chain_is_placed_as_the_fit_places_its_joints():
    """The test's chain configuration (quaternions) is fit.chain_configuration's (matrices)."""
    from prbcas.spatial.fit import chain_configuration

    rod = Rod.ctr_inner_tube()
    sol = solve_rod(rod, [0.004, -0.003, 0.005, 0.05, -0.1, 0.08])
    test = solvers_for(discretise_rod(rod), None).stability
    phi, _ = chain_configuration(sol, np.full(test.links, rod.length / test.links), rod.length)
    mine, frames = test.configuration(sol.z, frames=True)
    assert np.allclose(mine, phi, rtol=0, atol=1e-13)
    A, r, _, _ = test.chain.tangent(mine, sol.wrench, frames)  # the links' frames as given, or rebuilt
    A2, r2, _, _ = test.chain.tangent(mine, sol.wrench)
    assert np.allclose(A, A2, rtol=0, atol=1e-12 * np.abs(A).max()) and np.allclose(r, r2, rtol=0, atol=1e-12)
