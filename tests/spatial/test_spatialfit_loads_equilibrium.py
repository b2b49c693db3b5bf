"""SpatialPRBModel.equilibrium with loads along the rod (``point_loads=``, ``distributed=``, a SpatialLoadSet)
against an independent equilibrium solve, and its tip-only path unchanged.

The reference chains the frames F_i = F_{i−1} exp(φ_i) with scipy's rotation vectors, puts each load at the
same fraction of the segment holding its arc, and takes the joint torques from the virtual work: central
differences (step H, error ~H² ≈ 1e-12 relative) of the load points for the forces and of the segment frames
for the moments (ω = vee(∂F Fᵀ)); a distributed force is summed over 10 Gauss-Legendre nodes per segment
(exact for the constant and linear profiles used here, as the chain's 8 nodes are). scipy.optimize.root solves
K(φ − φ0) = τ(φ) from φ0 to a residual of at most 1e-9 N·mm, i.e. ~1e-10 rad at these stiffnesses.
"""

import numpy as np
import pytest
from numpy.polynomial import legendre
from scipy.optimize import root
from scipy.spatial.transform import Rotation

from prbcas.spatial import SpatialLoadSet, SpatialPRBModel
from prbcas.spatial.rotations import BASE_FRAME

H = 1e-6


def model():
    k = np.array([[60.0, 50.0, 35.0], [45.0, 40.0, 30.0], [30.0, 28.0, 20.0]])
    return SpatialPRBModel([15.0, 12.0, 13.0], k, [[0.0, 0.05, 0.0], [0.02, -0.03, 0.01], [0.0, 0.04, -0.02]],
                           [0.0, 0.01, 0.0])


def segment_frames(m, q):
    F, out = np.array(BASE_FRAME, float), []
    for phi in np.reshape(q, (m.dof, 3)):
        F = F @ Rotation.from_rotvec(phi).as_matrix()
        out.append(F)
    return out


def loads_on_segments(m, tip, points, q_of_s):
    """(segment j (1-based), fraction t, force, moment) of every load, the distributed one by quadrature."""
    sigma = np.concatenate([[0.0], np.cumsum(m.lengths)])
    out = [(m.dof, 1.0, np.asarray(tip[:3], float), np.asarray(tip[3:], float))]
    for s, *w in points:
        j = int(np.clip(np.searchsorted(sigma, s, side="left"), 1, m.dof))
        out.append((j, (s - sigma[j - 1]) / (sigma[j] - sigma[j - 1]), np.asarray(w[:3]), np.asarray(w[3:])))
    if q_of_s is not None:
        x, wts = legendre.leggauss(10)
        for j in range(1, m.dof + 1):
            a, b = sigma[j - 1], sigma[j]
            for xi, wi in zip(x, wts):
                s = a + (b - a) * (xi + 1) / 2
                out.append((j, (s - a) / (b - a), np.asarray(q_of_s(s)) * wi * (b - a) / 2, np.zeros(3)))
    return out


def virtual_work_torques(m, q, loads):
    def point(Fs, j, t):
        return sum(m.lengths[k] * Fs[k][:, 2] for k in range(j - 1)) + t * m.lengths[j - 1] * Fs[j - 1][:, 2]

    q = np.ravel(q)
    F0, tau = segment_frames(m, q), np.zeros(q.size)
    for i in range(q.size):
        e = np.zeros(q.size)
        e[i] = H
        Fp, Fm = segment_frames(m, q + e), segment_frames(m, q - e)
        for j, t, f, mom in loads:
            W = (Fp[j - 1] - Fm[j - 1]) / (2 * H) @ F0[j - 1].T
            tau[i] += f @ (point(Fp, j, t) - point(Fm, j, t)) / (2 * H) + mom @ [W[2, 1], W[0, 2], W[1, 0]]
    return tau


