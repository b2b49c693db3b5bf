"""The load range, the Gaussian prior over it and the rule for what the data resolve.

Every estimator of :mod:`prbcas.estimation` follows one rule, with ``R`` the load range (3,) in
N, N, N·mm (given by the caller, or :func:`default_load_range`):

1. **Maximum likelihood when the data resolve every component.** The estimate minimises the whitened
   residual Φ(w) = |r(w)|² alone and its covariance is the plain Cramér-Rao bound C = (JᵀJ)⁻¹ at
   the estimate. The data resolve component j when its standard deviation sqrt(C_jj), which
   includes the uncertainty of the other components (a marginal, not a conditional, variance), is
   at most :data:`RESOLVED_FRACTION`·R_j.
2. **Otherwise a MAP estimate with an explicit prior**, independent Gaussians w_j ~ N(0, R_j²): the
   estimate minimises Φ(w) + Σ_j (w_j/R_j)², its covariance is the posterior one
   (JᵀJ + diag(R)⁻²)⁻¹, and the result says so (``WrenchEstimate.prior``). No component is held:
   a component the data do not resolve keeps a posterior standard deviation close to R_j, and the
   marginal variances of the others include it. ``observable[j]`` is then posterior
   std_j <= :data:`RESOLVED_FRACTION`·R_j: the data carry at least 3/4 of the information about it.

Why a prior and not the plain estimate with a huge variance: the covariance is a linearisation, and
when a component's standard deviation spans the member's nonlinear range (a straight catheter's
axial force: 31 mN against a buckling load of 17 mN with 25 camera points at σ = 0.02 mm), the
plain estimate wanders over that range and drags the correlated components with it, and their
normalised errors no longer average 1 (``python tests/test_estimation_rule.py`` measures it). The
prior keeps the estimate in the range where the loads are known to lie and the linearisation holds.

What the covariance means: in the maximum-likelihood case, the sampling covariance of the estimate
(Cramér-Rao). In the MAP case, the Bayesian posterior covariance: over loads drawn from the prior,
the normalised errors (ŵ_j − w_j)/std_j average 1; for one fixed load w its mean square is
((CFC)_jj + (C P w)_j²)/C_jj with F = JᵀJ and P = diag(R)⁻², about 1 for a load at one range from
zero, below 1 (conservative) for smaller loads and above 1 for loads outside the range: give the
load range the loads really have.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.checks import real_array
from .result import RCOND

#: Component j is resolved when its standard deviation is at most this fraction of its load range R_j.
RESOLVED_FRACTION = 0.5
#: The default load range, in natural scales (EI/S², EI/S², EI/S): π²/4, the Euler buckling load of a
#: cantilever for the forces (and the moment that turns the tip of a uniform member by π²/4 rad).
LOAD_RANGE_SCALE = np.pi**2 / 4


@dataclass(frozen=True)
class GaussianPrior:
    """The prior of a MAP estimate: independent Gaussians w_j ~ N(mean_j, std_j²).

    Attributes
    ----------
    mean : ndarray (3,)
        Zero: the load range is symmetric about the unloaded member.
    std : ndarray (3,)
        The load range R (N, N, N·mm).
    """

    mean: np.ndarray
    std: np.ndarray

    def residual(self, w) -> np.ndarray:
        """Whitened prior residual (mean − w)/std, stacked under the data's (y − ŷ)/σ."""
        return (self.mean - np.asarray(w, dtype=float)) / self.std

    def jacobian(self) -> np.ndarray:
        """d(w/std)/dw, stacked under the data's (dŷ/dw)/σ."""
        return np.diag(1.0 / self.std)

    def to_dict(self) -> dict:
        return {"kind": "gaussian", "mean": [float(v) for v in self.mean], "std": [float(v) for v in self.std]}


def default_load_range(scales) -> np.ndarray:
    """The load range used when none is given: :data:`LOAD_RANGE_SCALE` times the natural wrench scales."""
    return LOAD_RANGE_SCALE * np.asarray(scales, dtype=float)


def check_load_range(load_range, scales) -> np.ndarray:
    """(3,) positive finite magnitudes (N, N, N·mm), or the default; a ValueError otherwise."""
    if load_range is None:
        return default_load_range(scales)
    R = real_array(load_range, "load_range must be 3 positive numbers (fx, fy, m in N, N, N*mm)").ravel()
    if R.shape != (3,) or not np.isfinite(R).all() or (R <= 0).any():
        raise ValueError(f"load_range must be 3 positive finite numbers (largest |fx|, |fy| in N, |m| in N*mm), "
                         f"got {load_range!r}")
    return R


def prior_of(load_range) -> GaussianPrior:
    """The Gaussian prior N(0, diag(R)²) over a load range R."""
    R = np.asarray(load_range, dtype=float)
    return GaussianPrior(np.zeros(3), R.copy())


def resolved(std, load_range) -> np.ndarray:
    """Which components have std_j <= :data:`RESOLVED_FRACTION`·R_j (NaN and inf are not resolved)."""
    std = np.asarray(std, dtype=float)
    return np.isfinite(std) & (std <= RESOLVED_FRACTION * np.asarray(load_range, dtype=float))


