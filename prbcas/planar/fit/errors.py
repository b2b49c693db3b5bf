"""What a fit reports when it cannot, or can only poorly, represent a member over its load set.

* :class:`FitError` (a ``ValueError``): the fit has no answer — Eq. (14) gives a non-positive or
  undetermined stiffness, or no continuum solve converged. The command line reports it as a fit
  failure (exit 1), not as a usage error.
* :class:`FitWarning` (a ``UserWarning``): the fit has an answer, but its own residual says the
  linear springs do not represent the member's joint torques over the load set
  (:data:`POOR_FIT_RESIDUAL`, see :func:`prbcas.planar.fit.decoupled.fit_prb`).
"""

from __future__ import annotations

#: A joint's fit is poor when the relative residual of Eq. (14), ρ_i = ‖τ_i − k_i Δφ_i‖ / ‖τ_i‖
#: (over the loads q), exceeds this: the spring then misses more than 1/4 of the joint's torque in
#: the 2-norm, i.e. R_i² = 1 − ρ_i² < 0.94. On the paper's loads its members give at most 0.066 with
#: equal segments (V-C, 3 DoF) and 0.11 over V-A's 82 unequal 3-DoF splits; a 3-DoF wire (S = 50 mm,
#: EI = 300 N·mm²) under fy up to 20 N gives 0.32, under moments to 120 N·mm (each segment coiled
#: beyond a full turn) 0.44.
POOR_FIT_RESIDUAL = 0.25


class FitError(ValueError):
    """A PRB fit that has no answer; the message says why and what to change."""


class FitWarning(UserWarning):
    """A PRB fit whose own residual says the model does not represent the member over its loads."""
