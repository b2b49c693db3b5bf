"""Interaction forces from an observed shape: where along the member it is touched, and how hard.

:func:`estimate_contact_forces` estimates k point forces at unknown arcs (s_c, f_cx, f_cy per
contact; dead forces in the base frame, as the loads of docs/loads.md), optionally with a known
distributed force (the weight) and a known or free tip wrench, from centreline points (arcs known or
not) and/or curvatures, by weighted least squares on the planar elastica
(:mod:`.contact_model`, :mod:`.contact_problem`, :mod:`.contact_fit`). ``contacts="auto"`` chooses k
by a stated criterion (:func:`choose_contacts`).

Honest estimates (the rule of :mod:`.prior`): every unknown is estimated, none is held. Each unknown
has a range τ: S/√12 for an arc (the spread of an arc uniform on the member), the load range for a
force or tip component (π²/4·EI/S², π²/4·EI/S by default, or ``load_range``). The maximum-likelihood
estimate is kept when the data resolve every unknown, i.e. its standard deviation from the full
Cramér-Rao bound σ̂²(JᵀJ)⁻¹ (a marginal: a force's includes the uncertainty of its arc) is at most
:data:`.prior.RESOLVED_FRACTION`·τ. Otherwise the estimate is the MAP one with an explicit Gaussian
prior (arcs N(S/2, τ²), forces and tip N(0, τ²)), its covariance the posterior one, and the result
says so (``.prior``); ``observable`` then marks what the data resolve at the posterior. A contact
whose arc the data cannot resolve (a tiny force, markers only proximal to it) is reported as such.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.status import Status
from .contact_fit import covariance, fit_contacts, levenberg_marquardt
from .contact_problem import ContactProblem
from .observations import Observations, as_array
from .prior import RESOLVED_FRACTION, default_load_range
from .result import wrench_scales

#: Most contacts estimated at once, and the largest k ``contacts="auto"`` tries.
MAX_CONTACTS, AUTO_MAX = 4, 3
#: Significance level of the χ² test of ``contacts="auto"`` with a given noise level.
ALPHA = 0.01


@dataclass
class ContactEstimate:
    """The estimate of :func:`estimate_contact_forces`.

    Attributes
    ----------
    arc : ndarray (k,)
        Contact arcs (mm), in increasing order.
    forces : ndarray (k, 2)
        Contact forces [fx, fy] (N, base frame).
    tip_wrench : ndarray (3,)
        The tip wrench: estimated with ``tip="free"``, else the one given (zero for "unloaded").
    covariance : ndarray (n, n)
        Over (s, fx, fy) per contact, then the tip wrench when free (mm, N, N·mm).
    std : ndarray (n,)
    observable : ndarray of bool (n,)
        What the data resolve (module notes), in the order of ``covariance``.
    residual : float
        Weighted RMS residual sqrt(|r|²/m) (1 when the model and noise level fit).
    sigma_hat : float or None
        The noise level estimated from the residual, sqrt(|r|²/(m − n)), when none was given.
    chi2, dof : float, int
        |r|² (whitened) and m − n.
    criterion : str
        How k was chosen (``contacts="auto"``), or "given".
    prior : dict or None
        The Gaussian prior of a MAP estimate (module notes), None for maximum likelihood.
    """

    arc: np.ndarray
    forces: np.ndarray
    tip_wrench: np.ndarray
    covariance: np.ndarray
    std: np.ndarray
    success: bool
    status: Status
    observable: np.ndarray
    residual: float
    iterations: int
    sigma_hat: float | None = None
    chi2: float = np.nan
    dof: int = 0
    criterion: str = "given"
    message: str = ""
    method: str = "continuum"
    candidates: dict = field(default_factory=dict)
    prior: dict | None = None

    @property
    def contacts(self) -> int:
        return int(self.arc.size)

    def to_dict(self) -> dict:
        """Plain data (JSON): non-finite numbers as None."""
        def plain(a):
            a = np.asarray(a, dtype=float)
            return np.where(np.isfinite(a), a, np.nan).tolist() if a.ndim else (float(a) if np.isfinite(a) else None)

        def clean(v):
            if isinstance(v, list):
                return [clean(x) for x in v]
            return None if isinstance(v, float) and not np.isfinite(v) else v

        return {"kind": "contact-forces", "contacts": self.contacts, "arc": clean(plain(self.arc)),
                "forces": clean(plain(self.forces)), "tip_wrench": clean(plain(self.tip_wrench)),
                "std": clean(plain(self.std)), "covariance": clean(plain(self.covariance)),
                "observable": [bool(v) for v in self.observable], "success": bool(self.success),
                "status": str(self.status), "residual": clean(float(self.residual)), "iterations": int(self.iterations),
                "sigma_hat": self.sigma_hat, "chi2": clean(float(self.chi2)), "dof": int(self.dof),
                "criterion": self.criterion, "message": self.message, "method": self.method, "prior": self.prior,
                "order": "(s, fx, fy) per contact, then the tip wrench (fx, fy, m) when estimated"}


def estimate_contact_forces(beam, points=None, s=None, sigma=None, *, curvatures=None, curvature_s=None,
                            sigma_curvature=None, contacts=1, tip="unloaded", distributed=None,
                            method="continuum", model=None, load_range=None) -> ContactEstimate:
    """Estimate point contact forces at unknown arcs from observed centreline points and/or curvatures.

    Parameters
    ----------
    beam : Beam
        A planar member, uniform or not (EI(s), κ0(s) profiles, smooth for spectral accuracy: a kink in a
        profile between contacts slows the convergence). Spatial members (``Rod``) are not supported yet.
    points, s, sigma, curvatures, curvature_s, sigma_curvature
        The observations, as :func:`prbcas.estimate_wrench_from_shape` takes them (``s=None``: the
        arcs of the points are unknown and handled by variable projection; ``sigma=None``: the noise
        level is estimated from the residual).
    contacts : int or "auto"
        Number k of point forces (1 … :data:`MAX_CONTACTS`), or ``"auto"`` (:func:`choose_contacts`).
    tip : "unloaded", "free" or array_like (3,)
        The tip wrench: zero, estimated too, or known [fx, fy, m] (N, N, N·mm).
    distributed : (qx, qy), optional
        A known uniform distributed force (N/mm), e.g. ``prbcas.gravity_load(beam)``.
    method : {"continuum", "prb"}
        The continuum model, or the fast path on the fitted chain ``model`` (:mod:`.contact_prb`: the
        contact acts at the chain point of its arc; points with known arcs only, no distributed load).
    model : PRBModel, optional
        Required with ``method="prb"``.
    load_range : array_like (3,), optional
        Range of [fx, fy, m] (N, N, N·mm) for what counts as resolved; default π²/4·(EI/S², EI/S², EI/S).

    Returns
    -------
    ContactEstimate
    """
    _check_member(beam)
    if method not in ("continuum", "prb"):
        raise ValueError(f"method must be 'continuum' or 'prb', got {method!r}")
    if method == "continuum" and model is not None:
        raise ValueError("model is only used with method='prb'")
    obs = Observations.build(beam.length, points, s, sigma, curvatures, curvature_s, sigma_curvature)
    tip_free, tip_known = check_tip(tip)
    q = _check_distributed(distributed)
    R = _check_range(load_range, beam)
    if method == "prb":
        from .contact_prb import check_prb

        check_prb(model, obs, q)
    chain = model if method == "prb" else None
    if isinstance(contacts, str) and contacts == "auto":
        return choose_contacts(beam, obs, tip_free, tip_known, q, R, chain)
    k = check_contacts(contacts)
    _check_capacity(obs, k, tip_free)
    return _estimate(beam, obs, k, tip_free, tip_known, q, R, chain)


def _estimate(beam, obs, k, tip_free, tip_known, q, R, chain=None) -> ContactEstimate:
    """The estimate by the rule of the module notes: maximum likelihood, or MAP when it leaves one unresolved."""
    if chain is None:
        problem = ContactProblem(beam, obs, k, tip_free, tip_known, q)
    else:
        from .contact_prb import ChainContactProblem

        problem = ChainContactProblem(chain, obs, k, tip_free, tip_known)
    n = problem.size
    ranges = np.r_[np.full(k, beam.length / np.sqrt(12.0)), np.tile(R[:2], k), R if tip_free else []]
    fit = fit_contacts(problem)
    if fit.state is None:
        nan = np.full((n, n), np.nan)
        return ContactEstimate(np.full(k, np.nan), np.full((k, 2), np.nan), np.asarray(tip_known, float), nan,
                               np.full(n, np.nan), False, fit.code, np.zeros(n, bool), np.nan, fit.iterations,
                               message=fit.message)
    m = fit.r.size
    dof = m - n
    sigma_hat = None
    if not obs.noise_given:
        sigma_hat = float(np.sqrt(fit.cost / dof)) if dof > 0 else None
    s2 = 1.0 if obs.noise_given else (sigma_hat**2 if sigma_hat else np.inf)
    cov = covariance(fit.J, problem.scales, s2)
    std = np.sqrt(np.diag(cov)) if n else np.zeros(0)
    observable = np.isfinite(std) & (std <= RESOLVED_FRACTION * ranges)
    prior, its = None, fit.iterations
    if n and not observable.all() and np.isfinite(s2):  # MAP with the explicit prior over the ranges
        mean = np.r_[np.full(k, beam.length / 2), np.zeros(2 * k), np.zeros(3) if tip_free else []]
        problem.prior, problem.noise = (mean, ranges), np.sqrt(s2)
        tries = [levenberg_marquardt(problem, fit.theta), fit_contacts(problem)]  # from the ML estimate, the starts
        its += sum(f.iterations for f in tries)
        solved = [f for f in tries if f.state is not None]
        good = [f for f in solved if f.code is Status.SUCCESS] or solved
        fit_map = min(good, key=lambda f: f.cost) if good else tries[0]
        if fit_map.state is not None:
            fit = fit_map
            prior = {"kind": "gaussian", "mean": mean.tolist(), "std": ranges.tolist()}
            cov = covariance(fit.J, problem.scales, 1.0, ranges)
            std = np.sqrt(np.diag(cov))
            observable = np.isfinite(std) & (std <= RESOLVED_FRACTION * ranges)
            fit.r = fit.r * np.sqrt(s2)  # back to the data's whitening by σ
    chi2 = float(fit.r @ fit.r)
    if sigma_hat is not None and prior is not None:
        sigma_hat = float(np.sqrt(chi2 / dof))
    theta = fit.theta
    tip_w = theta[3 * k:3 * k + 3] if tip_free else np.asarray(tip_known, float)
    msg = fit.message + _note(theta, k, observable, prior)
    order = _per_contact(k, n)  # θ is (arcs, forces, tip): report (s, fx, fy) per contact, then the tip
    cov, std, observable = cov[np.ix_(order, order)], std[order], observable[order]
    return ContactEstimate(theta[:k].copy(), theta[k:3 * k].reshape(k, 2).copy(), np.array(tip_w, float), cov, std,
                           fit.code is Status.SUCCESS, fit.code, observable, float(np.sqrt(chi2 / m)), its,
                           sigma_hat, chi2, dof, message=msg, prior=prior,
                           method="continuum" if chain is None else "prb")


def _per_contact(k: int, n: int) -> np.ndarray:
    """Indices taking θ = (s_1..s_k, f_1x, f_1y, …, tip) to (s_1, f_1x, f_1y, s_2, …, tip)."""
    per = [i for c in range(k) for i in (c, k + 2 * c, k + 2 * c + 1)]
    return np.array(per + list(range(3 * k, n)), dtype=int)


def _note(theta, k, observable, prior) -> str:
    msg = ""
    if prior is not None:
        msg += ("; the data alone do not resolve every unknown: MAP estimate with the Gaussian prior of .prior "
                "(arcs N(S/2, S²/12), forces N(0, load_range²)), posterior covariance")
    if k and not observable[:k].all():
        bad = [f"{theta[j]:.4g} mm" for j in range(k) if not observable[j]]
        msg += f"; the data do not resolve the arc of the contact(s) at {', '.join(bad)} (see std)"
    return msg


def choose_contacts(beam, obs, tip_free, tip_known, q, R, chain=None) -> ContactEstimate:
    """k = 0, 1, …, :data:`AUTO_MAX` (as the observations allow): the smallest k that fits.

    With a noise level: the smallest k whose whitened χ² passes the test χ² <= χ²_{1−α}(m − n), α =
    :data:`ALPHA` (the residual is as small as the noise explains). Without one: the k of least BIC,
    m·ln(|r|²/m) + n·ln m. ``.criterion`` says which, ``.candidates`` holds every k's statistic.
    """
    from scipy.stats import chi2 as chi2_dist

    fits, stats = {}, {}
    for k in range(AUTO_MAX + 1):
        if _capacity(obs, k, tip_free) < 0:
            break
        est = _estimate(beam, obs, k, tip_free, tip_known, q, R, chain)
        fits[k] = est
        m = est.dof + (3 * k + (3 if tip_free else 0))
        if obs.noise_given:
            limit = float(chi2_dist.ppf(1 - ALPHA, max(est.dof, 1)))
            stats[k] = (est.chi2, limit)
            if est.success and est.chi2 <= limit:
                est.criterion = f"chi2 test: the smallest k with chi2 = {est.chi2:.4g} <= {limit:.4g} " \
                                f"(the {1 - ALPHA:.0%} quantile for {est.dof} degrees of freedom)"
                est.candidates = stats
                return est
        else:
            n = 3 * k + (3 if tip_free else 0)
            stats[k] = float(m * np.log(max(est.chi2, 1e-300) / m) + n * np.log(m))
    if not fits:
        raise ValueError("the observations carry too few values for any number of contacts")
    if obs.noise_given:  # none passed: the best fit, said so
        k = min(fits, key=lambda j: fits[j].chi2 / max(fits[j].dof, 1))
        est = fits[k]
        est.criterion = f"chi2 test: no k <= {max(fits)} passed at {ALPHA:g}; the k of least chi2/dof"
    else:
        k = min((j for j in stats if fits[j].success), key=lambda j: stats[j], default=min(stats, key=stats.get))
        est = fits[k]
        est.criterion = f"BIC: k = {k} of least m ln(RSS/m) + n ln m"
    est.candidates = stats
    return est


# -- checks -------------------------------------------------------------------------------------------
def _check_member(beam) -> None:
    from ..planar.member import Beam

    if not isinstance(beam, Beam):
        kind = type(beam).__name__
        if kind == "Rod":
            raise ValueError("contact forces of a spatial member (Rod) are not supported yet: planar Beam only")
        raise ValueError(f"beam must be a prbcas.Beam, got {kind}")


def check_tip(tip):
    """(tip_free, known wrench) of the ``tip`` argument; a one-line error for anything else."""
    if isinstance(tip, str):
        if tip == "unloaded":
            return False, np.zeros(3)
        if tip == "free":
            return True, np.zeros(3)
        raise ValueError(f"tip must be 'unloaded', 'free' or a wrench [fx, fy, m], got {tip!r}")
    if isinstance(tip, bool):
        raise ValueError(f"tip must be 'unloaded', 'free' or a wrench [fx, fy, m], got {tip!r}")
    w = as_array(tip, "tip", "[fx, fy, m] (or 'unloaded', 'free')").ravel()
    if w.shape != (3,):
        raise ValueError(f"tip must be 'unloaded', 'free' or 3 numbers [fx, fy, m], got shape {w.shape}")
    return False, w


def _check_distributed(distributed) -> np.ndarray:
    if distributed is None:
        return np.zeros(2)
    if isinstance(distributed, str) or any(isinstance(v, (str, bool)) or callable(v) for v in distributed):
        raise ValueError("distributed must be two numbers (qx, qy) in N/mm (a uniform load such as the weight); "
                         "profiles of s are not supported by the contact estimator")
    q = as_array(distributed, "distributed", "(qx, qy) in N/mm").ravel()
    if q.shape != (2,):
        raise ValueError(f"distributed must be two numbers (qx, qy) in N/mm, got shape {q.shape}")
    return q


def _check_range(load_range, beam) -> np.ndarray:
    if load_range is None:
        return default_load_range(wrench_scales(beam))
    R = as_array(load_range, "load_range", "[fx, fy, m] (N, N, N·mm)").ravel()
    if R.shape != (3,) or (R <= 0).any():
        raise ValueError(f"load_range must be 3 positive numbers [fx, fy, m], got {load_range!r}")
    return R


def check_contacts(contacts) -> int:
    """The number of contacts, an integer 1 … MAX_CONTACTS; a one-line error for anything else."""
    if isinstance(contacts, bool) or not isinstance(contacts, (int, np.integer)):
        raise ValueError(f"contacts must be an integer 1 … {MAX_CONTACTS} or 'auto', got {contacts!r}")
    if not 1 <= contacts <= MAX_CONTACTS:
        raise ValueError(f"contacts must be 1 … {MAX_CONTACTS} or 'auto', got {contacts}")
    return int(contacts)


def _capacity(obs, k: int, tip_free: bool) -> int:
    """Observations left over once the unknowns are determined (at least 1 more without a noise level)."""
    n = 3 * k + (3 if tip_free else 0)
    return obs.count - n - (0 if obs.noise_given else 1)


def _check_capacity(obs, k: int, tip_free: bool) -> None:
    if _capacity(obs, k, tip_free) < 0:
        n = 3 * k + (3 if tip_free else 0)
        extra = "" if obs.noise_given else " (and one more to estimate the noise level, since sigma is not given)"
        raise ValueError(f"{k} contact(s){' and a free tip wrench' if tip_free else ''} have {n} unknowns, but the "
                         f"observations carry {obs.count} scalar values (a point counts 2 with s known, 1 without)"
                         f"{extra}: give more observations or ask for fewer contacts")