def covariance(J: np.ndarray, scales: np.ndarray, prior: GaussianPrior | None = None) -> np.ndarray:
    """(JᵀJ)⁻¹, or the posterior (JᵀJ + diag(std)⁻²)⁻¹ with a prior, from an SVD in natural scales.

    Without a prior, numerically singular directions (singular value below RCOND of the largest)
    give an infinite variance to the components they move (squared weight above 0.1) and NaN
    covariances with them; with a prior the matrix always has full rank.
    """
    J = np.atleast_2d(np.asarray(J, dtype=float)).reshape(-1, 3)
    if prior is not None:
        J = np.vstack([J, prior.jacobian()])
    JD = np.vstack([J * scales[None, :], np.zeros((max(0, 3 - J.shape[0]), 3))])
    _, sv, Vt = np.linalg.svd(JD, full_matrices=False)
    keep = sv > RCOND * max(sv[0], np.finfo(float).tiny)
    V = Vt.T
    inv_s = np.where(keep, 1.0 / np.where(keep, sv, 1.0), 0.0)
    cov = ((V * inv_s**2) @ V.T) * np.outer(scales, scales)
    bad = (V[:, ~keep] ** 2).sum(axis=1) >= 0.1
    cov[bad, :] = np.nan
    cov[:, bad] = np.nan
    cov[bad, bad] = np.inf
    return cov


def rule_note(prior: GaussianPrior | None, observable: np.ndarray, load_range: np.ndarray) -> str:
    """The message's account of the rule: which estimate, which prior, what the data do not resolve."""
    from .result import WRENCH_NAMES

    R = ", ".join(f"{v:.3g}" for v in load_range)
    if prior is None:
        text = "; maximum likelihood: the data resolve every component"
    else:
        text = (f"; MAP estimate with the prior N(0, R²), R = ({R}) (N, N, N*mm): the data alone do not "
                "resolve every component, the covariance is the posterior one")
    names = [n for n, ok in zip(WRENCH_NAMES, observable) if not ok]
    if names:
        text += (f"; not resolved (std above {RESOLVED_FRACTION:g} of the load range): {', '.join(names)}")
    return text


def combine_with_prior(w0, C0, load_range, scales, informed=None):
    """The MAP estimate and posterior covariance from a data-only estimate w0 ~ N(w, C0) and N(0, R²).

    The Kalman update in natural scales: with H the orthonormal rows ``informed`` (k×3, default the
    identity) spanning the directions the data inform (the others carry no information: C0 and w0
    are zero there), S = H R² Hᵀ + H C0 Hᵀ, K = R² Hᵀ S⁻¹, ŵ = K H w0 and C = R² − K H R². Only S
    is inverted, so a huge C0 (a component the data barely see) is as well defined as a small one.
    """
    D = np.asarray(scales, dtype=float)
    u0 = np.asarray(w0, dtype=float) / D
    C0s = np.asarray(C0, dtype=float) / np.outer(D, D)
    Rm = np.diag((np.asarray(load_range, dtype=float) / D) ** 2)
    H = np.eye(3) if informed is None else np.atleast_2d(np.asarray(informed, dtype=float)).reshape(-1, 3)
    if H.shape[0] == 0:
        return np.zeros(3), Rm * np.outer(D, D)
    S = H @ (Rm + C0s) @ H.T
    K = np.linalg.solve(S, H @ Rm).T  # S symmetric: (S⁻¹ H Rm)ᵀ = Rm Hᵀ S⁻¹
    C = Rm - K @ H @ Rm
    return D * (K @ (H @ u0)), 0.5 * (C + C.T) * np.outer(D, D)


def rule_expression(w0, C0, load_range, scales):
    """CasADi twin of the rule for a full-rank data estimate: (ŵ, C, observable, used_prior) as SX/MX.

    The maximum-likelihood pair (w0, C0) when every data-only std_j = sqrt(C0_jj) is at most
    :data:`RESOLVED_FRACTION`·R_j, otherwise :func:`combine_with_prior` with H = I (what the exported
    C estimator evaluates).
    """
    import casadi as ca

    D = np.asarray(scales, dtype=float)
    R = np.asarray(load_range, dtype=float)
    Dm = ca.DM(np.outer(D, D))
    Rm = ca.DM(np.diag((R / D) ** 2))
    C0s = C0 / Dm
    S = Rm + C0s
    S = 0.5 * (S + S.T)
    K = ca.solve(S, Rm, "qr").T if isinstance(S, ca.MX) else ca.solve(S, Rm).T
    C_map = (Rm - ca.mtimes(K, Rm)) * Dm
    C_map = 0.5 * (C_map + C_map.T)
    w_map = ca.DM(D) * ca.mtimes(K, w0 / ca.DM(D))
    limit = ca.DM(RESOLVED_FRACTION * R)
    data_std = ca.sqrt(ca.diag(C0))
    ml = ca.logic_and(ca.logic_and(data_std[0] <= limit[0], data_std[1] <= limit[1]), data_std[2] <= limit[2])
    w = ca.if_else(ml, w0, w_map)
    C = ca.if_else(ml, C0, C_map)
    observable = ca.sqrt(ca.diag(C)) <= limit
    return w, C, observable, 1 - ml
