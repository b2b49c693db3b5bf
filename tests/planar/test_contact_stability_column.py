"""The constrained stability test against a closed form: a clamped column whose tip a wall holds laterally.

A column clamped at s = 0, compressed by an axial tip force P, its tip held laterally (a frictionless
wall at the tip) is a clamped-pinned (roller) column: it buckles at P_cp = β²EI/L², β = 4.4934 the
first positive root of tan β = β (20.19 EI/L²), against P_free = (π/2)²EI/L² (2.467 EI/L²) for the
free tip. Between the two the member held by the wall is stable, yet unstable under the wall's force
taken as a dead load; above P_cp it is unstable.

The column is imperfect so that the tip touches: the wall passes δ = 0.01 mm below the tip and a
lateral force fy = −1e-4 N presses the tip onto it. The wall is tilted by α = 0.05 rad (rising towards
the tip, normal (−sin α, cos α)): above P_cp the near-straight equilibrium approaches the tip from
below (the imperfection's mode changes sign), and a wall parallel to the column would be penetrated
just before the tip; the tilted one stays clear, so the unstable equilibrium is an admissible one.
To first order the tip's motion along the wall is still δy(S) = 0 (δx(S) is of order θ·δθ), so P_cp
is unchanged; the wall's force adds λ sin α to the compression.

For the straight column the smallest eigenvalue of the projected second variation, with the L² norm
of δθ (the continuum test's μ), is min ∫EIδθ′² / ∫δθ² − P over δθ(0) = 0, ∫δθ = 0, i.e. μ = P_cp − P
exactly. The imperfect column's Hessian differs from the straight one's by its geometric terms: by
about |f_y|·θ_max + P·θ_max² + λ sin α (θ_max the largest |θ| of the solution, f_y the net lateral
tip force), the tolerance used (:func:`_imperfection`); the mesh adds the collocation's eigenvalue
error (below 1e-9 N).

The chain's counterpart: two links l1, l2 with springs k1, k2 along x, the tip held on the same wall.
Its second variation ½Σk φ² − ½PΣ l θ² (θ the absolute link angles) on the null space (l2, −L) of the
tip's lateral motion L φ1 + l2 φ2 = 0 has μ = (k1 l2² + k2 L² − P l1 l2 L)/(l2² + L²), zero at
P_cr = (k1 + k2 L²/l2²)·l2/(l1 L); the equilibrium itself is solved here by Newton's method on the
hand-written statics (the wall's force is a tip force), independently of the library.
"""

from __future__ import annotations

import types

import numpy as np
import pytest
from scipy.optimize import brentq, root_scalar

import prbcas
from prbcas.core.status import Status
from prbcas.planar.chain.contact_stability import chain_contact_stability
from prbcas.planar.chain.inertia import stiffness_matrix
from prbcas.planar.contact import Contact, ContactSolution
from prbcas.planar.contact_newton import equilibrium_near
from prbcas.planar.contact_stability import contact_stability, judge

BETA = brentq(lambda b: np.tan(b) - b, 4.0, 4.6)  # 4.4934: clamped-pinned
DELTA, FY, ALPHA = 0.01, -1e-4, 0.05
NORMAL = np.array([-np.sin(ALPHA), np.cos(ALPHA)])


def _wall(length):
    return prbcas.Wall((length, -DELTA), NORMAL)


def held_sweep():
    """The catheter's sweep P = 0 … 0.95 P_cp with the tip on the wall (one branch, each load from the last)."""
    beam = prbcas.Beam.catheter()
    EI, S = beam.EI(0.0), beam.length
    p_cp = BETA ** 2 * EI / S ** 2
    factors = np.linspace(0.0, 0.95, 12)
    res = prbcas.solve_beams(beam, [[-f * p_cp, FY, 0.0] for f in factors], obstacles=[_wall(S)])
    return beam, p_cp, factors, res


@pytest.fixture(scope="module")
def column():
    return held_sweep()


def _imperfection(sol, P, lam):
    """|f_y|·θ_max + P·θ_max² + λ sin α (N), doubled: how far the imperfect column's μ may lie from P_cp − P."""
    th = np.max(np.abs(sol.shape(np.linspace(0.0, sol.beam.length, 401))[:, 2]))
    return 2.0 * ((abs(FY) + lam) * th + P * th ** 2 + lam * np.sin(ALPHA))


