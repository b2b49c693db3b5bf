"""Which branch the chain's equilibrium follows under a load history ("Right answers, round two", item 2).

A straight member compressed past buckling has two buckled branches; a lateral force picks one, and a
lateral force swept back across zero leaves the member on its branch (hysteresis) until that branch
ends. The chain's default rule, ``branch="history"``, must do what the continuum does with a guess;
the previous rule, ``branch="lowest-energy"``, jumps to the other branch as soon as it is lower.

References, independent of the chain's own solvers: the continuum (``prbcas.solve_beam`` /
``prbcas.spatial.solve_rod`` with ``guess=`` the previous solution), CasADi's 'newton' rootfinder and
the eigenvalues of the AD Hessian (:mod:`prbcas.planar.chain.symbolic`), SciPy's minimiser on the
symbolic energy, the generalised eigenvalues of the straight chain's stiffness (its buckling load), and
the mirror symmetry of a straight member.
"""

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import minimize

import prbcas
from prbcas import Status
from prbcas.planar.chain import chain_functions
from prbcas.planar.chain.symbolic import chain_newton
from prbcas.spatial import Rod, SpatialLoadSet, SpatialPRBModel, solve_rod, spatial_chain_functions
from prbcas.spatial import fit_prb as fit_spatial

L, EI = 50.0, 300.0
P_CR = np.pi**2 * EI / (4 * L**2)  # Euler's load of the clamped-free member (0.296 N)
P = 2.0 * P_CR


@pytest.fixture(scope="module")
def member():
    """The straight uniform member and its 10-DoF chain fitted by Algorithm 2 (loads well below buckling)."""
    beam = prbcas.Beam(L, EI)
    model = prbcas.fit_prb(beam, prbcas.LoadSet.grid(fx=(-0.2, 0.2, 3), fy=(-0.5, 0.5, 5)), dof=10)
    return beam, model


def _stable(model, phi, w) -> bool:
    """All eigenvalues of the AD Hessian K − ∂(Jᵀw)/∂φ positive (the symbolic reference)."""
    A = np.asarray(chain_functions(model.dof)["residual_jacobian"](phi, w, model.parameters))
    return bool(np.linalg.eigvalsh(0.5 * (A + A.T)).min() > 0)


def _energy(model, phi, w) -> float:
    return float(chain_functions(model.dof)["energy"](phi, w, model.parameters))


def test_the_chain_buckles_where_the_continuum_does(member):
    """So that 2·P_cr is twice the buckling load of both: the straight chain's load stiffness is
    −P·diag(l) in the absolute angles (closed_form notes), so its buckling load is the least
    generalised eigenvalue of (DᵀKD, diag(l))."""
    _, model = member
    k, l = model.stiffness, model.lengths
    D = np.eye(10) - np.eye(10, k=-1)
    p_chain = scipy.linalg.eigh(D.T @ np.diag(k) @ D, np.diag(l), eigvals_only=True)[0]
    assert abs(p_chain / P_CR - 1) < 0.01, (p_chain, P_CR)


