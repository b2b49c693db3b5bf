"""The planar PRB chain under loads along the member, against an independent equilibrium solve.

The reference places each load on the chain itself (its own forward kinematics in NumPy, the arcs of
the joints the cumulative link lengths), takes the joint torques from the geometric Jacobian of each
load point (τ_i = (ẑ × (r − r_{i−1}))·f + m for the joints before the point), integrates a distributed
force with its own Gauss rule (20 nodes per link), and solves K(φ − φ0) = τ(φ) with scipy.optimize.root.
"""

import numpy as np
import pytest
from numpy.polynomial import legendre
from scipy.optimize import root

from prbcas import LoadSet, PRBModel
from prbcas.core.member_loads import PLANAR, one_load
from prbcas.planar.chain.member_loads import load_torques


def model(base_length=0.0):
    return PRBModel([12.0, 10.0, 9.0, 9.0], [60.0, 45.0, 35.0, 25.0], [0.1, 0.05, -0.02, 0.0],
                    tip_offset=0.03, base_length=base_length)


def chain_points(m, phi):
    theta = np.cumsum(phi)
    steps = m.lengths[:, None] * np.column_stack([np.cos(theta), np.sin(theta)])
    return np.vstack([[m.base_length, 0.0], [m.base_length, 0.0] + np.cumsum(steps, axis=0)]), theta


def locate(m, s):
    sigma = m.base_length + np.concatenate([[0.0], np.cumsum(m.lengths)])
    j = int(np.clip(np.searchsorted(sigma, s, side="left"), 1, m.dof))
    return j, (s - sigma[j - 1]) / (sigma[j] - sigma[j - 1])


def reference_torques(m, phi, tip, points=(), q=None, nodes=20):
    """τ of the tip wrench, point wrenches [(s, fx, fy, mz)] and a distributed force q(s) -> (qx, qy)."""
    P, theta = chain_points(m, phi)
    tau = np.zeros(m.dof)

    def force_at(j, t, f, mz):
        r = P[j - 1] + t * (P[j] - P[j - 1])
        for i in range(j):
            d = r - P[i]
            tau[i] += d[0] * f[1] - d[1] * f[0] + mz

    force_at(m.dof, 1.0, tip[:2], tip[2])
    for s, fx, fy, mz in points:
        force_at(*locate(m, s), (fx, fy), mz)
    if q is not None:
        x, w = legendre.leggauss(nodes)
        sigma = m.base_length + np.concatenate([[0.0], np.cumsum(m.lengths)])
        for j in range(1, m.dof + 1):
            a, b = sigma[j - 1], sigma[j]
            for xi, wi in zip(x, w):
                s = a + (b - a) * (xi + 1) / 2
                force_at(j, (s - a) / (b - a), np.asarray(q(s)) * wi * (b - a) / 2, 0.0)
    return tau


def reference_equilibrium(m, tip, points=(), q=None, start=None):
    def residual(phi):
        return m.stiffness * (phi - m.phi0) - reference_torques(m, phi, tip, points, q)

    out = root(residual, m.phi0 if start is None else start, method="hybr", tol=1e-14)
    assert np.abs(residual(out.x)).max() < 1e-10  # (hybr may report xtol "too small" at round-off)
    return out.x


TIP = np.array([0.05, 0.25, 0.8])
POINTS = [(7.5, 0.1, -0.3, 0.5), (22.0, -0.2, 0.15, 0.0), (31.0, 0.0, 0.2, -0.4)]
Q = (0.004, -0.01)


@pytest.mark.parametrize("base_length", [0.0, 3.0])
def test_point_and_distributed_loads_match_an_independent_solve(base_length):
    m = model(base_length)
    points = [(s + base_length, *w) for s, *w in POINTS]
    eq = m.equilibrium(TIP, point_loads=points, distributed=Q)
    ref = reference_equilibrium(m, TIP, points, lambda s: Q)
    assert eq.success and eq.stable
    np.testing.assert_allclose(eq.phi, ref, rtol=0, atol=1e-8)
    P, _ = chain_points(m, ref)
    np.testing.assert_allclose(eq.tip[:2], P[-1], rtol=0, atol=1e-8 * m.total_length)


def test_distributed_profile_and_load_set_batch():
    m = model()
    profile = ("0.01*(1 - s/40)", "-0.02*s/40")
    W = np.array([[0.0, 0.1, 0.0], [0.1, -0.2, 0.4], [0.0, 0.0, 0.0]])
    pts = {12.0: np.array([[0.0, 0.2, 0.0], [0.1, 0.0, -0.3], [0.0, -0.4, 0.0]])}
    eq = m.equilibrium(LoadSet(W, point_loads=pts, distributed=profile))
    for i in range(3):
        ref = reference_equilibrium(m, W[i], [(12.0, *pts[12.0][i])],
                                    lambda s: (0.01 * (1 - s / 40), -0.02 * s / 40))
        np.testing.assert_allclose(eq.phi[i], ref, rtol=0, atol=1e-8)
    assert np.all(eq.success)


