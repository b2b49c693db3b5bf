"""The options of Algorithm 1 (:func:`prbcas.fit_prb_coupled`) and the IPOPT settings they give.

:class:`CoupledOptions` gathers every tuning knob of the coupled fit of Eq. (8): the starting point,
the Hessian, the formulation, the price of E_x*, the regularisation, the stiffness bound and
IPOPT's budget and tolerance. It is immutable and checked when built, so a bad value is refused
with a one-line message before any NLP is built. :func:`ipopt_settings` turns the IPOPT part into
``casadi.nlpsol`` options, the same for the reduced NLP (:mod:`prbcas.planar.fit.coupled_nlp`) and
the full one (:mod:`prbcas.planar.fit.coupled_full`).
"""

from __future__ import annotations

import dataclasses
import numbers
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

STARTS = ("unloaded", "equilibrium", "decoupled")
FORMULATIONS = ("reduced", "full")
HESSIANS = ("exact", "gauss-newton")
#: ρ of the log-stiffness pull of the reduced form (see :class:`CoupledOptions`).
DEFAULT_REGULARIZATION = 1e-8
#: Largest IPOPT iteration budget accepted (the bound of :class:`prbcas.IpoptOptions`); IPOPT itself
#: stores it as a 32-bit int and, given more, prints its option list and fails.
MAX_ITER = 100_000


def _check_weight(weight) -> float:
    if isinstance(weight, bool) or not isinstance(weight, numbers.Real) or not np.isfinite(weight) or weight <= 0:
        raise ValueError(f"weight must be a positive finite number (the price of E_x* in E_f* units), got {weight!r}")
    return float(weight)


def _check_positive(value, name, allow_none=True, allow_zero=False):
    if value is None and allow_none:
        return None
    if (isinstance(value, bool) or not isinstance(value, numbers.Real) or not np.isfinite(value)
            or value < 0 or (value == 0 and not allow_zero)):
        raise ValueError(f"{name} must be a {'non-negative' if allow_zero else 'positive'} number, got {value!r}")
    return float(value)


def _check_choice(value, name, choices):
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
    return value


