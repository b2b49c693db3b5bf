"""The branch rules of :meth:`prbcas.spatial.SpatialPRBModel.equilibrium`, written once for every load.

A spatial chain's equilibrium K(φ − φ0) = τ(φ; g) is found by the rules of
:mod:`prbcas.planar.chain.equilibrium` (Newton from the guess, the stable branch continued from φ0,
the guess's own branch continued, then :func:`~prbcas.planar.chain.equilibrium.pick_branch`). What
differs between tip wrenches and loads along the rod is only how a load row g enters the chain's
functions: the tip wrench w itself (:class:`TipLoads`, the model's own mapped Functions) or the
per-segment load rows of :mod:`prbcas.spatial.chain_loads`. :func:`branch_rules` takes either as
``L``, an object with

* ``m`` (the model), ``n`` (its links), ``k_max`` (largest stiffness), ``options`` (ChainOptions),
  ``columns`` (the load row's force columns: moments live in the rest);
* ``newton(start, G)``, ``candidate(rows, Q, G, reached=None)``, ``continued(rows, G, Q0, G0)``,
  ``settle(Q, G, iterations)``, ``accepted(Q, G)``, ``residuals(Q, G)``, ``stable(Q, G)``;
* ``from_tip(W6)`` (the load rows of tip wrenches: how a guess's holding wrench enters);
* ``final_energy(Q, G, p)`` (the potential of the results, p their tip positions).
"""

from __future__ import annotations

import numpy as np

from ..planar.chain.equilibrium import outcomes, pick_branch
from .equilibrium import SpatialEquilibrium


def branch_rules(L, G, single: bool, guess, branch: str) -> SpatialEquilibrium:
    """The equilibria of the chain ``L.m`` under the load rows G (N × columns) by the branch rules.

    Parameters
    ----------
    L : object
        The load's view of the chain (module notes).
    G : ndarray (N, c)
        One load row per load.
    single : bool
        Return one configuration rather than a batch of one.
    guess : array_like (n, 3) or (N, n, 3), optional
        Configurations to start from (a NaN entry starts from φ0).
    branch : {"history", "lowest-energy"}
        Checked by the caller (:func:`prbcas.planar.chain.equilibrium.check_branch`).
    """
    model, N, m = L.m, G.shape[0], 3 * L.n
    phi0 = model.phi0.ravel()
    force = ~np.any(G[:, L.columns:] != 0, axis=1)
    if branch == "lowest-energy" and not force.all():
        raise ValueError("branch='lowest-energy' needs pure forces (at the tip and along the rod): a dead moment "
                         "in 3D has no potential")
    Z = None if guess is None else np.asarray(guess, dtype=float)
    if Z is not None:
        if Z.size != N * m:
            raise ValueError(f"guess must hold {N} configuration(s) of shape ({L.n}, 3), got shape {Z.shape}")
        Z = np.where(np.isfinite(Z.reshape(N, m)), Z.reshape(N, m), phi0[None])
    start = np.repeat(phi0[None], N, axis=0) if Z is None else Z
    cands = [L.candidate(np.arange(N), L.newton(start, G), G)]
    again = np.ones(N, bool) if Z is None or branch == "lowest-energy" else ~cands[0].ok | force
    cands.append(L.continued(np.flatnonzero(again), G, None, None))
    if branch == "history" and Z is not None:
        bad = np.flatnonzero(~cands[0].ok)  # the guess's state, settled under the wrench holding it:
        Gg = L.from_tip(model.estimate_wrench(Z[bad].reshape(-1, L.n, 3)).reshape(-1, 6)) if bad.size else G[bad]
        Qg = L.settle(Z[bad], Gg, L.options.max_iter) if bad.size else Z[bad]
        held = L.accepted(Qg, Gg)
        cands.append(L.continued(bad[held], G, Qg[held], Gg[held]))
    order = (0, 1) if branch == "lowest-energy" else (1, 0) if Z is None else (0, 2, 1)
    pick = pick_branch(cands, order, branch, 1e-9 * L.k_max, start)
    Q, res = pick.Z, L.residuals(pick.Z, G)  # a failed (NaN) row keeps a NaN residual: not accepted
    ok = np.isfinite(res) & (res <= L.options.residual_tol)
    stable = ok & L.stable(np.where(np.isfinite(Q), Q, 0.0), G)
    status, messages = outcomes(pick.chosen, cands, ok, Z is not None, continuation_is_success=False)
    p, R = model.tip(Q.reshape(N, L.n, 3)) if N > 1 else tuple(a[None] for a in model.tip(Q[0]))
    out = SpatialEquilibrium(Q.reshape(N, L.n, 3), p, R, ok, stable, res, status, messages, single,
                             L.final_energy(Q, G, p))
    out.lower_energy_known = bool(pick.lower_energy_known[0]) if single else pick.lower_energy_known
    out.lower_energy = float(pick.lower_energy[0]) if single else pick.lower_energy
    out.branch = branch
    return out


class TipLoads:
    """The tip wrenches' view of a :class:`prbcas.spatial.SpatialPRBModel` for :func:`branch_rules`: the load
    row is the wrench w (6 columns, forces first), the functions the model's own."""

    columns = 3

    def __init__(self, model, options):
        self.m, self.options, self.n = model, options, model.dof
        self.k_max = float(model.stiffness.max())

    @staticmethod
    def from_tip(W6):
        return W6

    def newton(self, start, W):
        return self.m._newton(start, W, self.options)

    def candidate(self, rows, Q, W, reached=None):
        return self.m._candidate(rows, Q, W, self.options, reached)

    def continued(self, rows, W, Q0, W0):
        return self.m._continued(rows, W, Q0, W0, self.options)

    def settle(self, Q, W, iterations):
        return self.m._settle(Q, W, self.options, iterations)

    def accepted(self, Q, W):
        return self.m._accepted(Q, W, self.options)

    def residuals(self, Q, W):
        return self.m._residuals(Q, W)

    def stable(self, Q, W):
        return self.m._stable(Q, W)

    def final_energy(self, Q, W, p):
        return self.m._energy(Q, W, p)
