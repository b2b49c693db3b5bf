"""The spatial Algorithm 2 (fit_prb) and evaluate under loads along the rod.

A straight rod (S = 50 mm, EI = 1000 N·mm², GJ = 800 N·mm²) under its weight along three directions, an
out-of-plane point force at 60 % of its length and tip loads (a force, and moments about the axis, which
alone twist it). References: Eq. (14)'s stationarity Σ_q (k Δφ^q − τ^q) Δφ^q = 0 with τ^q the joint torques
of all loads by the independent virtual work of test_spatialfit_loads_equilibrium (central differences,
~1e-12 relative); the tip-only fit computed here step by step as before loads along the rod existed.
"""

import numpy as np
import pytest
from test_spatialfit_loads_equilibrium import loads_on_segments, virtual_work_torques

from prbcas.spatial import Rod, SpatialLoadSet, SpatialPRBModel, evaluate, fit_prb, solve_rods
from prbcas.spatial.fit import chain_configuration, continued_configuration

ROD = Rod(50.0, 1000.0, 800.0)
DIRECTIONS = np.array([[0.0, -1.0, 0.0], [0.0, -0.5, -np.sqrt(3) / 2], [0.5, 0.0, -np.sqrt(3) / 2]])


def loads_along():
    W, Q, P = [], [], []
    for d in DIRECTIONS:
        for g in (0.004, 0.008):
            for mx in (-2.0, 2.0):
                W.append([0.0, 0.1, 0.0, mx, 0.0, 0.0])
                Q.append(g * d)
                P.append([0.0, 0.0, 0.03, 0.0, 0.0, 0.0])
    return SpatialLoadSet(np.array(W), point_loads={30.0: np.array(P)}, distributed=np.array(Q))


@pytest.fixture(scope="module")
def solved():
    loads = loads_along()
    sol = solve_rods(ROD, loads)
    assert sol.success.all()
    return loads, sol


def test_eq14_uses_the_torques_of_all_loads_and_the_model_records_its_joint_arcs(solved):
    loads, sol = solved
    model = fit_prb(ROD, loads, 3, solution=sol)
    assert model.info["loads_along_member"] is True
    assert model.info["joint_arc_lengths"] == pytest.approx([0.0, 50 / 3, 100 / 3, 50.0], abs=1e-12)
    phi, _ = chain_configuration(sol, model.lengths, ROD.length)
    dphi = (phi - model.phi0[None]).reshape(len(loads), -1)
    P, Q = loads.point_loads[30.0], loads.distributed
    tau = np.array([virtual_work_torques(model, phi[q], loads_on_segments(
        model, loads.wrenches[q], [(30.0, *P[q])], lambda s, c=Q[q]: c)) for q in range(len(loads))])
    k = model.stiffness.ravel()
    stationarity = ((k[None] * dphi - tau) * dphi).sum(axis=0)
    assert np.abs(stationarity).max() <= 1e-8 * np.abs(tau * dphi).sum(axis=0).max()
    # a fit that ignored the loads along the rod (the tip wrench's torques only) is a different model
    tip_only = (np.array([model.torques(phi[q], loads.wrenches[q]).ravel() for q in range(len(loads))]) * dphi)
    assert np.abs(tip_only.sum(axis=0) / (dphi**2).sum(axis=0) - k).max() > 0.1 * k.min()