def test_torques_are_minus_the_gradient_of_the_load_potential():
    m = model(2.0)
    points = [(s + 2.0, *w) for s, *w in POINTS]
    layout, p = one_load(float(m.total_length), PLANAR, TIP, points, Q)
    x, w = legendre.leggauss(30)

    def load_potential(phi):  # −Σ f·r − Σ m θ − ∫ q·r ds, from the chain's symbolic joints (CasADi)
        J = m.joints(phi)[1:]  # end of base, joints 2..n, tip
        theta = np.cumsum(phi)
        V = -TIP[:2] @ J[-1] - TIP[2] * (theta[-1] + m.tip_offset)
        sigma = 2.0 + np.concatenate([[0.0], np.cumsum(m.lengths)])
        for s, fx, fy, mz in points:
            j, t = locate(m, s)
            V -= np.dot([fx, fy], J[j - 1] + t * (J[j] - J[j - 1])) + mz * theta[j - 1]
        for j in range(1, m.dof + 1):
            a, b = sigma[j - 1], sigma[j]
            t = (x + 1) / 2
            r = J[j - 1] + t[:, None] * (J[j] - J[j - 1])
            V -= (w * (b - a) / 2) @ (r @ np.asarray(Q))
        return V

    phi = m.phi0 + np.array([0.3, -0.2, 0.5, 0.1])
    h = 1e-5
    fd = np.array([-(load_potential(phi + h * e) - load_potential(phi - h * e)) / (2 * h) for e in np.eye(m.dof)])
    tau = load_torques(m, phi, layout, p)
    scale = np.abs(tau).max()
    np.testing.assert_allclose(tau, fd, rtol=0, atol=1e-8 * scale)  # central difference: O(h²) ≈ 1e-10
    np.testing.assert_allclose(tau, reference_torques(m, phi, TIP, points, lambda s: Q), rtol=0, atol=1e-12 * scale)


def test_tip_only_unchanged_and_a_zero_point_load_changes_nothing():
    m = model()
    W = np.array([[0.1, 0.3, 1.0], [-0.5, 0.2, 0.0], [0.0, -1.5, 2.0]])
    base = m.equilibrium(W)
    same = m.equilibrium(LoadSet(W))
    for name in ("phi", "residual", "tip", "energy"):
        np.testing.assert_array_equal(getattr(same, name), getattr(base, name))
    zero = m.equilibrium(LoadSet(W, point_loads={15.0: np.zeros(3)}, distributed=(0.0, 0.0)))
    np.testing.assert_allclose(zero.phi, base.phi, rtol=0, atol=1e-12)
    np.testing.assert_allclose(zero.energy, base.energy, rtol=1e-12, atol=1e-12)
    assert [str(s) for s in zero.status] == [str(s) for s in base.status]
    one = m.equilibrium(W[0], point_loads=[(15.0, 0.0, 0.0, 0.0)])
    np.testing.assert_allclose(one.phi, base.phi[0], rtol=0, atol=1e-12)


@pytest.mark.parametrize("branch", ["history", "lowest-energy"])
def test_branch_rules_and_stability_under_a_heavy_distributed_load(branch):
    # a load that folds the chain back: V is not convex, the continuation runs; the answer is stable
    m = model()
    q = (0.0, -0.25)
    eq = m.equilibrium([0.0, 0.0, 0.0], distributed=q, branch=branch, point_loads=[(20.0, -1.0, 0.0, 0.0)])
    assert eq.success and eq.stable
    ref = reference_equilibrium(m, np.zeros(3), [(20.0, -1.0, 0.0, 0.0)], lambda s: q, start=eq.phi + 0.01)
    np.testing.assert_allclose(eq.phi, ref, rtol=0, atol=1e-8)
    assert np.min(eq.phi - m.phi0) < -0.1  # it really bends


def test_history_with_a_guess_follows_the_branch():
    m = model()
    pts = {20.0: np.array([[0.0, -0.5, 0.0], [0.0, -0.6, 0.0]])}
    first = m.equilibrium(LoadSet(np.zeros((2, 3)), point_loads=pts, distributed=np.array([[0, -0.02]] * 2)))
    again = m.equilibrium(LoadSet(np.zeros((2, 3)), point_loads=pts, distributed=np.array([[0, -0.02]] * 2)),
                          guess=first.phi + 0.05)
    np.testing.assert_allclose(again.phi, first.phi, rtol=0, atol=1e-9)