def test_hysteresis_sweep_chain_and_continuum_stay_on_one_branch(member):
    """The issue's sweep: axial −2·P_cr, lateral +5 % → −5 % of it in 21 steps, each step started from
    the previous state, the chain by ``guess=previous.phi`` and the continuum by ``guess=previous.z``.

    Both stay on the branch the first lateral force chose (tip y > 0 throughout), and their tips
    agree to the model error. That error is measured with no history on the loads of the sweep
    where both are on the same branch (fy ≠ 0: both on the side of fy): at most 0.170 mm (0.34 % of
    L; mostly the chain's axial shortening). Along the hysteresis the chain is on states never reached
    without history (the branch against the lateral force), so the bound is that error + 25 %; the
    largest measured along the sweep is 0.180 mm. The previous rule, ``branch="lowest-energy"``,
    jumps at −1 % to the other branch (tip y = −39.9 mm, 80 mm from the continuum)."""
    beam, model = member
    lateral = np.linspace(0.05, -0.05, 21) * P
    W = np.column_stack([np.full(21, -P), lateral, np.zeros(21)])

    # the model error without history, where chain and continuum are on the same branch
    free = model.equilibrium(W)
    e0 = 0.0
    for q in np.flatnonzero(lateral != 0):
        sol = prbcas.solve_beam(beam, W[q])
        assert free.success[q] and sol.success
        assert np.sign(free.tip[q, 1]) == np.sign(sol.tip[1]) == np.sign(lateral[q])
        e0 = max(e0, float(np.linalg.norm(free.tip[q, :2] - sol.tip[:2])))
    assert 0.1 < e0 < 0.2  # the 10-DoF model error of this member (0.170 mm)

    phi = z = None
    chain_y, cont_y, errors, known = [], [], [], []
    for w in W:
        eq = model.equilibrium(w, guess=phi)
        sol = prbcas.solve_beam(beam, w, guess=z)
        assert eq.success and eq.stable and sol.success, (w, eq.status, sol.status)
        phi, z = eq.phi, sol.z
        chain_y.append(eq.tip[1])
        cont_y.append(sol.tip[1])
        errors.append(float(np.linalg.norm(eq.tip[:2] - sol.tip[:2])))
        known.append(eq.lower_energy_known)
    chain_y, cont_y = np.array(chain_y), np.array(cont_y)
    assert (chain_y > 30).all() and (cont_y > 30).all()  # one branch, for both, at every step
    assert max(errors) <= 1.25 * e0, (max(errors), e0)
    # the other branch is known to be lower wherever the lateral force points against this one
    assert np.array_equal(np.array(known), lateral < 0)

    # the previous rule jumps to the lower branch as soon as there is one
    phi = None
    old_y = []
    for w in W:
        eq = model.equilibrium(w, guess=phi, branch="lowest-energy")
        phi = eq.phi
        old_y.append(eq.tip[1])
    old_y = np.array(old_y)
    assert (old_y[lateral > 0] > 30).all() and (old_y[lateral < -0.006 * P] < -30).all()
    assert np.abs(old_y - cont_y).max() > 70


@pytest.mark.parametrize("load", [1.2, 2.0, 5.0])
def test_no_guess_buckles_towards_the_lateral_force(member, load):
    """Without a guess, the branch continued from the unloaded state under proportional loading: a
    compressed member buckles towards a lateral force however small (here 1e-6 to 20 % of the axial
    load, both signs); the two signs are mirror images (a straight member), and the branch reached is
    the lower one (no lower stable equilibrium is known). Newton steps on the residual (the previous
    continuation) crossed to the wrong side for 14 to 18 of these 60 loads."""
    _, model = member
    eps = np.geomspace(1e-6, 0.2, 30)
    W = np.column_stack([np.full(60, -load * P_CR), np.concatenate([eps, -eps]) * load * P_CR, np.zeros(60)])
    eq = model.equilibrium(W)
    assert eq.success.all() and all(s is Status.SUCCESS for s in eq.status)
    assert (np.sign(eq.tip[:, 1]) == np.sign(W[:, 1])).all()
    assert np.abs(eq.tip[:30, 0] - eq.tip[30:, 0]).max() <= 1e-9 * L
    assert np.abs(eq.tip[:30, 1] + eq.tip[30:, 1]).max() <= 1e-9 * L
    assert not eq.lower_energy_known.any()
    for q in (0, 29, 45):
        assert _stable(model, eq.phi[q], W[q])


