"""The constrained stability test against brute force: the energy along admissible perturbations.

Independent of the test's formulas (the Lagrangian's Hessian, the envelope term of a sliding contact,
the null space), for a contact solution z*:

* the gap of each active contact is computed by brute force: the minimum of the obstacle's gap G over
  the member's arcs near the contact (a dense sampling refined by ``scipy.optimize.minimize_scalar``;
  for a zero-radius pin, the signed distance of the pin from the member at the nearest arc), and its
  gradient a_c by central differences;
* admissible perturbations keep every active gap at zero: z(ε) = z* + εd + Σ β_c a_c with d ⟂ a_c
  and β found by Newton's method (the Jacobian A Aᵀ fixed) so that g_c(z(ε)) = 0. On that manifold the energy changes by
  ΔΠ = ½ε² dᵀ∇²L d + O(ε³) (∇Π = Σ λ_c a_c), so the symmetric second difference
  [ΔΠ(ε) + ΔΠ(−ε)]/ε² of the member's own energy (no contact forces in it) measures dᵀ∇²L d;
* over a subspace of smooth directions (δθ a polynomial of degree 1…5 in s, projected on a_c ⟂),
  the matrix of these second differences is positive definite for a stable solution, and for an
  unstable one the energy decreases along its lowest eigenvector (both signs: a genuine descent).

Its eigenvalues are compared with the test's on the same subspace. Tolerance: the second difference's
truncation error, O(ε) where the discrete gap's contact arc crosses a mesh knot (the discrete
centreline's r′ jumps there), estimated as the change between ε and 3ε; plus a round-off floor.
A direction moving away from the obstacle (g > 0) raises the energy at first order, by λ·Δg.
For the chain the same, plus a full local minimisation (SLSQP) in a ball around φ*.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize, minimize_scalar

import prbcas
from prbcas.obstacles import Circle, Point, Wall
from prbcas.planar.chain.contact import chain_contact_equilibrium
from prbcas.planar.chain.contact_stability import chain_contact_stability
from prbcas.planar.contact_stability import lagrangian_hessian

S = 50.0


def _pin(o) -> bool:
    return isinstance(o, Point) and o.radius == 0.0


def brute_gap(col, z, c) -> float:
    """The gap of contact ``c``'s obstacle to the member z near c.s (module notes)."""
    o, S_ = c.body, col.beam.length
    lo, hi = max(0.0, c.s - 5.0), min(S_, c.s + 5.0)

    def f(x):
        p = col.shape(z, [x])[0, 0]
        return float(np.sum((p[:2] - o.center) ** 2)) if _pin(o) else float(o.gaps(p[None])[0])

    s = np.linspace(lo, hi, 201)
    sh = col.shape(z, s)[0]
    vals = np.sum((sh[:, :2] - o.center) ** 2, axis=1) if _pin(o) else o.gaps(sh)
    k = int(np.argmin(vals))
    if k == s.size - 1:
        sstar = hi
    else:
        sstar = minimize_scalar(f, bounds=(s[max(k - 1, 0)], s[k + 1]), method="bounded",
                                options={"xatol": 1e-13}).x
    if not _pin(o):
        return min(f(sstar), f(hi))
    p = col.shape(z, [sstar])[0, 0]
    nu = np.array([-np.sin(p[2]), np.cos(p[2])])
    return float(np.sign(c.force @ nu) * (nu @ (p[:2] - o.center)))  # on the side the pin pushes it to


def member_energy(sol):
    """Π_h(z) under the user's loads only: the solution's collocation energy plus the contact forces' work."""
    col = sol.collocation
    p = sol.wrench if sol.parameters is None else sol.parameters
    return lambda z: float(col.energy(z, p)) + sum(float(c.force @ col.shape(z, [c.s])[0, 0, :2]) for c in sol.contacts)


def smooth_directions(col, degree=5):
    s = col.node_s[1:] / col.beam.length
    return np.column_stack([s ** k for k in range(1, degree + 1)])


def gap_gradients(z0, gaps, h=1e-6):
    """Central-difference gradients of the brute gaps (rows)."""
    return np.array([(np.array([g(z0 + e) for g in gaps]) - np.array([g(z0 - e) for g in gaps])) / (2 * h)
                     for e in h * np.eye(z0.size)]).T