@pytest.mark.parametrize("kwargs, words", [
    ({"point_loads": [(0.0, 0.0, 1.0, 0.0)]}, "(0, S]"),
    ({"point_loads": [(41.0, 0.0, 1.0, 0.0)]}, "(0, S]"),
    ({"point_loads": [(10.0, np.nan, 1.0, 0.0)]}, "finite"),
    ({"point_loads": [(10.0, True, 1.0, 0.0)]}, "bool"),
    ({"point_loads": [(10.0, "1", 1.0, 0.0)]}, "string"),
    ({"point_loads": [(10.0, 1j, 1.0, 0.0)]}, "complex"),
    ({"distributed": (0.0, np.inf)}, "finite"),
    ({"distributed": (0.0, True)}, "bool"),
    ({"distributed": (0.0, 1 + 2j)}, "complex"),
    ({"distributed": (0.0,)}, "2 components"),
])
def test_bad_loads_along_the_member_get_one_line(kwargs, words):
    with pytest.raises(ValueError) as err:
        model().equilibrium([0.0, 0.1, 0.0], **kwargs)
    assert "\n" not in str(err.value) and words in str(err.value)


@pytest.mark.parametrize("wrench", [[False, True, False], ["0", "1", "0"], [0, 1j, 0], [0.0, np.nan, 0.0]])
def test_bad_wrench_gets_one_line(wrench):
    with pytest.raises(ValueError) as err:
        model().equilibrium(wrench)
    assert "\n" not in str(err.value) and "wrench" in str(err.value)


def test_loads_twice_and_a_guess_of_strings_are_refused():
    m = model()
    with pytest.raises(ValueError, match="not both"):
        m.equilibrium(LoadSet([[0, 0.1, 0]], point_loads={5.0: [0, 1, 0]}), point_loads=[(5.0, 0, 1, 0)])
    with pytest.raises(ValueError, match="guess"):
        m.equilibrium([0, 0.1, 0], guess=["a", "b", "c", "d"])


def test_the_lumped_symbolic_form_gives_the_same_residual_and_energy():
    from prbcas.planar.chain.member_loads import load_rows
    from prbcas.planar.chain.symbolic import loaded_chain_functions

    m = model(2.0)
    points = [(s + 2.0, *w) for s, *w in POINTS]
    layout, p = one_load(float(m.total_length), PLANAR, TIP, points, Q)
    g = load_rows(m, layout, p)[0]
    phi = m.phi0 + np.array([0.3, -0.2, 0.5, 0.1])
    f = loaded_chain_functions(m.dof)
    r = np.asarray(f["residual"](phi, g, m.parameters)).ravel()
    ref = m.stiffness * (phi - m.phi0) - reference_torques(m, phi, TIP, points, lambda s: Q)
    np.testing.assert_allclose(r, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    eq = m.equilibrium(TIP, point_loads=points, distributed=Q)
    assert float(f["energy"](eq.phi, g, m.parameters)) == pytest.approx(eq.energy, rel=1e-12)
    tip_g = load_rows(m, one_load(float(m.total_length), PLANAR, TIP)[0], TIP)[0]
    V_tip = float(m.function("energy")(phi, TIP, m.parameters))
    assert float(f["energy"](phi, tip_g, m.parameters)) == pytest.approx(V_tip, rel=1e-12)


def test_an_axial_weight_past_buckling_buckles_towards_the_lateral_load_and_is_stable():
    m = PRBModel([10.0] * 4, [50.0] * 4, [0.0] * 4)
    straight = np.zeros(4)  # an equilibrium of the axial load, unstable past buckling
    r = m.stiffness * straight - reference_torques(m, straight, np.zeros(3), (), lambda s: (-0.5, 0.0))
    assert np.abs(r).max() < 1e-12
    for side in (1.0, -1.0):
        eq = m.equilibrium([0.0, 0.0, 0.0], point_loads=[(20.0, 0.0, side * 1e-3, 0.0)], distributed=(-0.5, 0.0))
        assert eq.success and eq.stable
        assert side * eq.tip[1] > 1.0  # buckled, towards the lateral load
        ref = reference_equilibrium(m, np.zeros(3), [(20.0, 0.0, side * 1e-3, 0.0)], lambda s: (-0.5, 0.0),
                                    start=eq.phi)
        np.testing.assert_allclose(eq.phi, ref, rtol=0, atol=1e-8)
    lowest = m.equilibrium([0.0, 0.0, 0.0], point_loads=[(20.0, 0.0, 1e-3, 0.0)], distributed=(-0.5, 0.0),
                           branch="lowest-energy")
    assert lowest.success and lowest.stable and lowest.energy <= eq.energy + 1e-9 * 50
