"""Interval arithmetic on safe expressions: a proof that a profile is finite (and bounded) on [0, S].

Sampling a function, however densely and with whatever refinement, cannot prove anything about it
between the samples: ``1/sin(1e10*s + 0.5)`` or an EI dipping below zero on an interval of width
1e-4 pass any sampled check (issue 15). Interval arithmetic can: each node of the expression tree of
:class:`prbcas.core.profiles.expressions.SafeExpression` is evaluated on an interval of s, giving an
interval guaranteed to contain every value the sub-expression takes there (outward rounding by one
ulp per operation covers the round-off of the floating-point evaluation). A division whose
denominator interval contains 0, a ``log``/``sqrt``/``asin``/``acos``/non-integer power whose argument
interval leaves the domain, a ``tan`` whose argument interval contains a pole, or an ``inf − inf``
marks the piece as not proven. Pieces that are not proven are bisected (breadth first, all pieces
of a level at once with NumPy); at each level the numerical value at the pieces' ends and midpoints
is checked, which turns a real defect into a concrete counterexample ("EI is -1 at s = 2.0013").

:func:`prove_bounded` returns when every piece is proven, raises with a counterexample when one is
found, and refuses (raises "cannot be shown ...") when the pieces left unproven exceed
:data:`MAX_PIECES` or :data:`MAX_LEVELS` bisections: refusing what cannot be bounded is sound, as the
values between check points are then unknown.
"""

from __future__ import annotations

import ast
import math

import numpy as np

#: Pieces [0, S] is cut into before the first evaluation.
INITIAL_PIECES = 64
#: Most pieces left unproven at one bisection level before the expression is refused.
MAX_PIECES = 4096
#: Most bisection levels (64 pieces halved 52 times reach the spacing of doubles on [0, S]).
MAX_LEVELS = 52

_TWO_PI = 2.0 * math.pi


class Unproven(ValueError):
    """The expression could not be shown finite/bounded on the interval (message names where)."""


def _out(lo, hi):
    """Outward rounding by one ulp: the interval then contains the exact result of the operation."""
    return np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)