def test_end_to_end_errors_under_weight_and_an_out_of_plane_point_load_fall_with_dof(solved):
    loads, sol = solved
    results = {}
    for n in (2, 3, 5):
        model = fit_prb(ROD, loads, n, solution=sol)
        e = evaluate(model, ROD, loads, solution=sol, details=True)
        assert e["n_used"] == len(loads) and e["n_unstable"] == 0
        results[n] = e
    # measured (percent): e_x + e_y + e_z 0.58 / 0.27 / 0.10, e_dir 7.2 / 3.5 / 1.4, e_q 4.2 / 2.4 / 1.1,
    # e_m 37 / 18 / 6.3 for 2 / 3 / 5 joints
    pos = {n: e["e_x"] + e["e_y"] + e["e_z"] for n, e in results.items()}
    assert pos[2] > pos[3] > pos[5] and pos[5] < 0.15
    for key, bound in (("e_dir", 2.0), ("e_q", 1.5), ("e_m", 10.0)):
        assert results[2][key] > results[3][key] > results[5][key] and results[5][key] < bound
    Q = np.linalg.norm(loads.distributed, axis=1) * ROD.length
    assert results[5]["normalisers"]["Q_max"] == pytest.approx(Q.max(), rel=1e-8)
    per = results[5]["per_load"]
    assert np.allclose(per["q_magnitude_estimate"], Q, rtol=0.05)  # the weight read from the deflection


def test_a_solution_for_other_loads_along_the_rod_is_refused(solved):
    loads, sol = solved
    other = SpatialLoadSet(loads.wrenches, point_loads={30.0: 2 * loads.point_loads[30.0]},
                           distributed=loads.distributed)
    with pytest.raises(ValueError, match="other loads along the rod"):
        fit_prb(ROD, other, 3, solution=sol)
    with pytest.raises(ValueError, match="other loads along the rod"):
        fit_prb(ROD, SpatialLoadSet(loads.wrenches), 3, solution=sol)


def test_tip_only_fits_are_unchanged_bit_for_bit():
    W = np.array([[0.0, 0.5, 0.0, 2.0, 0.0, 0.0], [0.3, 0.0, -0.4, 0.0, 1.0, -2.0], [0.0, -0.2, 0.5, -1.0, 0.0, 1.0]])
    sol = solve_rods(ROD, W)
    n, S = 3, ROD.length
    l = np.full(n, S / n)  # the tip-only fit, step by step (Eq. 10 IK, Eq. 7 torques, Eq. 14)
    phi0, tip_offset, _ = continued_configuration(sol.unloaded, l, S)
    phi, _ = chain_configuration(sol, l, S)
    dphi = phi - phi0[None]
    tau = SpatialPRBModel(l, np.ones((n, 3)), phi0, tip_offset).torques(phi, W).reshape(-1, n, 3)
    k = (tau * dphi).sum(axis=0) / (dphi**2).sum(axis=0)
    for loads in (W, SpatialLoadSet(W)):
        model = fit_prb(ROD, loads, n, solution=sol)
        assert np.array_equal(model.stiffness, k) and np.array_equal(model.phi0, phi0)
        assert "loads_along_member" not in model.info
    e = evaluate(model, ROD, W, solution=sol, details=True)
    assert np.array_equal(e["per_load"]["wrench_estimate"], model.estimate_wrench(e["per_load"]["q_ik"]))
    assert np.array_equal(e["per_load"]["q_eq"], model.equilibrium(W, guess=e["per_load"]["q_ik"]).phi)
    assert "e_q" not in e
    # a zero point load changes the fit by round-off only
    zero = fit_prb(ROD, SpatialLoadSet(W, point_loads={20.0: np.zeros(6)}), n)
    assert np.allclose(zero.stiffness, k, rtol=1e-9, atol=0)


def test_a_weight_only_set_has_no_tip_wrench_errors_and_reads_the_weight():
    Q = np.array([[0.0, -0.006, 0.0], [0.0, 0.0, -0.006], [0.0, -0.003, -0.003], [0.003, -0.003, 0.0]])
    loads = SpatialLoadSet(np.zeros((4, 6)), distributed=Q)
    model = fit_prb(ROD, loads, 3, undetermined="continuum")  # no load twists the rod
    assert [a for _, a in model.info["undetermined"]] == ["twist"] * 3
    e = evaluate(model, ROD, loads)
    assert e["e_f"] is None and e["e_m"] is None and e["normalisers"]["F_max"] is None
    assert 0 < e["e_q"] < 0.2 and e["n_used"] == 4  # measured 0.070 %
