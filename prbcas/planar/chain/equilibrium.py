"""Equilibrium of the PRB chain under tip wrenches: K(φ − φ0) = J(φ)ᵀw, stable, on a documented branch.

The equilibrium is a stationary point of the chain's potential V(φ) = ½(φ − φ0)ᵀK(φ − φ0) − wᵀp̂(φ)
(Eq. 7 with the springs of Section III). A chain under a large load has many (joints turned by
±2π, a folded chain pulled straight, saddles), so which one is returned is part of the answer.
Two solvers propose candidates:

* **Newton from the guess** (default φ0), for every load;
* **load continuation** from the no-load pose (λ·w, λ: 0 → 1, each step to a *stable* equilibrium,
  :func:`prbcas.planar.chain.newton.continuation`), which follows the branch the member takes as the load
  grows; run for every load where V is not convex (below).

The result is the **stable equilibrium of lowest potential energy** among the candidates; at equal
energy (the same equilibrium) Newton's is kept. Where V is strictly convex for every configuration
(:meth:`~prbcas.planar.chain.closed_form.ChainArrays.convex`: small loads, as in the paper's load sets) it
has exactly one stationary point, which both solvers would return, so Newton alone is run.

Success means: relative residual within ``options.residual_tol``, *and* stable (∇²V positive
definite, by the LDLᵀ pivots of its tridiagonal form in the absolute angles). Every load carries a
:class:`prbcas.Status`: ``SUCCESS`` (Newton's candidate, or the continuation's when no guess was
given); ``SUCCESS_BY_CONTINUATION`` (a guess was given, but it failed or led to a higher-energy
equilibrium than the continuation's); ``UNSTABLE`` (only unstable equilibria were found);
``CONTINUATION_STALLED`` (the stable branch from φ0 ends before the full load and Newton found
nothing either: e.g. a symmetric chain compressed past buckling, where a small lateral force selects
a buckled branch); ``RESIDUAL_TOO_LARGE`` (nothing converged). Everything runs in NumPy on the O(n)
closed forms of :mod:`prbcas.planar.chain.closed_form`, batched over loads.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...core.options import ChainOptions
from ...core.status import Status
from ..loads import LoadSet
from .closed_form import ChainArrays
from .newton import continuation, newton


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
    """

    phi: np.ndarray
    success: np.ndarray
    residual: np.ndarray
    tip: np.ndarray
    stable: np.ndarray
    status: list = field(default_factory=list)
    energy: np.ndarray | float = 0.0

    @property
    def tip_position(self) -> np.ndarray:
        """Tip position [x, y] (mm) of :attr:`tip` (the name the spatial chain's result uses)."""
        return self.tip[..., :2]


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


def solve_equilibrium(model, wrench, guess=None, options: ChainOptions | None = None) -> Equilibrium:
    """Equilibria of ``model`` (a :class:`prbcas.PRBModel`) under tip wrench(es); see the module notes."""
    options = options or ChainOptions()
    W, single, G = _checked_inputs(model, wrench, guess)
    N, n = W.shape[0], model.dof
    if N == 0:  # no loads: empty results
        return Equilibrium(np.zeros((0, n)), np.zeros(0, bool), np.zeros(0), np.zeros((0, 3)), np.zeros(0, bool),
                           [], np.zeros(0))
    chain = chain_arrays(model)
    tol = options.residual_tol
    e_tol = 1e-9 * chain.k_max

    # candidates, in order of preference at equal energy: Newton's from the guess, the continuation's
    best_T = np.repeat(np.cumsum(model.phi0)[None, :], N, axis=0)
    best_V = np.full(N, np.inf)
    best_from = np.full(N, -1)
    fallback_T, fallback_res = best_T.copy(), np.full(N, np.inf)  # the best non-stable result, for failures

    def offer(T, res, source, rows=None):
        rows = np.arange(N) if rows is None else rows
        Wr = W[rows]
        conv = res <= tol
        st = conv & chain.stable(T, Wr)
        V = chain.energy(T, Wr)
        better = st & (V < best_V[rows] - e_tol)
        q = rows[better]
        best_T[q], best_V[q], best_from[q] = T[better], V[better], source
        worse = ~st & (res < fallback_res[rows]) & (best_from[rows] < 0)
        q = rows[worse]
        fallback_T[q], fallback_res[q] = T[worse], res[worse]

    # Newton from the guess (or φ0) for every load; where V is convex for every configuration
    # (small loads) its one stationary point is the answer of every rule, so that is all. The other
    # loads also get the load continuation from φ0.
    start = np.cumsum(G, axis=1) if G is not None else best_T.copy()
    T, res, _ = newton(chain, start, W, options)
    offer(T, res, 0)
    rest = np.flatnonzero(~chain.convex(W))
    stalled = np.zeros(N, dtype=bool)
    if rest.size:
        T, reached, _ = continuation(chain, W[rest], options)
        res = np.where(reached, chain.relative_residual(T, W[rest]), np.inf)
        offer(T, res, 1, rest)
        stalled[rest[~reached]] = True

    found = best_from >= 0
    Theta = np.where(found[:, None], best_T, fallback_T)
    res = chain.relative_residual(Theta, W)
    st = (res <= tol) & chain.stable(Theta, W)
    status = _statuses(found & st, res <= tol, stalled, (best_from == 1) & (G is not None))
    ok = np.array([s.ok for s in status], dtype=bool)
    Phi = chain.relative(Theta)
    tips = chain.tip(Theta)
    V = chain.energy(Theta, W)
    if single:
        return Equilibrium(Phi[0], bool(ok[0]), float(res[0]), tips[0], bool(st[0]), status[0], float(V[0]))
    return Equilibrium(Phi, ok, res, tips, st, status, V)


def _checked_inputs(model, wrench, guess):
    """(wrenches N×3, whether one wrench was given, guesses N×n or None) of :func:`solve_equilibrium`;
    a non-finite guess entry is replaced by the no-load angle."""
    W = np.asarray(wrench.wrenches if isinstance(wrench, LoadSet) else wrench, dtype=float)
    single = W.ndim == 1
    W = np.atleast_2d(W)
    if W.ndim != 2 or W.shape[1] != 3 or not np.isfinite(W).all():
        raise ValueError(f"wrench must be finite [fx, fy, m] rows, got shape {W.shape}")
    if guess is None or W.shape[0] == 0:
        return W, single, None
    N, n = W.shape[0], model.dof
    G = np.atleast_2d(np.asarray(guess, float))
    if G.shape != (N, n):
        raise ValueError(f"guess must be {N}×{n}, got {G.shape}")
    return W, single, np.where(np.isfinite(G), G, model.phi0[None, :])


def _statuses(success, converged, stalled, by_continuation) -> list[Status]:
    """Per load: success (by the continuation where it beat Newton from a given guess), unstable
    (converged but not stable), the continuation stalled, or the residual too large."""
    status = []
    for q in range(success.size):
        if success[q]:
            status.append(Status.SUCCESS_BY_CONTINUATION if by_continuation[q] else Status.SUCCESS)
        elif converged[q]:
            status.append(Status.UNSTABLE)
        elif stalled[q]:
            status.append(Status.CONTINUATION_STALLED)
        else:
            status.append(Status.RESIDUAL_TOO_LARGE)
    return status
