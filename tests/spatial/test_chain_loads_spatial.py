"""The spatial PRB chain under loads along the rod, against an independent equilibrium solve.

The reference builds the chain's frames in NumPy (F_i = F_{i−1} exp(φ_i), scipy's rotation vectors),
puts each load at the same fraction of the segment holding its arc, takes the joint torques from
central finite differences of the load points (forces) and of the segment frames (moments: the
angular velocity vee(∂F F^T)), integrates a distributed force with 6 Gauss nodes per segment, and
solves K(φ − φ0) = τ(φ) with scipy.optimize.root.
"""

import numpy as np
import pytest
from numpy.polynomial import legendre
from scipy.optimize import root
from scipy.spatial.transform import Rotation

from prbcas.core.member_loads import SPATIAL, one_load
from prbcas.spatial import SpatialLoadSet, SpatialPRBModel
from prbcas.spatial.chain_loads import load_torques, loaded_equilibrium
from prbcas.spatial.rotations import BASE_FRAME

H = 1e-6  # central differences: error ~H²·(third derivative) ~ 1e-12 relative


def model():
    k = np.array([[80.0, 70.0, 40.0], [60.0, 55.0, 30.0], [45.0, 40.0, 25.0], [30.0, 30.0, 20.0]])
    return SpatialPRBModel([12.0, 10.0, 9.0, 9.0], k, 0.02 * np.arange(12).reshape(4, 3) - 0.1, [0.02, 0.0, 0.01])


def frames(m, q):
    F, out = np.array(BASE_FRAME, float), []
    for phi in np.asarray(q).reshape(m.dof, 3):
        F = F @ Rotation.from_rotvec(phi).as_matrix()
        out.append(F)
    return out


def point(m, q, j, t, Fs=None):
    Fs = frames(m, q) if Fs is None else Fs
    return sum(m.lengths[k] * Fs[k][:, 2] for k in range(j - 1)) + t * m.lengths[j - 1] * Fs[j - 1][:, 2]


def locate(m, s):
    sigma = np.concatenate([[0.0], np.cumsum(m.lengths)])
    j = int(np.clip(np.searchsorted(sigma, s, side="left"), 1, m.dof))
    return j, (s - sigma[j - 1]) / (sigma[j] - sigma[j - 1])


def reference_torques(m, q, tip, points=(), qd=None, nodes=6):
    q = np.asarray(q, float).ravel()
    loads = [(m.dof, 1.0, np.asarray(tip[:3]), np.asarray(tip[3:]))]
    loads += [(*locate(m, s), np.asarray(w[:3]), np.asarray(w[3:])) for s, *w in points]
    if qd is not None:
        x, wts = legendre.leggauss(nodes)
        sigma = np.concatenate([[0.0], np.cumsum(m.lengths)])
        for j in range(1, m.dof + 1):
            a, b = sigma[j - 1], sigma[j]
            for xi, wi in zip(x, wts):
                s = a + (b - a) * (xi + 1) / 2
                loads.append((j, (s - a) / (b - a), np.asarray(qd(s)) * wi * (b - a) / 2, np.zeros(3)))
    tau, F0 = np.zeros(q.size), frames(m, q)
    for i in range(q.size):
        e = np.zeros(q.size)
        e[i] = H
        Fp, Fm = frames(m, q + e), frames(m, q - e)
        for j, t, f, mom in loads:
            dp = (point(m, None, j, t, Fp) - point(m, None, j, t, Fm)) / (2 * H)
            dF = (Fp[j - 1] - Fm[j - 1]) / (2 * H)
            W = dF @ F0[j - 1].T
            omega = np.array([W[2, 1], W[0, 2], W[1, 0]])
            tau[i] += f @ dp + mom @ omega
    return tau


def reference_equilibrium(m, tip, points=(), qd=None, start=None):
    def residual(q):
        return m.stiffness.ravel() * (q - m.phi0.ravel()) - reference_torques(m, q, tip, points, qd)

    out = root(residual, m.phi0.ravel() if start is None else np.ravel(start), method="hybr", tol=1e-13)
    assert np.abs(residual(out.x)).max() < 1e-8
    return out.x.reshape(m.dof, 3)


TIP = np.array([0.05, 0.2, -0.15, 0.4, 0.0, 0.3])
POINTS = [(7.5, 0.1, -0.3, 0.2, 0.5, 0.0, 0.0), (22.0, -0.2, 0.15, 0.0, 0.0, -0.3, 0.2), (40.0, 0.0, 0.1, 0.1, 0, 0, 0)]
Q = (0.004, -0.01, 0.006)


def test_point_and_distributed_loads_match_an_independent_solve():
    m = model()
    eq = loaded_equilibrium(m, TIP, point_loads=POINTS, distributed=Q)
    ref = reference_equilibrium(m, TIP, POINTS, lambda s: Q)
    assert eq.success and eq.stable
    np.testing.assert_allclose(eq.phi, ref, rtol=0, atol=1e-8)


