"""Profiles along a member: a property of arc length s given as a number, a callable or an expression.

Shared by every member model (the planar :class:`prbcas.Beam`, the spatial rod): a profile is
coerced once by :func:`as_profile`, evaluated on arrays by :func:`evaluate_profile`, and validated
on the whole interval [0, S] by :func:`check_profile` (finite everywhere; for a stiffness, strictly
positive and within :data:`POSITIVE_RANGE`). Expressions are checked symbolically for poles and
domain errors by :meth:`prbcas.core.profiles.expressions.SafeExpression.check_domain`, minima by
:func:`prbcas.core.profiles.validation.refined_minimum`, and then proven finite (and for a stiffness within
:data:`POSITIVE_RANGE`) everywhere on [0, S] by interval arithmetic
(:meth:`~prbcas.core.profiles.expressions.SafeExpression.check_bounded`), which no sampling can do. A
callable can only be sampled; :func:`check_at_points` then checks the values at a mesh's quadrature
points before any solve.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable

import numpy as np

from .expressions import ExpressionError, SafeExpression
from .validation import refined_minimum

#: A property along the member: a number, a callable of arc length s (works on floats; CasADi-aware
#: callables are accepted too) or an expression string in ``s`` (see :mod:`prbcas.expressions`).
Profile = float | Callable | str

#: Number of arc-length samples used to check that a profile is finite and, for a stiffness, positive.
CHECK_SAMPLES = 2001
#: Range accepted for a stiffness profile (EI, GJ in N·mm²). Only EI·(θ′)² and the load ratios
#: F·S²/EI matter, but values near the ends of the double range (subnormal EI such as 1e-320) make
#: the residual scale underflow, and the solves then stall in continuation for minutes instead of
#: failing or succeeding.
POSITIVE_RANGE = (1e-200, 1e200)


def as_profile(value, name: str):
    """Return ``(evaluator, description)`` for a number, callable or expression string."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number, a function of s or an expression string, got a bool")
    if isinstance(value, numbers.Real):
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"{name} must be finite, got {value!r}")
        return v, repr(v)
    if isinstance(value, str):
        try:
            expr = SafeExpression(value)
        except ExpressionError as exc:
            raise ValueError(f"{name}: {exc}") from None
        return expr, value
    if isinstance(value, SafeExpression):
        return value, value.text
    if callable(value):
        return value, getattr(value, "__name__", repr(value))
    raise ValueError(
        f"{name} must be a number, a function of arc length s or an expression string in s, "
        f"got {type(value).__name__}"
    )


def evaluate_profile(profile, s: np.ndarray) -> np.ndarray:
    """Evaluate a number, callable or expression at the float array ``s``."""
    if isinstance(profile, float):
        return np.full(s.shape, profile)
    try:
        out = np.asarray(profile(s), dtype=float)
        if out.shape == s.shape:
            return out
        if out.size == 1:
            return np.full(s.shape, float(out))
    except (TypeError, ValueError, AttributeError, NotImplementedError):
        pass
    # Fall back to one float at a time (callables written for scalars, or CasADi-based ones).
    return np.array([float(profile(float(si))) for si in s])




def check_profile(fn, label: str, length: float, positive: bool, samples: int = CHECK_SAMPLES) -> None:
    """Raise ValueError unless profile ``fn`` is finite on [0, length] (and, if ``positive``, > 0 there).

    Expressions are checked over the whole interval by :meth:`SafeExpression.check_domain`
    (denominators, log/sqrt/tan/asin/acos arguments, power bases), the minimum of a positive profile
    by :func:`refined_minimum`; callables are sampled (they cannot be inspected).
    """
    s = np.linspace(0.0, length, samples)
    if isinstance(fn, SafeExpression):
        try:
            fn.check_domain(0.0, length, samples)
        except ExpressionError as exc:
            raise ValueError(f"{label} = {fn.text!r} on [0, {length:g}] mm: {exc}") from None
    try:
        with np.errstate(all="ignore"):
            values = evaluate_profile(fn, s)
    except ZeroDivisionError:
        raise ValueError(f"{label} divides by zero somewhere on [0, {length:g}] mm") from None
    except Exception as exc:  # a user's callable may raise anything: say where it came from
        raise ValueError(f"{label} could not be evaluated on [0, {length:g}] mm: {exc}") from None
    bad = ~np.isfinite(values)
    if bad.any():
        where = s[np.argmax(bad)]
        raise ValueError(
            f"{label} must be finite on [0, {length:g}] mm, but is {values[bad][0]} at "
            f"s = {where:g} mm"
        )
    if positive and (values <= 0.0).any():
        i = int(np.argmax(values <= 0.0))
        raise ValueError(
            f"{label} must be strictly positive on [0, {length:g}] mm, but is "
            f"{values[i]:g} at s = {s[i]:g} mm"
        )
    if positive:
        lo_, hi_ = POSITIVE_RANGE
        outside = (values < lo_) | (values > hi_)
        if outside.any():
            i = int(np.argmax(outside))
            raise ValueError(
                f"{label} must lie in [{lo_:g}, {hi_:g}] N·mm² on [0, {length:g}] mm (beyond, "
                f"floating-point scaling breaks down), but is {values[i]:g} at s = {s[i]:g} mm"
            )
    if positive and not isinstance(fn, float):
        try:
            where, low = refined_minimum(lambda x, fn=fn: evaluate_profile(fn, x), 0.0, length,
                                         samples)
        except Exception:  # a callable that failed between samples: the sampled check stands
            where, low = None, 1.0
        if low <= 0.0:
            raise ValueError(
                f"{label} must be strictly positive on [0, {length:g}] mm, but is "
                f"{low:g} at s = {where:.6g} mm (between the sample points)"
            )
    if isinstance(fn, SafeExpression):  # the sound check: interval arithmetic over [0, S]
        try:
            fn.check_bounded(0.0, length, *(POSITIVE_RANGE if positive else (None, None)))
        except ExpressionError as exc:
            raise ValueError(f"{label} = {fn.text!r} on [0, {length:g}] mm {exc}") from None


def check_at_points(values, s, label: str, positive: bool) -> None:
    """Raise ValueError unless ``values`` of profile ``label`` at arc lengths ``s`` are usable.

    The last line of defence before a solve: the values a discretisation actually uses (at its
    quadrature points) must be finite, and for a stiffness within :data:`POSITIVE_RANGE`, whatever
    the checks over the whole interval concluded (a Python callable can only be sampled).
    """
    values = np.asarray(values, dtype=float).ravel()
    s = np.asarray(s, dtype=float).ravel()
    bad = ~np.isfinite(values)
    if positive:
        lo_, hi_ = POSITIVE_RANGE
        with np.errstate(invalid="ignore"):
            bad |= (values < lo_) | (values > hi_)
    if bad.any():
        i = int(np.argmax(bad))
        allowed = f"finite and in [{POSITIVE_RANGE[0]:g}, {POSITIVE_RANGE[1]:g}]" if positive else "finite"
        raise ValueError(f"{label} is {values[i]:g} at s = {s[i]:.9g} mm, a quadrature point of the mesh; it must be "
                         f"{allowed} there")