def test_a_guess_keeps_its_branch_and_reports_the_lower_one():
    """The wound-round equilibrium of issue 14 as a guess: the history rule keeps it (it is stable,
    CasADi's Newton from the guess lands there) and reports the lower one, which the lowest-energy
    rule returns (the fine load continuation from φ0)."""
    model = prbcas.PRBModel([9, 9, 9], [20, 10, 10], [0.1, 0.3, 0.3], tip_offset=0.05)
    w = np.array([0.0, 300.0, 0.0])
    wound = np.array([7.77, -6.18, -0.02])
    ref = np.asarray(chain_newton(3)(wound, w, model.parameters)).ravel()
    assert _stable(model, ref, w)
    fine = model.phi0.copy()
    for lam in np.linspace(0, 1, 401)[1:]:
        fine = np.asarray(chain_newton(3)(fine, lam * w, model.parameters)).ravel()

    eq = model.equilibrium(w, guess=wound)
    assert eq.success and eq.status is Status.SUCCESS and eq.branch == "history"
    assert np.abs(eq.phi - ref).max() <= 1e-9
    assert eq.lower_energy_known and abs(eq.lower_energy - _energy(model, fine, w)) <= 1e-9 * abs(eq.lower_energy)
    assert eq.energy > eq.lower_energy + 700  # −7291 against −8077 N·mm

    low = model.equilibrium(w, guess=wound, branch="lowest-energy")
    assert low.success and low.status is Status.SUCCESS_BY_CONTINUATION and not low.lower_energy_known
    assert np.abs(low.phi - fine).max() <= 1e-8 and np.isnan(low.lower_energy)


def test_a_guess_newton_cannot_keep_is_continued_from_its_load(member):
    """The buckled state under +1 % lateral force as the guess for −97 % (the branch ends near −98 %):
    CasADi's Newton from the guess converges to an unstable equilibrium, so the history rule continues
    from the guess's load along the straight load path. Reference: SciPy's BFGS on the symbolic
    energy, lateral force stepped by 1 % from the guess, each step from the last minimum."""
    _, model = member
    start = model.equilibrium([-P, 0.01 * P, 0.0])
    target = np.array([-P, -0.97 * P, 0.0])
    newton = np.asarray(chain_newton(10)(start.phi, target, model.parameters)).ravel()
    assert np.abs(np.asarray(chain_functions(10)["residual"](newton, target, model.parameters))).max() < 1e-9
    assert not _stable(model, newton, target)

    energy, par = chain_functions(10)["energy"], model.parameters
    gradient = chain_functions(10)["residual"]
    phi = start.phi.copy()
    for a in np.arange(0.01, -0.975, -0.01):
        w = np.array([-P, a * P, 0.0])
        phi = minimize(lambda x, w=w: float(energy(x, w, par)), phi, method="BFGS",
                       jac=lambda x, w=w: np.asarray(gradient(x, w, par)).ravel(), options={"gtol": 1e-11}).x
    ref_tip = model.tip(phi)

    eq = model.equilibrium(target, guess=start.phi)
    assert eq.success and eq.status is Status.SUCCESS_BY_CONTINUATION
    assert eq.tip[1] > 25 and _stable(model, eq.phi, target)
    assert np.abs(eq.tip[:2] - ref_tip[:2]).max() <= 1e-6 * L
    assert eq.lower_energy_known  # the branch on the side of the force is lower


def test_branch_rule_is_checked(member):
    _, model = member
    for bad in ("lowest", "", None, 1):
        with pytest.raises(ValueError, match="branch must be one of"):
            model.equilibrium([0.0, 0.1, 0.0], branch=bad)
    sm = SpatialPRBModel([5.0], [[1.0, 1.0, 1.0]], np.zeros((1, 3)))
    with pytest.raises(ValueError, match="branch must be one of"):
        sm.equilibrium(np.zeros(6), branch="history ")
    with pytest.raises(ValueError, match="pure forces"):
        sm.equilibrium([0, 0, 0, 0, 0, 0.1], branch="lowest-energy")


@pytest.fixture(scope="module")
def rod_member():
    """The member as a spatial rod, four times stiffer out of the plane of the loads (so that the
    in-plane branches are also stable in 3D), and its 10-joint spatial chain."""
    rod = Rod(L, (4 * EI, EI), EI)
    loads = SpatialLoadSet(np.array([[fx, fy, fz, 0, 0, 0] for fx in (-0.2, 0, 0.2) for fy in (-0.5, 0, 0.5)
                                     for fz in (-0.5, 0, 0.5)]))
    return rod, fit_spatial(rod, loads, 10)