def test_a_load_set_batch_with_a_profile():
    m = model()
    W = np.array([[0.0, 0.1, 0.0, 0.0, 0.0, 0.0], [0.1, -0.2, 0.1, 0.2, 0.0, 0.0]])
    pts = {12.0: np.array([[0.0, 0.2, 0.1, 0.0, 0.0, 0.0], [0.1, 0.0, 0.0, 0.0, 0.0, -0.3]])}
    profile = ("0.01*(1 - s/40)", "0", "-0.02*s/40")
    eq = loaded_equilibrium(m, SpatialLoadSet(W, point_loads=pts, distributed=profile))
    for i in range(2):
        ref = reference_equilibrium(m, W[i], [(12.0, *pts[12.0][i])],
                                    lambda s: (0.01 * (1 - s / 40), 0, -0.02 * s / 40))
        np.testing.assert_allclose(eq.phi[i], ref, rtol=0, atol=1e-8)


def test_torques_match_finite_differences_of_the_force_potential():
    m = model()
    forces = [(s, *w[:3], 0.0, 0.0, 0.0) for s, *w in POINTS]
    tip = np.concatenate([TIP[:3], np.zeros(3)])
    layout, p = one_load(float(m.lengths.sum()), SPATIAL, tip, forces, Q)
    x, wts = legendre.leggauss(24)
    sigma = np.concatenate([[0.0], np.cumsum(m.lengths)])

    def potential(q):  # −Σ f·r − ∫ q·r ds: the forces' potential (moments in 3D have none)
        V = -tip[:3] @ point(m, q, m.dof, 1.0)
        for s, *w in forces:
            V -= np.dot(w[:3], point(m, q, *locate(m, s)))
        for j in range(1, m.dof + 1):
            for xi, wi in zip(x, wts):
                V -= wi * (sigma[j] - sigma[j - 1]) / 2 * np.dot(Q, point(m, q, j, (xi + 1) / 2))
        return V

    q = m.phi0.ravel() + 0.1 * np.sin(np.arange(12.0))
    h = 1e-5
    fd = np.array([-(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(12)])
    tau = load_torques(m, q.reshape(4, 3), layout, p).ravel()
    np.testing.assert_allclose(tau, fd, rtol=0, atol=1e-8 * np.abs(tau).max())


def test_tip_only_unchanged_and_a_zero_point_load_changes_nothing():
    m = model()
    W = np.array([TIP, 0.5 * TIP])
    base = m.equilibrium(W)
    same = loaded_equilibrium(m, SpatialLoadSet(W))
    np.testing.assert_array_equal(same.phi, base.phi)
    zero = loaded_equilibrium(m, SpatialLoadSet(W, point_loads={15.0: np.zeros(6)}))
    np.testing.assert_allclose(zero.phi, base.phi, rtol=0, atol=1e-12)
    assert [str(s) for s in zero.status] == [str(s) for s in base.status]


def test_lowest_energy_under_pure_forces_and_the_refusal_with_moments():
    m = model()
    eq = loaded_equilibrium(m, np.zeros(6), distributed=(0.0, -0.05, 0.0), branch="lowest-energy")
    ref = reference_equilibrium(m, np.zeros(6), (), lambda s: (0.0, -0.05, 0.0), start=eq.phi)
    assert eq.success and eq.stable and np.isfinite(eq.energy)
    np.testing.assert_allclose(eq.phi, ref, rtol=0, atol=1e-8)
    with pytest.raises(ValueError, match="pure forces"):
        loaded_equilibrium(m, np.zeros(6), point_loads=[(10.0, 0, 0, 0, 0.1, 0, 0)], branch="lowest-energy")


@pytest.mark.parametrize("kwargs, words", [
    ({"point_loads": [(0.0, 0, 1, 0, 0, 0, 0)]}, "(0, S]"),
    ({"point_loads": [(41.0, 0, 1, 0, 0, 0, 0)]}, "(0, S]"),
    ({"point_loads": [(10.0, np.nan, 1, 0, 0, 0, 0)]}, "finite"),
    ({"point_loads": [(10.0, True, 1, 0, 0, 0, 0)]}, "bool"),
    ({"point_loads": [(10.0, 1j, 1, 0, 0, 0, 0)]}, "complex"),
    ({"distributed": (0.0, "x", 0.0)}, "qy"),
    ({"distributed": (0.0, 1j, 0.0)}, "complex"),
])
def test_bad_loads_get_one_line(kwargs, words):
    with pytest.raises(ValueError) as err:
        loaded_equilibrium(model(), np.zeros(6), **kwargs)
    assert "\n" not in str(err.value) and words in str(err.value)


@pytest.mark.parametrize("w", [[False, True, False, 0, 0, 0], ["0"] * 6, [0, 1j, 0, 0, 0, 0]])
def test_bad_wrench_gets_one_line(w):
    with pytest.raises(ValueError) as err:
        loaded_equilibrium(model(), w, point_loads=[(10.0, 0, 1, 0, 0, 0, 0)])
    assert "\n" not in str(err.value) and "wrench" in str(err.value)


def test_history_with_a_guess_stays_on_the_branch():
    m = model()
    first = loaded_equilibrium(m, TIP, point_loads=POINTS, distributed=Q)
    again = loaded_equilibrium(m, TIP, guess=first.phi + 0.05, point_loads=POINTS, distributed=Q)
    np.testing.assert_allclose(again.phi, first.phi, rtol=0, atol=1e-9)
    far = loaded_equilibrium(m, TIP, guess=first.phi + 2.5, point_loads=POINTS, distributed=Q)
    assert far.success and far.stable  # Newton from far off, or the continuation from the guess or from φ0