class _Evaluator:
    """Evaluates a tree on many intervals [lo_s, hi_s] of s at once; records pieces left unproven."""

    def __init__(self, lo_s, hi_s):
        self.lo_s, self.hi_s = lo_s, hi_s
        self.bad = np.zeros(lo_s.shape, dtype=bool)
        self.reason = np.full(lo_s.shape, None, dtype=object)

    def mark(self, where, node, why):
        new = where & ~self.bad
        if new.any():
            self.reason[new] = f"{why} {ast.unparse(node)}"
        self.bad |= where

    def eval(self, node):
        with np.errstate(all="ignore"):
            lo, hi = self._eval(node)
            nan = np.isnan(lo) | np.isnan(hi)
            if nan.any():  # inf - inf of overflowed values: not proven, and the bounds are unknown
                self.mark(nan, node, "an undefined value (such as inf - inf or 0*inf) in")
                lo, hi = _unbounded(nan, lo, hi)
            return lo, hi

    def _eval(self, node):
        if isinstance(node, ast.Constant):
            v = np.full(self.lo_s.shape, float(node.value))
            return v, v.copy()
        if isinstance(node, ast.Name):
            if node.id == "s":
                return self.lo_s.copy(), self.hi_s.copy()
            v = np.full(self.lo_s.shape, math.pi if node.id == "pi" else math.e)
            return _out(v, v)
        if isinstance(node, ast.UnaryOp):
            lo, hi = self.eval(node.operand)
            return (-hi, -lo) if isinstance(node.op, ast.USub) else (lo, hi)
        if isinstance(node, ast.BinOp):
            if isinstance(node.op, ast.Pow):
                return self._power(node)
            a_lo, a_hi = self.eval(node.left)
            b_lo, b_hi = self.eval(node.right)
            op = type(node.op)
            if op is ast.Add:
                return _out(a_lo + b_lo, a_hi + b_hi)
            if op is ast.Sub:
                return _out(a_lo - b_hi, a_hi - b_lo)
            if op is ast.Div:
                zero = (b_lo <= 0) & (b_hi >= 0)
                self.mark(zero, node.right, "a denominator that may vanish:")
                b_lo, b_hi = np.where(zero, 1.0, b_lo), np.where(zero, 1.0, b_hi)
                b_lo, b_hi = _out(1.0 / b_hi, 1.0 / b_lo)
                return _unbounded(zero, *self._product(node, a_lo, a_hi, b_lo, b_hi))
            return self._product(node, a_lo, a_hi, b_lo, b_hi)
        return self._call(node)

    def _product(self, node, a_lo, a_hi, b_lo, b_hi):
        """Interval product. A corner 0·inf is 0 for the bounds (the values near it are finite products),
        but the piece is not proven: the floating-point evaluation may meet 0·inf = NaN there."""
        corners = np.stack([a_lo * b_lo, a_lo * b_hi, a_hi * b_lo, a_hi * b_hi])
        undefined = np.isnan(corners)
        if undefined.any():
            self.mark(undefined.any(axis=0), node, "an undefined value (such as 0*inf) in")
            corners = np.where(undefined, 0.0, corners)
        return _out(corners.min(axis=0), corners.max(axis=0))

    def _power(self, node):
        a_lo, a_hi = self.eval(node.left)
        exponent, sign = node.right, 1.0
        if isinstance(exponent, ast.UnaryOp):
            sign = -1.0 if isinstance(exponent.op, ast.USub) else 1.0
            exponent = exponent.operand
        if isinstance(exponent, ast.Name) and exponent.id == "s" and sign > 0 and \
                isinstance(node.left, ast.Name) and node.left.id == "s":
            # s**s exactly: decreasing on [0, 1/e], increasing beyond, 1 at s = 0 (0**0 = 1)
            v = [self.lo_s**self.lo_s, self.hi_s**self.hi_s]
            inside = (self.lo_s < 1 / math.e) & (self.hi_s > 1 / math.e)
            v.append(np.where(inside, math.exp(-1 / math.e), v[0]))
            v = np.stack(v)
            return _out(v.min(axis=0), v.max(axis=0))
        if isinstance(exponent, ast.Name) and exponent.id == "s":
            # x**s with s >= 0: monotone in x and in s on the box, so the extremes lie at its corners
            # (a negative base gives NaN except at integer s: the piece is then unbounded, not proven)
            neg = a_lo < 0
            self.mark(neg, node.left, "a negative base of a power with a non-integer exponent:")
            a_lo, a_hi = np.maximum(a_lo, 0.0), np.maximum(a_hi, 0.0)
            y_lo, y_hi = sign * self.lo_s, sign * self.hi_s
            y_lo, y_hi = np.minimum(y_lo, y_hi), np.maximum(y_lo, y_hi)
            if sign < 0:
                neg |= a_lo <= 0
                self.mark(a_lo <= 0, node.left, "a base that may vanish under a negative power:")
            corners = np.stack([a_lo**y_lo, a_lo**y_hi, a_hi**y_lo, a_hi**y_hi])
            return _unbounded(neg, *_out(corners.min(axis=0), corners.max(axis=0)))
        p = sign * (float(exponent.value) if isinstance(exponent, ast.Constant)
                    else (math.pi if exponent.id == "pi" else math.e))
        if p == 0:
            one = np.ones(a_lo.shape)
            return one, one.copy()
        integer = p == int(p)
        unbounded = np.zeros(a_lo.shape, dtype=bool)
        if p < 0:
            zero = (a_lo <= 0) & (a_hi >= 0) if integer else a_lo <= 0
            self.mark(zero, node.left, "a base that may vanish under a negative power:")
            unbounded |= zero
        if not integer:
            neg = a_lo < 0
            self.mark(neg, node.left, "a negative base of a power with a non-integer exponent:")
            unbounded |= neg
            a_lo, a_hi = np.maximum(a_lo, 0.0), np.maximum(a_hi, 0.0)
        if integer and int(p) % 2 == 0:
            # even power: a function of |x|, smallest at the point of the interval nearest 0
            m_lo = np.where((a_lo <= 0) & (a_hi >= 0), 0.0, np.minimum(np.abs(a_lo), np.abs(a_hi)))
            m_hi = np.maximum(np.abs(a_lo), np.abs(a_hi))
            v = np.stack([m_lo**p, m_hi**p])
        else:
            v = np.stack([a_lo**p, a_hi**p])  # odd or non-integer (base >= 0): monotone in x
        return _unbounded(unbounded, *_out(v.min(axis=0), v.max(axis=0)))

    def _call(self, node):
        name = node.func.id
        lo, hi = self.eval(node.args[0])
        arg = node.args[0]
        if name in ("exp", "tanh", "sinh", "atan"):
            f = {"exp": np.exp, "tanh": np.tanh, "sinh": np.sinh, "atan": np.arctan}[name]
            return _out(f(lo), f(hi))
        if name in ("log", "sqrt"):
            outside = lo <= 0 if name == "log" else lo < 0
            self.mark(outside, arg, f"a {name} argument that may leave its domain:")
            f = np.log if name == "log" else np.sqrt
            lo, hi = _out(f(np.maximum(lo, 0.0)), f(hi))
            return (np.where(outside & (name == "log"), -np.inf, lo), hi)
        if name in ("abs", "cosh"):
            m_lo = np.where((lo <= 0) & (hi >= 0), 0.0, np.minimum(np.abs(lo), np.abs(hi)))
            m_hi = np.maximum(np.abs(lo), np.abs(hi))
            return (m_lo, m_hi) if name == "abs" else _out(np.cosh(m_lo), np.cosh(m_hi))
        if name in ("asin", "acos"):
            outside = (lo < -1.0) | (hi > 1.0)
            self.mark(outside, arg, f"an {name} argument that may leave [-1, 1]:")
            c_lo, c_hi = np.clip(lo, -1.0, 1.0), np.clip(hi, -1.0, 1.0)
            if name == "asin":
                return _out(np.arcsin(c_lo), np.arcsin(c_hi))
            return _out(np.arccos(c_hi), np.arccos(c_lo))
        if name in ("sin", "cos"):
            shift = 0.0 if name == "sin" else math.pi / 2  # cos x = sin(x + pi/2)
            return self._sine(lo + shift, hi + shift)
        # tan: monotone between poles at pi/2 + k*pi
        k = np.ceil((lo - math.pi / 2) / math.pi)
        pole = (~np.isfinite(lo) | ~np.isfinite(hi) | (hi - lo >= math.pi)
                | (math.pi / 2 + k * math.pi <= hi + _slack(hi)))
        self.mark(pole, arg, "a tan argument whose interval may contain a pole:")
        return _unbounded(pole, *_out(np.tan(lo), np.tan(hi)))

    @staticmethod
    def _sine(lo, hi):
        wide = ~np.isfinite(lo) | ~np.isfinite(hi) | (hi - lo >= _TWO_PI)
        lo_, hi_ = np.where(wide, 0.0, lo), np.where(wide, 0.0, hi)
        v = np.stack([np.sin(lo_), np.sin(hi_)])
        s_lo, s_hi = v.min(axis=0), v.max(axis=0)
        tol = _slack(np.maximum(np.abs(lo_), np.abs(hi_)))
        k_max = np.ceil((lo_ - math.pi / 2) / _TWO_PI)  # a maximum pi/2 + 2k*pi inside?
        k_min = np.ceil((lo_ + math.pi / 2) / _TWO_PI)  # a minimum -pi/2 + 2k*pi inside?
        s_hi = np.where(math.pi / 2 + k_max * _TWO_PI <= hi_ + tol, 1.0, s_hi)
        s_lo = np.where(-math.pi / 2 + k_min * _TWO_PI <= hi_ + tol, -1.0, s_lo)
        # sin of a large argument is computed to about ulp(argument): widen by that much
        s_lo, s_hi = np.clip(s_lo - tol, -1.0, 1.0), np.clip(s_hi + tol, -1.0, 1.0)
        return np.where(wide, -1.0, s_lo), np.where(wide, 1.0, s_hi)