def manifold_second_differences(z0, energy, gaps, A, D, eps):
    """Q_ij ≈ d_iᵀ∇²L d_j for the columns d of D (⟂ the gap gradients A), by symmetric second differences
    of the energy on the manifold of zero active gaps (polarisation for the off-diagonal entries)."""
    E0 = energy(z0)

    AAt = A @ A.T

    def on_manifold(z):  # z + Aᵀb with every gap zero: Newton's method with the fixed Jacobian A Aᵀ
        b = np.zeros(len(gaps))
        for _ in range(12):
            g = np.array([gap(z + A.T @ b) for gap in gaps])
            if np.max(np.abs(g)) <= 1e-15:
                break
            b -= np.linalg.solve(AAt, g)
        assert np.max(np.abs(g)) <= 1e-13
        return z + A.T @ b

    def second(d):
        return (energy(on_manifold(z0 + eps * d)) + energy(on_manifold(z0 - eps * d)) - 2.0 * E0) / eps ** 2

    m = D.shape[1]
    diag = np.array([second(D[:, i]) for i in range(m)])
    Q = np.diag(diag)
    for i in range(m):
        for j in range(i + 1, m):
            Q[i, j] = Q[j, i] = 0.5 * (second(D[:, i] + D[:, j]) - diag[i] - diag[j])
    return Q, second


def _tangent_basis(D, A):
    """An orthonormal basis of the columns of D projected on the null space of A's rows."""
    P = np.eye(D.shape[0]) - A.T @ np.linalg.solve(A @ A.T, A)
    U, s, _ = np.linalg.svd(P @ D, full_matrices=False)
    return U[:, s > 1e-8 * s[0]]


CASES = {  # name: (wrench, obstacles)
    "post": ([0.0, 0.05, 0.0], [Point([30.0, 3.0], 1.0)]),
    "pin": ([0.0, 0.05, 0.0], [Point([30.0, 3.0], 0.0)]),
    "tip on a wall": ([0.0, 0.05, 0.0], [Wall([0.0, 5.0], [0.0, -1.0])]),
    "tip in a lumen": ([0.0, 0.2, 0.0], [Circle([25.0, -10.0], 30.0)]),
    "span on a wall": ([0.0, -0.05, 1.0], [Wall([0.0, -1.0], [0.0, 1.0])]),
}


@pytest.fixture(scope="module")
def beam():
    return prbcas.Beam.catheter()


def _check_against_brute(sol, expect_stable):
    col, z = sol.collocation, np.asarray(sol.z, dtype=float)
    gaps = [lambda zz, c=c: brute_gap(col, zz, c) for c in sol.contacts]
    energy = member_energy(sol)
    H, _, _, _ = lagrangian_hessian(sol)
    A = gap_gradients(z, gaps)
    D = _tangent_basis(smooth_directions(col), A)
    Q, second = manifold_second_differences(z, energy, gaps, A, D, 1e-4)
    Q3, _ = manifold_second_differences(z, energy, gaps, A, D, 3e-4)
    brute, brute3 = np.linalg.eigvalsh(Q), np.linalg.eigvalsh(Q3)
    ours = np.linalg.eigvalsh(D.T @ H @ D)
    tol = 2.0 * np.abs(brute3 - brute) + 1e-6 * np.abs(ours).max()
    assert np.all(np.abs(brute - ours) <= tol), (brute, ours, tol)
    w, V = np.linalg.eigh(Q)
    d = D @ V[:, 0]
    if expect_stable:
        assert w[0] > 0
    else:  # the energy decreases along d, both ways, on the manifold of zero gaps
        assert w[0] < 0 and second(d) < 0
    # moving off the obstacles raises the energy at first order: ΔΠ ≈ λ·Δg
    for k, c in enumerate(sol.contacts):
        step = 1e-7 * A[k] / (A[k] @ A[k])
        assert energy(z + step) - energy(z) == pytest.approx(c.magnitude * 1e-7, rel=1e-3)
    return brute, ours


@pytest.mark.parametrize("name", list(CASES))
def test_continuum_stable_contacts_raise_the_energy_along_admissible_perturbations(beam, name):
    w, obstacles = CASES[name]
    sol = prbcas.solve_beam(beam, w, obstacles=obstacles)
    assert sol.success and sol.stable and len(sol.contacts) == 1
    _check_against_brute(sol, True)


def test_dead_load_unstable_lumen_contact_is_stable_by_brute_force(beam):
    """The tip held by the vessel wall under fy = 0.2 N: unstable with the wall's force as a dead load."""
    w, obstacles = CASES["tip in a lumen"]
    sol = prbcas.solve_beam(beam, w, obstacles=obstacles)
    p = sol.wrench if sol.parameters is None else sol.parameters
    assert sol.collocation.unstable(sol.z[None], p[None])[0]
    assert sol.stable and sol.min_eigenvalue > 0