def test_the_closed_forms():
    assert abs(BETA ** 2 - 20.19) < 0.01 and abs((np.pi / 2) ** 2 - 2.467) < 1e-3


def test_held_column_is_stable_below_the_clamped_pinned_load(column):
    beam, p_cp, factors, res = column
    S = beam.length
    assert res.success.all()
    for f, sol in zip(factors, res.solutions):
        assert sol.stable is True and sol.status is Status.SUCCESS
        (c,) = sol.contacts
        assert c.kind == "tip" and c.magnitude > 0 and abs(_wall(S).gaps(sol.tip[None, :2])[0]) <= 1e-9
        assert abs(sol.min_eigenvalue - (1.0 - f) * p_cp) <= _imperfection(sol, f * p_cp, c.magnitude)  # P_cp − P
    sol = res[len(factors) - 1]  # 0.95 P_cp: the free member's test says unstable
    p = sol.wrench if sol.parameters is None else sol.parameters
    assert sol.collocation.unstable(sol.z[None], p[None])[0]
    assert 0.95 * p_cp > (np.pi / 2) ** 2 * beam.EI(0.0) / S ** 2


def _held_saddle(beam, p_cp, factor, near):
    """The near-straight equilibrium under factor·P_cp with the tip on the wall: Newton under the tip force
    (−P, fy) + λ n̂, λ by the secant method on the tip's gap (the wall's force is a tip force)."""
    P, wall = factor * p_cp, _wall(beam.length)

    def solve(lam):
        return equilibrium_near(beam, [-P + lam * NORMAL[0], FY + lam * NORMAL[1], 0.0], None, [], None, near)

    lam0 = near.contacts[0].magnitude
    out = root_scalar(lambda lam: wall.gaps(solve(lam).tip[None, :2])[0], x0=lam0, x1=1.1 * lam0, method="secant",
                      xtol=1e-16)
    sol = solve(out.root)
    assert sol.success and abs(wall.gaps(sol.tip[None, :2])[0]) <= 1e-11
    return sol, Contact(0, beam.length, out.root * NORMAL, sol.tip[:2], "tip", wall), P


def test_held_column_is_unstable_above_it(column):
    beam, p_cp, _, res = column
    sol, contact, P = _held_saddle(beam, p_cp, 1.05, res[len(res) - 1])
    # an admissible constrained equilibrium: the wall pushes, and the member clears it everywhere
    assert contact.magnitude > 0 and sol.tip[2] > 0
    assert _wall(beam.length).gaps(sol.shape(np.linspace(0.0, beam.length, 20001))).min() >= -1e-12
    view = types.SimpleNamespace(collocation=sol.collocation, z=sol.z, wrench=sol.wrench, parameters=None,
                                 contacts=[contact])
    st = contact_stability(view)
    assert not st.stable and abs(st.min_eigenvalue - (p_cp - P)) <= _imperfection(sol, P, contact.magnitude)
    assert sol.collocation.unstable(sol.z[None], sol.wrench[None])[0]  # the free test: unstable too
    # as a contact solution, judged: success False, UNSTABLE
    fields = {k: getattr(sol, k) for k in ("collocation", "wrench", "z", "success", "status", "iterations",
                                           "solver", "message")}
    judged = judge(ContactSolution(**fields, contacts=[contact], obstacles=[_wall(beam.length)]))
    assert judged.success is False and judged.status is Status.UNSTABLE and judged.stable is False


def test_the_solve_does_not_return_the_unstable_branch(column):
    """Above P_cp, from the 0.95 P_cp solution: the near-straight equilibrium is refused; what is returned as a
    success is another, stable, equilibrium (the column buckled with its tip on the wall)."""
    beam, p_cp, _, res = column
    sol = prbcas.solve_beam(beam, [-1.05 * p_cp, FY, 0.0], obstacles=[_wall(beam.length)], guess=res[len(res) - 1])
    assert sol.success is False or (sol.stable and sol.tip[0] < 0.99 * beam.length)


# -- the chain ------------------------------------------------------------------------------------------