def test_spatial_chain_and_rod_follow_the_same_history(member, rod_member):
    """One load history for the rod and the spatial chain, each step from the previous state: the
    lateral force +5 % of P first, the axial load ramped 0 → −P in 6 steps, then the lateral force
    swept +5 % → −5 % in 10 steps. Both stay on one branch, tips within the model error measured
    on the ramp and the sweep's fy >= 0 (where that branch is the lowest: at most 0.179 mm) + 25 %
    (0.189 mm at fy < 0); the planar chain of the same member follows the same branch. The
    lowest-energy rule jumps."""
    rod, sm = rod_member
    _, planar = member
    history = [[-P * s, 0.05 * P, 0, 0, 0, 0] for s in np.linspace(0, 1, 7)]
    history += [[-P, a * P, 0, 0, 0, 0] for a in np.linspace(0.05, -0.05, 11)[1:]]
    W = np.array(history)
    q = z = phi = None
    y, errors, old, planar_y = [], [], [], []
    for w in W:
        eq = sm.equilibrium(w, guess=q)
        sol = solve_rod(rod, w, guess=z)
        peq = planar.equilibrium(w[[0, 1, 5]], guess=phi)
        assert eq.success and eq.stable and sol.success and peq.success, (w, eq.status, sol.status)
        q, z, phi = eq.phi, sol.z, peq.phi
        y.append((eq.tip_position[1], sol.tip_position[1]))
        errors.append(float(np.linalg.norm(eq.tip_position - sol.tip_position)))
        planar_y.append(peq.tip[1])
    y, errors = np.array(y), np.array(errors)
    assert (y[6:] > 30).all() and (np.array(planar_y)[6:] > 30).all()
    ref = W[:, 1] >= 0
    assert errors[~ref].max() <= 1.25 * errors[ref].max(), (errors[~ref].max(), errors[ref].max())
    q = None
    for w in W:
        eq = sm.equilibrium(w, guess=q, branch="lowest-energy")
        q = eq.phi
        old.append(eq.tip_position[1])
    assert (np.array(old)[W[:, 1] < 0] < -30).all()


def test_an_isotropic_member_has_no_in_plane_hysteresis_in_3d(member):
    """With equal bending stiffness about both axes the buckled shape can turn about the load axis,
    so the in-plane branch against the lateral force is unstable in 3D (the tangent stiffness has a
    negative eigenvalue), and the spatial chain's history rule leaves it for the branch of the force,
    while the planar chain, which cannot turn out of its plane, stays."""
    _, planar = member
    k = planar.stiffness
    sm = SpatialPRBModel(planar.lengths, np.column_stack([k, k, k]), np.zeros((10, 3)))
    plus = planar.equilibrium([-P, 0.01 * P, 0.0])
    w = np.array([-P, -0.01 * P, 0.0])
    kept = planar.equilibrium(w, guess=plus.phi)
    assert kept.success and kept.tip[1] > 30
    q = np.column_stack([np.zeros(10), kept.phi, np.zeros(10)])
    w6 = np.array([w[0], w[1], 0, 0, 0, 0])
    fns = spatial_chain_functions(10)
    A = np.asarray(fns["residual_jacobian"](q.ravel(), w6, sm.parameters))
    assert np.abs(np.asarray(fns["residual"](q.ravel(), w6, sm.parameters))).max() < 1e-9
    assert np.linalg.eigvals(A).real.min() < 0
    eq = sm.equilibrium(w6, guess=np.column_stack([np.zeros(10), plus.phi, np.zeros(10)]))
    assert eq.success and eq.stable and eq.status is Status.SUCCESS_BY_CONTINUATION
    assert eq.tip_position[1] < -30