def test_held_column_above_its_critical_load_loses_energy_by_brute_force():
    """The near-straight column of ``test_contact_stability_column`` at 1.05 P_cp (its tip on the tilted wall)."""
    import types

    from test_contact_stability_column import _held_saddle, held_sweep

    beam, p_cp, _, res = held_sweep()
    sol, contact, _ = _held_saddle(beam, p_cp, 1.05, res[len(res) - 1])
    view = types.SimpleNamespace(collocation=sol.collocation, z=sol.z, wrench=sol.wrench, parameters=None,
                                 contacts=[contact])
    _check_against_brute(view, False)
    _check_against_brute(res[len(res) - 1], True)  # and 0.95 P_cp, stable


# -- the chain ------------------------------------------------------------------------------------------

def _chain_gap(model, o, phi):
    """The smallest gap of the chain's links to obstacle o, by a dense sampling of every link refined by scipy
    (a wall's gap is linear along a link: the sampled ends are exact)."""
    pts = model.joints(phi)
    best = np.inf
    for a, b in zip(pts[1:-1], pts[2:]):
        t = np.linspace(0.0, 1.0, 201)
        g = o.gaps(a + t[:, None] * (b - a))
        k = int(np.argmin(g))
        if isinstance(o, Wall):  # linear along a link: its ends, sampled, are its extremes
            best = min(best, g.min())
            continue
        r = minimize_scalar(lambda x, a=a, b=b: float(o.gaps((a + x * (b - a))[None])[0]),
                            bounds=(t[max(k - 1, 0)], t[min(k + 1, 200)]), method="bounded", options={"xatol": 1e-14})
        best = min(best, g.min(), r.fun)
    return best


CHAIN = prbcas.PRBModel([20.0, 20.0, 10.0], [20.0, 15.0, 10.0], [0.0, 0.0, 0.0])
CHAIN_CASES = {
    "wall at the tip": ([0.0, 0.05, 0.0], [Wall((0.0, 5.0), (0.0, -1.0))]),
    "post in a link's span": ([0.0, 0.05, 0.0], [Point((25.0, 4.0), 1.0)]),
    "lumen": ([0.0, 0.2, 0.0], [Circle((25.0, -10.0), 30.0)]),
}


@pytest.mark.parametrize("name", list(CHAIN_CASES))
def test_chain_contacts_by_brute_force(name):
    w, obstacles = CHAIN_CASES[name]
    eq = chain_contact_equilibrium(CHAIN, w, obstacles)
    assert eq.success and eq.stable and eq.contacts
    st = eq.stability
    par = CHAIN.parameters

    def energy(phi):
        return float(CHAIN.function("energy")(phi, w, par))

    active = sorted({c.obstacle for c in eq.contacts})
    gaps = [lambda phi, o=obstacles[k]: _chain_gap(CHAIN, o, phi) for k in active]
    A = gap_gradients(eq.phi, gaps, 1e-7)
    D = _tangent_basis(np.eye(CHAIN.dof), A)  # an orthonormal basis of the admissible tangent directions
    Q, _ = manifold_second_differences(eq.phi, energy, gaps, A, D, 1e-4)
    Q3, _ = manifold_second_differences(eq.phi, energy, gaps, A, D, 3e-4)
    brute, brute3 = np.linalg.eigvalsh(Q), np.linalg.eigvalsh(Q3)
    assert D.shape[1] == st.free
    assert abs(brute[0] - st.min_eigenvalue) <= 2.0 * abs(brute3[0] - brute[0]) + 1e-6 * abs(st.min_eigenvalue)
    assert brute[0] > 0
    # a local minimisation in a ball around φ* (SLSQP, the gaps of every obstacle ≥ 0) finds nothing lower
    rng = np.random.default_rng(1)
    rho = 1e-2
    cons = [{"type": "ineq", "fun": lambda phi, o=o: _chain_gap(CHAIN, o, phi)} for o in obstacles]
    cons.append({"type": "ineq", "fun": lambda phi: rho ** 2 - np.sum((phi - eq.phi) ** 2)})
    for _ in range(3):
        start = eq.phi + 0.5 * rho * rng.standard_normal(CHAIN.dof) / np.sqrt(CHAIN.dof)
        r = minimize(energy, start, method="SLSQP", constraints=cons, options={"ftol": 1e-15, "maxiter": 500})
        assert r.fun >= eq.energy - 1e-10 * abs(eq.energy)
        assert np.linalg.norm(r.x - eq.phi) <= 1e-4


