"""Equilibrium of the PRB chain under tip wrenches: K(φ − φ0) = J(φ)ᵀw, stable, on a documented branch.

The equilibrium is a stationary point of the chain's potential V(φ) = ½(φ − φ0)ᵀK(φ − φ0) − wᵀp̂(φ)
(Eq. 7 with the springs of Section III). A chain under a large load has many (joints turned by
±2π, a folded chain pulled straight, the two buckled shapes of a compressed member, saddles), so
which one is returned is part of the answer: the **branch rule**.

Candidates
----------
* **Newton from the start**: from the guess, or from φ0 without one, for every load
  (:func:`prbcas.planar.chain.newton.newton`);
* **continuation from φ0**: the load λ·w, λ: 0 → 1, each step from the last state to a *stable*
  equilibrium (:func:`prbcas.planar.chain.newton.continuation`, step policy
  :data:`~prbcas.planar.chain.newton.CHAIN_RAMP`). With the history rule each step *settles*
  (:func:`~prbcas.planar.chain.newton.descend`: V decreases at every iterate), so the path is the
  quasi-static one the member takes from the unloaded state under proportional loading: through an
  imperfect bifurcation on the side the load favours (a compressed member with a small lateral force
  buckles towards it), and, where the stable branch ends at a fold, on from the stable state it snaps
  to. With ``"lowest-energy"`` each step is a Newton solve (which may cross to another branch; the
  rule then compares energies anyway). Run for every load where V is not convex
  (:meth:`~prbcas.planar.chain.closed_form.ChainArrays.convex`), and with the history rule also for
  every load where Newton from a guess was not accepted. Where V is strictly convex for every
  configuration (small loads, as in the paper's load sets) it has exactly one stationary point,
  which every solver and every rule returns, so Newton alone is run;
* **continuation from the guess** (history rule, where Newton from the guess was not accepted): the
  guess φ_g is an equilibrium under the least-squares wrench w_g with K(φ_g − φ0) ≈ J(φ_g)ᵀw_g
  (:meth:`~prbcas.planar.chain.model.PRBModel.estimate_wrench`; exact when the guess is an
  equilibrium, as a previous state of a load history is). The state settles from φ_g under w_g
  (:func:`~prbcas.planar.chain.newton.descend`, which must end stable); from there the settling
  continuation follows the straight load path w_g + λ(w − w_g), λ: 0 → 1.

Branch rules (``branch``)
-------------------------
``"history"`` (the default): the branch the member is on, continued along the load history.

* *No guess*: the stable branch continued from the unloaded state φ0 along λ·w: the continuation
  from φ0 (where V is convex, Newton's one equilibrium). Where that continuation stalls before the
  full load (no stable state is reached from the last one: e.g. a perfectly symmetric member at its
  bifurcation), the stable equilibrium Newton reaches from φ0, if any.
* *With a guess*: the stable equilibrium Newton reaches from the guess; if Newton fails there or
  ends on an unstable one, the continuation from the guess; if that stalls too (or the guess holds
  no stable state), the continuation from φ0.

So a load history solved step by step, each step from the previous state (``guess=previous.phi``),
stays on its branch for as long as that branch is stable, as a quasi-static load history does:
hysteresis, not a jump to another branch of lower energy.

``"lowest-energy"``: the stable candidate (Newton from the start, continuation from φ0) of lowest
potential energy; at equal energy (the same equilibrium, within 1e-9·max k) Newton's is kept.

Whichever rule, ``lower_energy_known`` says per load whether another candidate is a stable
equilibrium of lower energy (by more than that tolerance), and ``lower_energy`` is the lowest such
energy (NaN if none): a metastable branch is reported, not hidden. It is what was found, not a
global search: False does not prove that no lower equilibrium exists.

Statuses
--------
Success means: relative residual within ``options.residual_tol``, *and* stable (∇²V positive
definite, by the LDLᵀ pivots of its tridiagonal form in the absolute angles). Every load carries a
:class:`prbcas.Status`: ``SUCCESS`` (Newton's candidate, or the continuation from φ0 when no guess
was given); ``SUCCESS_BY_CONTINUATION`` (a guess was given, and the result is a continuation's:
Newton from the guess failed or ended unstable, or, with ``"lowest-energy"``, led to a
higher-energy equilibrium); ``UNSTABLE`` (only unstable equilibria were found; the one of least
residual is returned); ``CONTINUATION_STALLED`` (nothing converged, and a continuation stalled:
e.g. a symmetric chain compressed past buckling, where a small lateral force selects a buckled
branch); ``RESIDUAL_TOO_LARGE`` (nothing converged). Everything runs in NumPy on the O(n) closed
forms of :mod:`prbcas.planar.chain.closed_form`, batched over loads.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...core.checks import real_array
from ...core.options import ChainOptions
from ...core.status import Status
from ..loads import LoadSet
from .closed_form import ChainArrays
from .member_loads import LoadedChain, along_rows
from .newton import continuation, descend, newton

#: The branch rules (module notes); the first is the default.
BRANCHES = ("history", "lowest-energy")


@dataclass
class Equilibrium:
    """Chain equilibria under tip wrenches.

    Attributes
    ----------
    phi : ndarray (N, n) or (n,)
        Joint angles solving K(φ − φ0) = J(φ)ᵀw.
    success : ndarray of bool (N,) or bool
        Residual check passed and the equilibrium is stable (``status.ok``).
    residual : ndarray (N,) or float
        Relative residual ‖K(φ−φ0) − Jᵀw‖∞ / (max k·(1 + ‖φ−φ0‖∞) + ‖Jᵀw‖∞).
    tip : ndarray (N, 3) or (3,)
        Tip pose p̂(φ); ``tip_position`` is its [x, y].
    stable : ndarray of bool (N,) or bool
        Whether the Hessian of the chain's potential, K − ∂(Jᵀw)/∂φ, is positive definite there
        (and the residual check passed).
    status : list of Status, or Status
        The outcome per load (module notes).
    energy : ndarray (N,) or float
        The potential V at ``phi`` (N·mm).
    lower_energy_known : ndarray of bool (N,) or bool
        Another stable equilibrium of lower energy was found for this load (module notes).
    lower_energy : ndarray (N,) or float
        The lowest such energy (N·mm); NaN where none was found.
    branch : str
        The branch rule that chose ``phi`` (:data:`BRANCHES`).
    """

    phi: np.ndarray
    success: np.ndarray
    residual: np.ndarray
    tip: np.ndarray
    stable: np.ndarray
    status: list = field(default_factory=list)
    energy: np.ndarray | float = 0.0
    lower_energy_known: np.ndarray | bool = False
    lower_energy: np.ndarray | float = np.nan
    branch: str = BRANCHES[0]

    @property
    def tip_position(self) -> np.ndarray:
        """Tip position [x, y] (mm) of :attr:`tip` (the name the spatial chain's result uses)."""
        return self.tip[..., :2]


@dataclass
class Candidate:
    """One solver's equilibria over a batch: states Z (N×d), relative residual (N,; inf where the
    solver was not run or did not reach the load), accepted (converged and stable), energy V (N,;
    NaN where it has none), and stalled (a continuation that ended before the full load)."""

    Z: np.ndarray
    residual: np.ndarray
    ok: np.ndarray
    energy: np.ndarray
    stalled: np.ndarray


@dataclass
class Pick:
    """What :func:`pick_branch` chose: the candidate per load (−1: none accepted), the state (the
    chosen one, else the unaccepted candidate of least residual), and the lower-energy report."""

    chosen: np.ndarray
    Z: np.ndarray
    lower_energy_known: np.ndarray
    lower_energy: np.ndarray


def candidate(Z_default: np.ndarray, rows: np.ndarray, Z, reached, measure) -> Candidate:
    """A :class:`Candidate` over all loads from a solver's results ``Z`` for the loads ``rows``
    (``reached``: whether a continuation got there, None for all); the other loads are not candidates
    (state ``Z_default``, residual inf), nor is a non-finite result.
    ``measure(Z_rows, rows) -> (residual, accepted, energy)``."""
    N = Z_default.shape[0]
    out = Candidate(np.array(Z_default, dtype=float), np.full(N, np.inf), np.zeros(N, bool), np.full(N, np.nan),
                    np.zeros(N, bool))
    if rows.size:
        reached = np.ones(rows.size, bool) if reached is None else reached
        res, ok, V = measure(Z, rows)
        finite = np.isfinite(Z).all(axis=1) & np.isfinite(res)
        out.Z[rows[finite]] = Z[finite]
        out.residual[rows], out.ok[rows] = np.where(reached & finite, res, np.inf), reached & finite & ok
        out.energy[rows], out.stalled[rows] = V, ~reached
    return out


def check_branch(branch) -> str:
    """``branch`` if it is one of :data:`BRANCHES`, else ValueError."""
    if not isinstance(branch, str) or branch not in BRANCHES:
        raise ValueError(f"branch must be one of {BRANCHES}, got {branch!r}")
    return branch


def pick_branch(cands: list[Candidate], order, branch: str, e_tol: float, Z_default: np.ndarray) -> Pick:
    """The branch rule over candidates (for the planar and the spatial chain).

    ``"history"``: per load the first accepted candidate in ``order`` (indices into ``cands``).
    ``"lowest-energy"``: the accepted one of lowest energy, an earlier one in ``order`` kept unless a
    later one is lower by more than ``e_tol``. Where none is accepted the state is the unaccepted
    candidate of least residual (the first at a tie; ``Z_default`` if none is finite). An accepted
    candidate of energy below the chosen one's by more than ``e_tol`` sets ``lower_energy_known``.
    """
    N = Z_default.shape[0]
    chosen = np.full(N, -1)
    best_V = np.full(N, np.inf)
    for i in order:
        c = cands[i]
        take = c.ok & (c.energy < best_V - e_tol) if branch == "lowest-energy" else c.ok & (chosen < 0)
        chosen[take], best_V[take] = i, c.energy[take]
    Z = np.array(Z_default, dtype=float)
    fallback = np.full(N, np.inf)
    for c in cands:
        worse = ~c.ok & (c.residual < fallback)
        Z[worse], fallback[worse] = c.Z[worse], c.residual[worse]
    lower = np.full(N, np.nan)
    for i, c in enumerate(cands):
        Z[chosen == i] = c.Z[chosen == i]
        q = (chosen >= 0) & c.ok & (c.energy < best_V - e_tol)
        lower[q] = np.fmin(lower[q], c.energy[q])
    return Pick(chosen, Z, np.isfinite(lower), lower)


def chain_arrays(model) -> ChainArrays:
    """The closed-form chain (:class:`prbcas.planar.chain.closed_form.ChainArrays`) of a PRBModel."""
    return ChainArrays(model.lengths, model.stiffness, model.phi0, model.tip_offset, model.base_length)


def relative_residual(model, Phi, W) -> np.ndarray:
    """‖K(φ−φ0) − Jᵀw‖∞ / (max k·(1 + ‖φ−φ0‖∞) + ‖Jᵀw‖∞) per row of Phi (N×n), W (N×3); inf if not finite."""
    Phi, W = np.atleast_2d(np.asarray(Phi, float)), np.atleast_2d(np.asarray(W, float))
    return chain_arrays(model).relative_residual(np.cumsum(Phi, axis=1), W)


def stable(model, Phi, W) -> np.ndarray:
    """True where ∇²V = K − ∂(Jᵀw)/∂φ is positive definite (a stable equilibrium): O(n) LDLᵀ pivots."""
    Phi, W = np.atleast_2d(np.asarray(Phi, float)), np.atleast_2d(np.asarray(W, float))
    return chain_arrays(model).stable(np.cumsum(Phi, axis=1), W)


def solve_equilibrium(model, wrench, guess=None, options: ChainOptions | None = None,
                      branch: str = "history", point_loads=None, distributed=None) -> Equilibrium:
    """Equilibria of ``model`` (a :class:`prbcas.PRBModel`) under tip wrench(es) and loads along the
    member, by a branch rule; see the module notes and :mod:`prbcas.planar.chain.member_loads`."""
    options = options or ChainOptions()
    branch = check_branch(branch)
    W, single, G = _checked_inputs(model, wrench, guess)
    N, n = W.shape[0], model.dof
    along = along_rows(model, wrench, W, single, point_loads, distributed)
    if N == 0:  # no loads: empty results
        return Equilibrium(np.zeros((0, n)), np.zeros(0, bool), np.zeros(0), np.zeros((0, 3)), np.zeros(0, bool),
                           [], np.zeros(0), np.zeros(0, bool), np.zeros(0), branch)
    if along is None:
        return _solve(model, chain_arrays(model), W, single, G, options, branch)
    return _solve(model, LoadedChain.of(model), along, single, G, options, branch)


def _solve(model, chain: ChainArrays, W, single, G, options: ChainOptions, branch: str) -> Equilibrium:
    """The branch rule over the candidates for the load rows W of ``chain`` (tip wrenches of a
    :class:`ChainArrays`, per-link loads of a :class:`LoadedChain`)."""
    N = W.shape[0]
    tol = options.residual_tol
    cands = _candidates(model, chain, W, G, options, branch)
    # candidate indices: 0 Newton from the start, 1 continuation from φ0, 2 continuation from the guess
    order = (0, 1) if branch == "lowest-energy" else (1, 0) if G is None else (0, 2, 1)
    pick = pick_branch(cands, order, branch, 1e-9 * chain.k_max, _start_rows(model, N))
    Theta = pick.Z
    res = chain.relative_residual(Theta, W)
    st = (res <= tol) & chain.stable(Theta, W)
    status, _ = outcomes(pick.chosen, cands, res <= tol, G is not None)
    ok = np.array([s.ok for s in status], dtype=bool)
    Phi = chain.relative(Theta)
    tips = chain.tip(Theta)
    V = chain.energy(Theta, W)
    known, lower = pick.lower_energy_known, pick.lower_energy
    if single:
        return Equilibrium(Phi[0], bool(ok[0]), float(res[0]), tips[0], bool(st[0]), status[0], float(V[0]),
                           bool(known[0]), float(lower[0]), branch)
    return Equilibrium(Phi, ok, res, tips, st, status, V, known, lower, branch)


def _start_rows(model, N) -> np.ndarray:
    """The no-load pose φ0 as absolute angles, one row per load."""
    return np.repeat(np.cumsum(model.phi0)[None, :], N, axis=0)


def _candidates(model, chain: ChainArrays, W, G, options: ChainOptions, branch: str) -> list[Candidate]:
    """[Newton from the start, continuation from φ0, (history with a guess) continuation from the guess]."""
    N = W.shape[0]
    Theta0 = _start_rows(model, N)
    start = np.cumsum(G, axis=1) if G is not None else Theta0.copy()
    T, _, _ = newton(chain, start, W, options)
    first = _candidate(chain, W, np.arange(N), T, None, Theta0, options)
    again = ~chain.convex(W)
    if branch == "history" and G is not None:
        again |= ~first.ok
    rows = np.flatnonzero(again)
    T, reached, _ = continuation(chain, W[rows], options, settle=branch == "history")
    cands = [first, _candidate(chain, W, rows, T, reached, Theta0, options)]
    if branch == "history" and G is not None:
        cands.append(_from_guess(model, chain, W, G, np.flatnonzero(~first.ok), Theta0, options))
    return cands


def _from_guess(model, chain: ChainArrays, W, G, rows, Theta0, options: ChainOptions) -> Candidate:
    """The continuation from the guess (module notes) for the loads ``rows``."""
    Wg = np.asarray(model.estimate_wrench(G[rows], return_observable=True)[0]).reshape(-1, 3)
    if isinstance(chain, LoadedChain):  # the tip wrench holding the guess, as per-link loads
        Wg = chain.from_tip(Wg)
    Tg, res_g, _ = descend(chain, np.cumsum(G[rows], axis=1), Wg, options)
    held = (res_g <= options.residual_tol) & chain.stable(Tg, Wg)  # the guess's state, stable under w_g
    r = rows[held]
    T, reached, _ = continuation(chain, W[r], options, start=Tg[held], W_start=Wg[held], settle=True)
    return _candidate(chain, W, r, T, reached, Theta0, options)


def _candidate(chain: ChainArrays, W, rows, T, reached, Theta0, options: ChainOptions) -> Candidate:
    """:func:`candidate` of the planar chain: residual, accepted (converged and stable), energy."""
    def measure(Tr, r):
        res = chain.relative_residual(Tr, W[r])
        return res, (res <= options.residual_tol) & chain.stable(Tr, W[r]), chain.energy(Tr, W[r])

    return candidate(Theta0, rows, T, reached, measure)


def _checked_inputs(model, wrench, guess):
    """(wrenches N×3, whether one wrench was given, guesses N×n or None) of :func:`solve_equilibrium`;
    a non-finite guess entry is replaced by the no-load angle."""
    W = real_array(wrench.wrenches if isinstance(wrench, LoadSet) else wrench,
                   "wrench must be finite [fx, fy, m] rows of numbers (N, N, N·mm)")
    single = W.ndim == 1
    W = np.atleast_2d(W)
    if W.ndim != 2 or W.shape[1] != 3 or not np.isfinite(W).all():
        raise ValueError(f"wrench must be finite [fx, fy, m] rows, got shape {W.shape}")
    if guess is None or W.shape[0] == 0:
        return W, single, None
    N, n = W.shape[0], model.dof
    G = np.atleast_2d(real_array(guess, "guess must be joint angles (numbers, rad)"))
    if G.shape != (N, n):
        raise ValueError(f"guess must be {N}×{n}, got {G.shape}")
    return W, single, np.where(np.isfinite(G), G, model.phi0[None, :])


def outcomes(chosen, cands: list[Candidate], converged, guess_given: bool,
             continuation_is_success: bool = True) -> tuple[list[Status], list[str]]:
    """(Status, message) per load from :func:`pick_branch`'s choice among [Newton from the start, the
    continuation from φ0, the continuation from the guess] (for the planar and the spatial chain).

    ``SUCCESS``: Newton's equilibrium, or without a guess the continuation's from φ0 (where it is
    Newton's too, the message is ``"newton"``; with ``continuation_is_success`` False, where it is not,
    ``SUCCESS_BY_CONTINUATION``: the spatial chain's convention). ``SUCCESS_BY_CONTINUATION``: a
    continuation's result although a guess was given. None chosen: ``UNSTABLE`` (``converged``: the
    returned state passed the residual check but is not stable), ``CONTINUATION_STALLED`` (a
    continuation stalled) or ``RESIDUAL_TOO_LARGE``.
    """
    newton, cont = cands[0], cands[1]
    same = newton.ok & (np.abs(cont.Z - newton.Z).max(axis=1) <= 1e-8 * (1 + np.abs(newton.Z).max(axis=1)))
    stalled = np.any([c.stalled for c in cands], axis=0)
    status, messages = [], []
    for i, c in enumerate(chosen):
        if c == 0 or (c == 1 and not guess_given and (same[i] or continuation_is_success)):
            status.append(Status.SUCCESS)
            messages.append("newton" if c == 0 or same[i] else "continuation from phi0")
        elif c > 0:
            status.append(Status.SUCCESS_BY_CONTINUATION)
            messages.append(f"continuation from {'phi0' if c == 1 else 'the guess'}")
        elif converged[i]:
            status.append(Status.UNSTABLE)
            messages.append("only an unstable equilibrium was found (the tangent stiffness is not positive definite)")
        else:
            status.append(Status.CONTINUATION_STALLED if stalled[i] else Status.RESIDUAL_TOO_LARGE)
            messages.append("no equilibrium found" + ("; the continuation stalled" if stalled[i] else ""))
    return status, messages