def reference(m, tip, points=(), q_of_s=None):
    loads = loads_on_segments(m, tip, points, q_of_s)
    def residual(q):
        return m.stiffness.ravel() * (q - m.phi0.ravel()) - virtual_work_torques(m, q, loads)

    out = root(residual, m.phi0.ravel(), method="hybr", tol=1e-13)
    assert np.abs(residual(out.x)).max() <= 1e-9  # N·mm: ~1e-10 rad at these stiffnesses
    return out.x.reshape(m.dof, 3)


def test_one_load_through_the_keywords_matches_the_reference():
    m = model()
    tip = [0.05, -0.1, 0.2, 0.3, -0.2, 0.4]
    points = [(10.0, 0.0, 0.2, -0.3, 0.5, 0.0, 0.2), (27.0, 0.1, 0.0, 0.15, 0.0, -0.4, 0.0)]  # 27 = a joint's arc
    eq = m.equilibrium(tip, point_loads=points, distributed=(0.0, -0.004, "0.003*(1 - s/40)"))
    assert eq.success and eq.stable
    ref = reference(m, tip, points, lambda s: (0.0, -0.004, 0.003 * (1 - s / 40)))
    assert np.abs(eq.phi - ref).max() <= 1e-8


def test_a_batch_through_a_spatial_load_set_matches_the_reference_load_by_load():
    m = model()
    rng = np.random.default_rng(7)
    N = 3
    W = rng.normal(0.0, 0.1, (N, 6))
    P = rng.normal(0.0, 0.2, (N, 6))
    Q = rng.normal(0.0, 0.004, (N, 3))
    eq = m.equilibrium(SpatialLoadSet(W, point_loads={18.0: P}, distributed=Q))
    assert np.all(eq.success) and np.all(eq.stable)
    for i in range(N):
        ref = reference(m, W[i], [(18.0, *P[i])], lambda s, c=Q[i]: c)
        assert np.abs(eq.phi[i] - ref).max() <= 1e-8
    # the same loads through the keywords (the mapping forms of a batch) give the same equilibria
    again = m.equilibrium(W, point_loads={18.0: P}, distributed=Q)
    assert np.abs(again.phi - eq.phi).max() <= 1e-12


def test_tip_only_calls_run_the_tip_load_solve_bit_for_bit():
    m = model()
    W = np.array([[0.1, -0.2, 0.15, 0.0, 0.0, 0.0], [0.0, 0.1, 0.0, 0.3, -0.2, 0.1]])
    base = m.equilibrium(W)
    ref = reference(m, W[1])
    assert np.abs(base.phi[1] - ref).max() <= 1e-8  # the tip-only path itself against the reference
    for other in (m.equilibrium(SpatialLoadSet(W)), m.equilibrium(W, point_loads=None, distributed=None),
                  m.equilibrium(W, point_loads={})):
        assert np.array_equal(other.phi, base.phi) and np.array_equal(other.residual, base.residual)
        assert other.status == base.status
    one, empty = m.equilibrium(W[1]), m.equilibrium(W[1], point_loads=[])  # one wrench, an empty sequence
    assert np.array_equal(one.phi, empty.phi) and one.status == empty.status


@pytest.mark.parametrize("kwargs, match", [
    (dict(point_loads=[(50.0, 0, 0, 1, 0, 0, 0)]), r"in \(0, S\]"),
    (dict(point_loads=[(10.0, np.nan, 0, 1, 0, 0, 0)]), "finite"),
    (dict(distributed=(0.0, 0.0)), "3 components"),
    (dict(point_loads=[(10.0, True, 0, 1, 0, 0, 0)]), "7 numbers"),
])
def test_bad_loads_along_the_rod_are_refused_in_one_line(kwargs, match):
    with pytest.raises(ValueError, match=match) as info:
        model().equilibrium(np.zeros(6), **kwargs)
    assert "\n" not in str(info.value)


def test_loads_along_in_the_set_and_as_keywords_are_refused():
    loads = SpatialLoadSet(np.zeros((2, 6)), distributed=(0.0, 0.0, 0.01))
    with pytest.raises(ValueError, match="not both"):
        model().equilibrium(loads, point_loads={10.0: np.zeros(6)})