def test_chain_held_column_by_brute_force():
    """The two-link chain of ``test_contact_stability_column`` at 0.95 and 1.05 P_cr: SLSQP in a ball around φ*
    keeps the energy for the stable one and lowers it for the unstable one."""
    from test_contact_stability_column import FY, K1, K2, L1, L2, P_CR, _chain_held, _wall

    model = prbcas.PRBModel([L1, L2], [K1, K2], [0.0, 0.0])
    wall = _wall(L1 + L2)
    # the ball must be small: leaving the wall costs λ·Δg at first order (λ = 4e-4 N only), but the free
    # chain's negative curvature (−35 N·mm/rad²) gains at second order, which wins beyond ρ ≈ 2λL/35 = 1e-3
    rho = 1e-4
    for factor, stable in ((0.95, True), (1.05, False)):
        w = [-factor * P_CR, FY, 0.0]
        phi = _chain_held(factor * P_CR)[:2]
        assert chain_contact_stability(model, w, [wall], phi).stable is stable

        def energy(x, w=w):
            return float(model.function("energy")(x, w, model.parameters))

        cons = [{"type": "ineq", "fun": lambda x: _chain_gap(model, wall, x)},
                {"type": "ineq", "fun": lambda x, phi=phi: rho ** 2 - np.sum((x - phi) ** 2)}]
        found = min(minimize(energy, phi + 0.3 * rho * np.array(d), method="SLSQP", constraints=cons,
                             options={"ftol": 1e-15, "maxiter": 500}).fun for d in ([1, -1], [-1, 1], [1, 1]))
        mu = chain_contact_stability(model, w, [wall], phi).min_eigenvalue
        if stable:
            assert found >= energy(phi) - 1e-14 * abs(energy(phi))
        else:  # at least a quarter of the ½|μ|ρ² that the lowest direction on the wall gives
            assert found < energy(phi) - 0.125 * abs(mu) * rho ** 2


# -- weakly active contacts -----------------------------------------------------------------------------

def test_weakly_active_contacts_are_left_free(beam):
    """A contact that touches without force (λ ≈ 0) is not projected out: the test is then the free member's.

    The chain's free Hessian is :func:`prbcas.planar.chain.inertia.stiffness_matrix` (K − ∂(Jᵀw)/∂φ, its own
    closed form); the continuum's the dead-load collocation Hessian with the L² mass matrix of θ, from
    the collocation's operators (not the module under test)."""
    import types

    import casadi as ca
    from scipy.linalg import eigh

    from prbcas.planar.chain.inertia import stiffness_matrix
    from prbcas.planar.contact import Contact
    from prbcas.planar.contact_stability import contact_stability

    w = [0.0, 0.05, 0.0]
    free = CHAIN.equilibrium(w)
    tip = CHAIN.tip(free.phi)
    wall = Wall((0.0, tip[1]), (0.0, -1.0))  # through the free tip: touching, no force
    st = chain_contact_stability(CHAIN, w, [wall], free.phi)
    assert st.features == [("vertex", 0, 4)] and st.weak == [0] and st.free == CHAIN.dof
    assert abs(st.min_eigenvalue - np.linalg.eigvalsh(stiffness_matrix(CHAIN, free.phi, w))[0]) <= 1e-9 * 20.0
    sol = prbcas.solve_beam(beam, w)
    wall = Wall((0.0, sol.tip[1]), (0.0, -1.0))
    view = types.SimpleNamespace(collocation=sol.collocation, z=sol.z, wrench=sol.wrench, parameters=None,
                                 contacts=[Contact(0, S, np.zeros(2), sol.tip[:2], "tip", wall)])
    cs = contact_stability(view)
    col = sol.collocation
    B = np.asarray(ca.DM(col.check_operator).full())[:, 1:]
    M = B.T @ (col.check_weights[:, None] * B)
    H = np.asarray(ca.DM(col.hessian(sol.z, sol.wrench)).full())
    assert cs.weak == [0] and cs.free == col.n_unknowns and cs.stable
    assert abs(cs.min_eigenvalue - eigh(H, M, eigvals_only=True)[0]) <= 1e-9 * abs(cs.min_eigenvalue)