def _unbounded(where, lo, hi):
    """[-inf, inf] where a pole may lie inside the piece (values of any size)."""
    return np.where(where, -np.inf, lo), np.where(where, np.inf, hi)


def _slack(x):
    return 4.0 * np.finfo(float).eps * (np.abs(x) + 1.0)


def prove_bounded(tree, fn, a: float, b: float, low: float | None = None, high: float | None = None) -> None:
    """Prove that expression ``tree`` is finite on [a, b] (and within [low, high] when given).

    Parameters
    ----------
    tree : ast.expr
        A validated expression tree (:class:`~prbcas.core.profiles.expressions.SafeExpression`).
    fn : callable
        Its numerical evaluation on float arrays, used for counterexamples.
    a, b : float
        The interval of s (``a <= b``).
    low, high : float, optional
        Bounds the values must respect (for a stiffness: ``low`` > 0).

    Raises
    ------
    Unproven
        With a counterexample (a point where the value is not finite or out of bounds), or saying
        the expression cannot be bounded near some s and why.
    """
    low = -np.inf if low is None else float(low)
    high = np.inf if high is None else float(high)
    edges = np.linspace(a, b, INITIAL_PIECES + 1) if b > a else np.array([a, a])
    lo_s, hi_s = edges[:-1], edges[1:]
    for _ in range(MAX_LEVELS + 1):
        ev = _Evaluator(lo_s, hi_s)
        lo, hi = ev.eval(tree)
        failed = ev.bad | ~np.isfinite(lo) | ~np.isfinite(hi) | (lo < low) | (hi > high)
        if not failed.any():
            return
        _counterexample(fn, lo_s[failed], hi_s[failed], low, high)
        i = int(np.argmax(failed))
        where = f"near s = {0.5 * (lo_s[i] + hi_s[i]):.6g}"
        why = ev.reason[i] or ("its values may be unbounded" if not (np.isfinite(lo[i]) and np.isfinite(hi[i]))
                               else f"its values may leave [{low:g}, {high:g}]")
        if 2 * failed.sum() > MAX_PIECES:
            raise Unproven(f"cannot be shown finite{' and in range' if low > -np.inf else ''}: "
                           f"{why} {where} (and on {failed.sum()} pieces of s; too many to resolve)")
        l, h = lo_s[failed], hi_s[failed]
        m = 0.5 * (l + h)
        if np.all((m <= l) | (m >= h)):
            break
        lo_s, hi_s = np.concatenate([l, m]), np.concatenate([m, h])
    raise Unproven(f"cannot be shown finite: {why} {where}, even on pieces of s "
                   f"{hi_s[0] - lo_s[0]:.3g} mm wide")


def _counterexample(fn, l, h, low, high) -> None:
    """Raise Unproven if the value at an end or the midpoint of a piece is not finite or out of bounds."""
    s = np.concatenate([l, 0.5 * (l + h), h])
    try:
        with np.errstate(all="ignore"):
            v = np.asarray(fn(s), dtype=float) * np.ones(s.shape)
    except (ZeroDivisionError, ValueError, OverflowError):
        return
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(v) | (v < low) | (v > high)
    if bad.any():
        j = int(np.argmax(bad))
        kind = "not finite" if not np.isfinite(v[j]) else f"outside [{low:g}, {high:g}]"
        raise Unproven(f"is {v[j]:g} at s = {s[j]:.9g} ({kind})")