@dataclass(frozen=True)
class CoupledOptions:
    """Options of the coupled fit (Algorithm 1, Eq. 8), :func:`prbcas.fit_prb_coupled`.

    Attributes
    ----------
    start : {"unloaded", "equilibrium", "decoupled"}
        Starting point. All start from segment ends at equal arc lengths σ_i = i·S/n on the unloaded
        centreline. ``"unloaded"``: k_i = EI_i/l_i and φ^q = φ^0 for every load. ``"equilibrium"``:
        the same chain, φ^q its equilibrium under w^q. ``"decoupled"``: Algorithm 2's model
        (:func:`prbcas.fit_prb`, its k and its IK φ^q of the deformed shapes at those arc lengths;
        its segments become the chords between them) — Algorithm 1 as a refinement of Algorithm 2.
        The full formulation accepts the first two.
    hessian : {"exact", "gauss-newton"}
        Exact Hessian of the Lagrangian, or 2·JᵀJ of the per-load residuals (reduced form only).
    formulation : {"reduced", "full"}
        The reduced NLP (default) or the paper's full one (reference; exact Hessian only).
    weight : float or tuple of float
        Price of E_x* in units of E_f*. A sequence (kept as a tuple) solves the same NLP (built once)
        for each weight, each from the last converged solution, giving one model per weight.
    regularization : float, optional
        ρ >= 0: adds ρ·mean((log k − log k^ref)²), k^ref_i = EI_i/l_i, which makes the flat optimum
        unique (:mod:`prbcas.planar.fit.coupled_nlp`). None (default): :data:`DEFAULT_REGULARIZATION`
        (1e-8) for the reduced form, 0 for the full one (:attr:`rho`); 0 is the paper's problem. For
        n > 3 on nearly linear load sets that problem has a flat valley of optima (the loads identify
        little more than the 3×3 tip compliance), in which IPOPT creeps and stops at its acceptable
        level; 1e-8 weighs the valley without visibly moving the fit (measured: CTR, n = 5, N = 100,
        E_x* 1.9e-10 with it against 1.5e-11 without, both far below Algorithm 2's 5.7e-6).
    k_max : float, optional
        Upper bound of every k_i (N·mm/rad); default K_MAX_REL·k_ref, k_ref = n·mean(EI)/S.
    max_iter : int
        IPOPT's iteration budget per solve, 0 … :data:`MAX_ITER` (100 000; the only budget used by
        default).
    tol : float
        IPOPT ``tol`` (its default 1e-8). The reduced form hands IPOPT the objective divided by its
        data scale (:attr:`CoupledNLP.objective_scale`, the mean squared relative tip deflection), so
        the tolerance is relative to the deflections being fitted.
    max_wall_time : float, optional
        IPOPT wall-clock limit (s); off by default (the outcome would depend on the machine).
    ipopt_options : mapping, optional
        Extra IPOPT options (without the ``ipopt.`` prefix), applied last; kept as a tuple of
        (name, value) pairs (none by default).

    IPOPT's other settings, its acceptable level among them, stay at IPOPT's defaults; so the budget
    may be 0 (IPOPT then only evaluates the start), which :class:`prbcas.IpoptOptions` does not allow.
    """

    start: str = "unloaded"
    hessian: str = "exact"
    formulation: str = "reduced"
    weight: float | tuple[float, ...] = 1.0
    regularization: float | None = None
    k_max: float | None = None
    max_iter: int = 3000
    tol: float = 1e-8
    max_wall_time: float | None = None
    ipopt_options: tuple = ()

    def __post_init__(self):
        weight = self.weight
        if isinstance(weight, (list, tuple, np.ndarray)):
            weights = tuple(_check_weight(w) for w in weight)
            if not weights:
                raise ValueError("weight must be a positive number or a non-empty sequence of them")
            object.__setattr__(self, "weight", weights)
        else:
            object.__setattr__(self, "weight", _check_weight(weight))
        _check_choice(self.start, "start", STARTS)
        _check_choice(self.hessian, "hessian", HESSIANS)
        _check_choice(self.formulation, "formulation", FORMULATIONS)
        if self.regularization is not None:
            object.__setattr__(self, "regularization", _check_positive(
                self.regularization, "regularization", allow_none=False, allow_zero=True))
        if self.formulation == "full" and (self.start == "decoupled" or self.hessian != "exact" or self.rho):
            raise ValueError("formulation='full' supports start 'unloaded' or 'equilibrium', the exact Hessian and "
                             "no regularization")
        object.__setattr__(self, "max_wall_time", _check_positive(self.max_wall_time, "max_wall_time"))
        object.__setattr__(self, "k_max", _check_positive(self.k_max, "k_max"))
        if (isinstance(self.max_iter, bool) or not isinstance(self.max_iter, numbers.Integral)
                or not 0 <= self.max_iter <= MAX_ITER):
            raise ValueError(f"max_iter must be an integer in [0, {MAX_ITER}] (IPOPT's iteration budget), "
                             f"got {self.max_iter!r}")
        object.__setattr__(self, "max_iter", int(self.max_iter))
        object.__setattr__(self, "tol", _check_positive(self.tol, "tol", allow_none=False))
        object.__setattr__(self, "ipopt_options", _pairs(self.ipopt_options))

    @property
    def weights(self) -> tuple[float, ...]:
        """The weights to solve for, in order (one for a single weight)."""
        return self.weight if isinstance(self.weight, tuple) else (self.weight,)

    @property
    def many(self) -> bool:
        """Whether :attr:`weight` is a sequence (the fit then returns one model per weight)."""
        return isinstance(self.weight, tuple)

    @property
    def rho(self) -> float:
        """The regularisation ρ used: :attr:`regularization`, or the formulation's default."""
        if self.regularization is not None:
            return self.regularization
        return DEFAULT_REGULARIZATION if self.formulation == "reduced" else 0.0

    def with_overrides(self, **changes) -> CoupledOptions:
        """A copy with the fields in ``changes`` that are not None replaced (and checked again): the
        keyword arguments of :func:`prbcas.fit_prb_coupled` over its ``options``."""
        given = {key: value for key, value in changes.items() if value is not None}
        return dataclasses.replace(self, **given) if given else self


def _pairs(ipopt_options) -> tuple:
    if ipopt_options is None:
        return ()
    if isinstance(ipopt_options, tuple):
        items = ipopt_options
    elif isinstance(ipopt_options, Mapping):
        items = tuple(ipopt_options.items())
    else:
        raise ValueError(f"ipopt_options must be a mapping of IPOPT option names to values, got {ipopt_options!r}")
    for pair in items:
        if not (isinstance(pair, tuple) and len(pair) == 2 and isinstance(pair[0], str)):
            raise ValueError(f"ipopt_options must map IPOPT option names (str) to values, got {pair!r}")
    return items


def ipopt_settings(tol: float, max_iter: int, max_wall_time: float | None = None, ipopt_options=None,
                   **settings) -> dict:
    """``casadi.nlpsol`` options of Algorithm 1's IPOPT: quiet, no exception on failure, ``tol``,
    ``max_iter``, the further IPOPT ``settings`` (names without the ``ipopt.`` prefix), the wall-clock
    limit if any, then ``ipopt_options`` (a mapping or (name, value) pairs) applied last."""
    opts = {
        "error_on_fail": False,
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.tol": tol,
        "ipopt.max_iter": int(max_iter),
        **{f"ipopt.{key}": value for key, value in settings.items()},
    }
    if max_wall_time is not None:
        opts["ipopt.max_wall_time"] = max_wall_time
    items = ipopt_options.items() if isinstance(ipopt_options, Mapping) else (ipopt_options or ())
    for key, value in items:
        opts[f"ipopt.{key}"] = value
    return opts
