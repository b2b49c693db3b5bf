"""The result of a spatial chain equilibrium solve (:meth:`prbcas.spatial.SpatialPRBModel.equilibrium`, and
:func:`prbcas.spatial.chain_loads.loaded_equilibrium` under loads along the rod)."""

from __future__ import annotations

import warnings

import numpy as np


class SpatialEquilibrium:
    """Chain equilibria under tip wrenches (arrays over loads, or single values for one wrench).

    The attributes are named as :class:`prbcas.Equilibrium`'s (the planar chain's) for the same things.

    Attributes
    ----------
    phi : ndarray (N, n, 3)
        Joint coordinates (rotation vectors) solving K(φ − φ0) = J(φ)ᵀw. (``q`` is the deprecated
        name of the previous release.)
    energy : ndarray (N,)
        The potential ½ Σ k (φ − φ0)² − F·p̂ (N·mm) where the load is a pure force (with loads along
        the rod, minus the work of all its forces); NaN where it has a moment (a dead moment in 3D has
        no potential).
    tip_position : ndarray (N, 3)
    tip_rotation : ndarray (N, 3, 3)
    success : ndarray of bool
        Residual check passed.
    stable : ndarray of bool
        Every eigenvalue of the tangent stiffness has a positive real part (module notes).
    residual : ndarray
        Relative residual.
    status : list of Status
        SUCCESS (Newton from the guess), SUCCESS_BY_CONTINUATION, UNSTABLE (converged, not stable)
        or CONTINUATION_STALLED (no equilibrium found).
    messages : list of str
        Per-load detail. For one wrench, ``status`` is one member and the detail is ``message``.
    branch : str
        The branch rule that chose the equilibrium (``"history"`` or ``"lowest-energy"``; set by
        :meth:`prbcas.spatial.SpatialPRBModel.equilibrium`).
    lower_energy_known, lower_energy : ndarray
        Whether a stable equilibrium of lower energy was found among the candidates, and its energy
        (NaN where none): the answer follows the history, not a global minimum.
    """

    def __init__(self, phi, tip_position, tip_rotation, success, stable, residual, status, messages, single,
                 energy=None):
        take = (lambda a: a[0]) if single else (lambda a: a)
        self.phi, self.tip_position, self.tip_rotation = take(phi), take(tip_position), take(tip_rotation)
        self.success, self.stable, self.residual = take(success), take(stable), take(residual)
        self.status = take(status)
        self.energy = take(np.full(len(status), np.nan) if energy is None else energy)
        if single:
            self.message = messages[0]
        else:
            self.messages = messages

    @property
    def q(self) -> np.ndarray:
        """Deprecated name of :attr:`phi`."""
        warnings.warn("SpatialEquilibrium.q is deprecated; use .phi (the name the planar Equilibrium uses)",
                      DeprecationWarning, stacklevel=2)
        return self.phi

    def __repr__(self):
        return f"SpatialEquilibrium(success={self.success}, stable={self.stable}, status={self.status!r})"
