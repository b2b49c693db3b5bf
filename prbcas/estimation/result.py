"""The result of a wrench estimate, its covariance from the Gauss-Newton normal matrix, input checks.

For whitened residuals r = (y_obs − y(w))/σ with Jacobian J = ∂r/∂w, the estimate's covariance in
the linear regime is (JᵀJ)⁻¹: the Gauss-Newton normal matrix JᵀJ is the Fisher information of
Gaussian noise, so this is also the Cramér-Rao bound. It is computed from the SVD of J·D, with D the
member's natural wrench scales (EI/S², EI/S², EI/S), so that "singular" means the same thing for a
stiff tube and a soft guide-wire. A direction with a singular value below ``RCOND`` times the largest
carries no information: the components it moves get an infinite variance
(:func:`prbcas.observability` reports this plain bound, however large). What the estimators report
when the data do not resolve a component within the load range (a MAP estimate with an explicit
prior, the posterior covariance, nothing held) is the rule of :mod:`.prior`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Singular values of the scaled Jacobian below RCOND·σ_max are taken as zero (no information).
RCOND = 1e-9
#: Former threshold (natural scales) above which the estimators held a direction at its start value;
#: kept for old imports. It is now :data:`.prior.LOAD_RANGE_SCALE`, the default load range.
UNOBSERVABLE_STD = np.pi**2 / 4

WRENCH_NAMES = ("fx", "fy", "m")


def wrench_scales(beam) -> np.ndarray:
    """Natural scales of [fx, fy, m] for a member: (EI/S², EI/S², EI/S) in N, N, N·mm."""
    S = beam.length
    EI = float(np.max(beam.EI(np.linspace(0.0, S, 65))))
    return np.array([EI / S**2, EI / S**2, EI / S])


def normal_matrix_inverse(J: np.ndarray, scales: np.ndarray, max_std: float | None = None):
    """(JᵀJ)⁻¹ with unobservable directions made explicit.

    ``max_std`` (natural scales): also drop directions less informative than that (None, what the
    estimators and :func:`prbcas.observability` use: only the numerically singular ones).

    Returns
    -------
    covariance : ndarray (3, 3)
        inf on the diagonal of unobservable components, NaN off the diagonal where undefined.
    observable : ndarray of bool (3,)
    pinv_step : callable
        r ↦ the minimum-norm least-squares step D·pinv(J·D)·r (zero along unobservable directions).
    """
    J = np.atleast_2d(np.asarray(J, dtype=float))
    rows = J.shape[0]
    JD = np.vstack([J * scales[None, :], np.zeros((max(0, 3 - rows), 3))])  # at least 3 rows for the SVD
    U, sv, Vt = np.linalg.svd(JD, full_matrices=False)
    U = U[:rows]
    keep = sv > RCOND * max(sv[0], np.finfo(float).tiny)
    if max_std is not None:
        keep &= sv > 1.0 / max_std
    V = Vt.T
    inv_s = np.where(keep, 1.0 / np.where(keep, sv, 1.0), 0.0)
    cov_scaled = (V * inv_s**2) @ V.T
    observable = (V[:, ~keep] ** 2).sum(axis=1) < 0.1
    cov = cov_scaled * np.outer(scales, scales)
    bad = ~observable
    cov[np.ix_(bad, np.arange(3))] = np.nan
    cov[np.ix_(np.arange(3), bad)] = np.nan
    cov[bad, bad] = np.inf

    def pinv_step(r):
        return scales * (V @ (inv_s * (U.T @ r)))

    return cov, observable, pinv_step


@dataclass
class WrenchEstimate:
    """A tip wrench estimated from observations of the member, with its uncertainty.

    Attributes
    ----------
    wrench : ndarray (3,)
        [fx, fy, m] (N, N, N·mm). Every component is estimated; none is held at its start value.
    covariance : ndarray (3, 3)
        Without a prior, (JᵀΣ⁻¹J)⁻¹ at the estimate (the Cramér-Rao bound of the model); with a
        prior, the posterior covariance (JᵀΣ⁻¹J + diag(R)⁻²)⁻¹ (:mod:`.prior`). Either way the
        marginal variance of a component includes the uncertainty of the others.
    residual : float
        Weighted RMS of the residuals, sqrt(mean(((y_obs − y)/σ)²)): about 1 when the noise model is
        right and the model fits (sqrt((m − 3)/m) for a maximum-likelihood fit when the noise was
        estimated).
    success : bool
        The fit converged (and, for the continuum method, every shape solved).
    status : Status
        The outcome (:class:`prbcas.Status`; its value is what JSON shows): SUCCESS when the fit
        converged, MAX_ITERATIONS, RESIDUAL_TOO_LARGE (no step lowered the residual) or the failed
        shape solve's own status.
    iterations : int
        Iterations of the fit (all passes: the noise-level fit, the MAP fit, the maximum-likelihood fit).
    observable : ndarray of bool (3,)
        Which components the data resolve: std_j <= :data:`.prior.RESOLVED_FRACTION`·R_j.
    method : str
        ``"continuum"``, ``"prb"``, ``"tip"`` or ``"tip-prb"``.
    arc_lengths : ndarray or None
        Arc lengths of the point observations (given, or estimated when they were unknown).
    noise_estimated : bool
        True when no noise level was given: σ was estimated from the residual (``sigma_hat``) and the
        covariance is in units of σ̂².
    solution : object or None
        The fitted model state (a :class:`prbcas.BeamSolution` for the continuum method, the joint
        angles for the PRB method).
    message : str
        What happened in words: the estimate (maximum likelihood, or MAP with its prior), which
        components the data do not resolve, and any model misfit.
    prior : GaussianPrior or None
        The prior of a MAP estimate (:class:`.prior.GaussianPrior`, N(0, diag(R)²)); None for the
        maximum-likelihood estimate (the data resolve every component).
    load_range : ndarray (3,) or None
        The load range R (N, N, N·mm) of the rule: given, or the member's default.
    sigma_hat : float or None
        The noise level estimated from the residual, σ̂ = sqrt(RSS/(m − p)) in the units of the
        observations (mm for points, 1/mm for curvatures), when no σ was given; None otherwise.
    """

    wrench: np.ndarray
    covariance: np.ndarray
    residual: float
    success: bool
    status: str
    iterations: int
    observable: np.ndarray
    method: str
    arc_lengths: np.ndarray | None = None
    noise_estimated: bool = False
    solution: object = field(default=None, repr=False)
    message: str = ""
    prior: object = None
    load_range: np.ndarray | None = None
    sigma_hat: float | None = None

    @property
    def std(self) -> np.ndarray:
        """Standard deviations of [fx, fy, m] (inf where unobservable)."""
        return np.sqrt(np.diag(self.covariance))

    def to_dict(self) -> dict:
        """Plain-data summary (JSON-ready, inf written as the string "inf")."""
        def num(v):
            return v if np.isfinite(v) else ("inf" if v > 0 else "-inf") if np.isinf(v) else "nan"

        return {
            "method": self.method,
            "wrench": dict(zip(WRENCH_NAMES, map(float, self.wrench))),
            "std": {k: num(float(v)) for k, v in zip(WRENCH_NAMES, self.std)},
            "observable": dict(zip(WRENCH_NAMES, map(bool, self.observable))),
            "covariance": [[num(float(v)) for v in row] for row in self.covariance],
            "residual": float(self.residual),
            "noise_estimated": bool(self.noise_estimated),
            "sigma_hat": None if self.sigma_hat is None else float(self.sigma_hat),
            "estimate": "maximum likelihood" if self.prior is None else "MAP",
            "prior": None if self.prior is None else self.prior.to_dict(),
            "load_range": None if self.load_range is None else [float(v) for v in self.load_range],
            "success": bool(self.success),
            "status": str(self.status),
            "message": self.message,
            "iterations": int(self.iterations),
        }


def misfit_note(rss: float, dof: int) -> str:
    """'' or a warning when the weighted residual is far above its χ²(dof) distribution (5 σ + 10).

    A model that cannot fit the observations within their noise (a PRB chain whose chords miss
    markers between its joints, a wrong σ, a load outside the tip-wrench model) has an error that its
    covariance does not describe.
    """
    if dof <= 0 or not np.isfinite(rss) or rss <= dof + 5.0 * np.sqrt(2.0 * dof) + 10.0:
        return ""
    return (f"; model misfit: weighted RSS {rss:.3g} for {dof} degrees of freedom, the error exceeds "
            "what the covariance describes")


def unobservable_note(observable: np.ndarray) -> str:
    """'' or '; unobservable: fx, ...' for a message."""
    names = [n for n, ok in zip(WRENCH_NAMES, observable) if not ok]
    return f"; unobservable from these observations: {', '.join(names)} (infinite variance)" if names else ""