L1, L2, K1, K2 = 30.0, 20.0, 12.0, 8.0
L = L1 + L2
P_CR = (K1 + K2 * L ** 2 / L2 ** 2) * L2 / (L1 * L)


def _chain_held(P):
    """(φ1, φ2, λ) of the two-link chain under (−P, fy) with its tip on the wall, from the statics by hand."""
    def eqs(u):
        p1, p2, lam = u
        t1, t2 = p1, p1 + p2
        x1, y1 = L1 * np.cos(t1), L1 * np.sin(t1)
        xt, yt = x1 + L2 * np.cos(t2), y1 + L2 * np.sin(t2)
        fx, fy = -P + lam * NORMAL[0], FY + lam * NORMAL[1]
        return [K1 * p1 - (xt * fy - yt * fx), K2 * p2 - ((xt - x1) * fy - (yt - y1) * fx),
                NORMAL @ [xt - L, yt + DELTA]]

    u = np.zeros(3)
    for _ in range(30):  # Newton's method, central-difference Jacobians, from the straight chain
        J = np.column_stack([(np.array(eqs(u + h)) - np.array(eqs(u - h))) / 2e-7 for h in 1e-7 * np.eye(3)])
        u = u - np.linalg.solve(J, eqs(u))
    assert np.max(np.abs(eqs(u))) <= 1e-12
    return u


def test_chain_held_at_the_tip_changes_stability_at_its_closed_form():
    model = prbcas.PRBModel([L1, L2], [K1, K2], [0.0, 0.0])
    wall = [_wall(L)]
    G = np.array([[L, L2], [L2, L2]])  # Σ l θ² in the joint angles
    p_free = np.min(np.real(np.linalg.eigvals(np.linalg.solve(G, np.diag([K1, K2])))))
    assert p_free < 0.95 * P_CR
    for factor, stable in ((0.95, True), (1.05, False)):
        P = factor * P_CR
        u = _chain_held(P)
        assert u[2] > 0  # the wall pushes, and the middle joint clears it
        assert wall[0].gaps(model.joints(u[:2])[2:3])[0] > 0
        st = chain_contact_stability(model, [-P, FY, 0.0], wall, u[:2])
        assert st.stable is stable and st.free == 1 and st.features == [("vertex", 0, 3)]
        assert abs(st.multipliers[0] - u[2]) <= 1e-9 * u[2]
        mu = (K1 * L2 ** 2 + K2 * L ** 2 - P * L1 * L2 * L) / (L2 ** 2 + L ** 2)
        th = np.max(np.abs(np.cumsum(u[:2])))
        tol = 2.0 * L * ((abs(FY) + u[2]) * th + P * th ** 2 + u[2] * np.sin(ALPHA))
        assert abs(st.min_eigenvalue - mu) <= tol
        # the free chain's Hessian under the same forces as dead loads: unstable at both
        f_tip = [-P + u[2] * NORMAL[0], FY + u[2] * NORMAL[1], 0.0]
        assert np.linalg.eigvalsh(stiffness_matrix(model, u[:2], f_tip))[0] < 0


def test_chain_solve_reports_the_verdict(monkeypatch):
    """The chain's solve carries the test's verdict, and a failed test turns success into UNSTABLE."""
    import prbcas.planar.chain.contact as chain_contact
    from prbcas.planar.chain.contact_stability import ChainContactStability

    model = prbcas.PRBModel([20.0, 20.0, 10.0], [20.0, 15.0, 10.0], [0.0, 0.0, 0.0])
    wall = [prbcas.Wall((0.0, 5.0), (0.0, -1.0))]
    eq = chain_contact.chain_contact_equilibrium(model, [0.0, 0.05, 0.0], wall)
    assert eq.success and eq.stable and eq.min_eigenvalue > 0 and eq.stability.features == [("vertex", 0, 4)]
    monkeypatch.setattr(chain_contact, "chain_contact_stability",
                        lambda *a, **k: ChainContactStability(False, -1.0, 2))
    eq = chain_contact.chain_contact_equilibrium(model, [0.0, 0.05, 0.0], wall)
    assert eq.success is False and eq.status is Status.UNSTABLE and eq.stable is False
