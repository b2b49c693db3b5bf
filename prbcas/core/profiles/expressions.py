"""Safe arithmetic expressions in arc length ``s`` for config files and beam profiles.

An expression such as ``"50*(1 - 0.6*s/40)"`` or ``"1/(27 - 18*s/27)"`` is parsed with Python's
``ast`` module and accepted only if every node is on a whitelist: numbers, the names ``s``, ``pi``
and ``e``, the operators ``+ - * / **``, parentheses and calls of the math functions in
:data:`FUNCTIONS`. Nothing is ever passed to ``eval``: attribute access, subscripts, lambdas,
comprehensions, keyword arguments and any other name are rejected with a message that says what is
allowed. The parsed tree evaluates on floats, NumPy arrays and CasADi symbols alike; on numbers it
follows IEEE arithmetic (overflow gives inf, a negative base to a non-integer power NaN), except that
a division by an exact scalar zero raises ``ZeroDivisionError``.

:meth:`SafeExpression.check_domain` proves more than sampling can: it checks every denominator,
every ``log``/``sqrt``/``tan``/``asin``/``acos`` argument and every power's base over a whole interval
[a, b] (dense samples, then golden-section refinement of each local minimum,
:func:`prbcas.validation.refined_minimum`), so that a pole such as ``1/(s - 2.0013)`` between two
sample points is reported instead of giving large but finite values that look like data.
"""

from __future__ import annotations

import ast
import math
import warnings

import numpy as np

from .intervals import Unproven, prove_bounded
from .validation import SAMPLES, finite_scale, refined_minimum

#: Longest accepted expression (characters).
MAX_LENGTH = 500
#: Deepest accepted nesting of operations: parentheses, calls, unary signs and operators of different
#: precedence each add a level; a flat chain such as ``s + s + ... + s`` or ``a*b/c*d`` is one level.
MAX_DEPTH = 40
#: Largest accepted constant exponent magnitude in ``a ** b``.
MAX_EXPONENT = 64.0

CONSTANTS = {"pi": math.pi, "e": math.e}
#: Whitelisted functions: name -> (numpy implementation, CasADi method name).
FUNCTIONS = {
    "sin": np.sin, "cos": np.cos, "tan": np.tan, "exp": np.exp, "log": np.log, "sqrt": np.sqrt,
    "abs": np.abs, "tanh": np.tanh, "sinh": np.sinh, "cosh": np.cosh, "atan": np.arctan,
    "asin": np.arcsin, "acos": np.arccos,
}
_CASADI_NAMES = {"abs": "fabs", "atan": "atan", "asin": "asin", "acos": "acos"}
_BINARY = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
_PRECEDENCE = {ast.Add: 1, ast.Sub: 1, ast.Mult: 2, ast.Div: 2}
#: Operators Python parses but expressions do not allow, for the error message.
_REJECTED_OPERATORS = {
    ast.Mod: "%", ast.FloorDiv: "//", ast.MatMult: "@", ast.BitXor: "^", ast.BitAnd: "&", ast.BitOr: "|",
    ast.LShift: "<<", ast.RShift: ">>", ast.Not: "not", ast.Invert: "~",
}
#: A denominator (or a log argument, or cos of a tan argument) smaller than this fraction of its
#: largest value on the interval counts as vanishing: a pole, not data.
POLE_TOLERANCE = 1e-10


class ExpressionError(ValueError):
    """An expression string that is malformed or uses something outside the whitelist."""


def _allowed() -> str:
    return (
        "allowed are numbers, s, pi, e, + - * / **, parentheses and the functions "
        + ", ".join(sorted(FUNCTIONS))
    )


class SafeExpression:
    """A whitelisted arithmetic expression in the arc length ``s``.

    Parameters
    ----------
    text : str
        The expression, for example ``"0.06*sin(2*pi*s/30)"``.

    Raises
    ------
    ExpressionError
        If the text is empty, too long, not valid syntax, or uses anything outside the whitelist.
    """

    def __init__(self, text: str):
        if not isinstance(text, str):
            raise ExpressionError(f"an expression must be a string, got {type(text).__name__}")
        self.text = text
        stripped = text.strip()
        if not stripped:
            raise ExpressionError("empty expression; " + _allowed())
        if len(stripped) > MAX_LENGTH:
            raise ExpressionError(f"expression is {len(stripped)} characters long; at most {MAX_LENGTH} allowed")
        try:
            with warnings.catch_warnings():  # e.g. "invalid decimal literal": the error below says enough
                warnings.simplefilter("ignore", SyntaxWarning)
                tree = ast.parse(stripped, mode="eval")
        except SyntaxError as exc:
            raise ExpressionError(f"invalid syntax in {stripped!r}: {exc.msg}") from None
        except (ValueError, RecursionError, MemoryError):
            raise ExpressionError(f"cannot parse {stripped!r}") from None
        self._tree = self._check(tree.body, 0)

    # The tree is validated once and then evaluated by _eval; both walk the same node kinds.
    def _check(self, node, depth):
        # A left-associative chain of one precedence (a + b - c + ...) is parsed as a deep left spine:
        # its left operand stays at the same nesting level, as a reader counts it.
        if depth > MAX_DEPTH:
            raise ExpressionError(f"expression nests deeper than {MAX_DEPTH} levels")
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise ExpressionError(f"only numbers are allowed as constants, got {node.value!r}; " + _allowed())
            try:
                value = float(node.value)
            except OverflowError:
                raise ExpressionError(
                    f"constant {str(node.value)[:20]}... ({len(str(node.value))} digits) is too large for a float"
                ) from None
            if not math.isfinite(value):
                raise ExpressionError(f"constant {node.value!r} is not finite")
            return node
        if isinstance(node, ast.Name):
            if node.id != "s" and node.id not in CONSTANTS:
                raise ExpressionError(f"unknown name {node.id!r}; " + _allowed())
            return node
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            self._check(node.operand, depth + 1)
            return node
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            chained = (isinstance(node.left, ast.BinOp) and not isinstance(node.op, ast.Pow)
                       and _PRECEDENCE.get(type(node.left.op)) == _PRECEDENCE.get(type(node.op)))
            self._check(node.left, depth if chained else depth + 1)
            self._check(node.right, depth + 1)
            if isinstance(node.op, ast.Pow):
                exponent = node.right
                if isinstance(exponent, ast.UnaryOp) and isinstance(exponent.operand, ast.Constant):
                    exponent = exponent.operand
                if isinstance(exponent, ast.Constant) and abs(float(exponent.value)) > MAX_EXPONENT:
                    raise ExpressionError(f"exponent {exponent.value!r} too large; |exponent| <= {MAX_EXPONENT:g}")
                if not isinstance(exponent, (ast.Constant, ast.Name)):
                    raise ExpressionError("an exponent must be a number or a constant name, not an expression")
            return node
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name):
                self._check(node.func, depth + 1)  # reports what the callee is made of first
                raise ExpressionError("only the whitelisted functions can be called, by name; " + _allowed())
            if node.func.id not in FUNCTIONS:
                raise ExpressionError(f"call of {node.func.id!r} not allowed; " + _allowed())
            if node.keywords or len(node.args) != 1:
                raise ExpressionError(f"{node.func.id}() takes exactly one positional argument")
            self._check(node.args[0], depth + 1)
            return node
        if isinstance(node, (ast.BinOp, ast.UnaryOp)):
            symbol = _REJECTED_OPERATORS.get(type(node.op), type(node.op).__name__)
            raise ExpressionError(f"operator {symbol!r} is not allowed in an expression; " + _allowed())
        if isinstance(node, (ast.Attribute, ast.Subscript)):
            self._check(node.value, depth + 1)  # "__import__('os').system": report the import first
        kind = type(node).__name__
        hint = {
            "Attribute": "attribute access",
            "Lambda": "a lambda",
            "Subscript": "subscripts",
            "ListComp": "a comprehension",
            "GeneratorExp": "a comprehension",
            "SetComp": "a comprehension",
            "DictComp": "a comprehension",
            "Compare": "comparisons",
            "BoolOp": "boolean operators",
            "IfExp": "conditional expressions",
            "NamedExpr": "assignment",
        }.get(kind, kind)
        raise ExpressionError(f"{hint} is not allowed in an expression; " + _allowed())

    def __call__(self, s):
        """Evaluate at ``s``: a float, a NumPy array or a CasADi SX/MX/DM.

        On numbers the result follows IEEE arithmetic (inf on overflow, NaN outside a function's
        domain), without warnings; a division by an exact scalar zero raises ``ZeroDivisionError``.
        """
        symbolic = type(s).__module__.startswith("casadi")
        if symbolic:
            return self._eval(self._tree, s, True)
        if np.ndim(s) == 0:
            s = np.float64(s)
        with np.errstate(all="ignore"):
            return self._eval(self._tree, s, False)

    def _eval(self, node, s, symbolic):
        if isinstance(node, ast.Constant):
            # NumPy scalars on the numeric path: overflow gives inf, not OverflowError or a complex
            return float(node.value) if symbolic else np.float64(node.value)
        if isinstance(node, ast.Name):
            if node.id == "s":
                return s
            return CONSTANTS[node.id] if symbolic else np.float64(CONSTANTS[node.id])
        if isinstance(node, ast.UnaryOp):
            v = self._eval(node.operand, s, symbolic)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp):
            a = self._eval(node.left, s, symbolic)
            b = self._eval(node.right, s, symbolic)
            op = type(node.op)
            if op is ast.Add:
                return a + b
            if op is ast.Sub:
                return a - b
            if op is ast.Mult:
                return a * b
            if op is ast.Div:
                if not symbolic and np.ndim(b) == 0 and not np.ndim(a) and float(b) == 0.0:
                    raise ZeroDivisionError("division by zero")
                return a / b
            return a**b
        # ast.Call
        name = node.func.id
        arg = self._eval(node.args[0], s, symbolic)
        if symbolic:
            import casadi

            return getattr(casadi, _CASADI_NAMES.get(name, name))(arg)
        return FUNCTIONS[name](arg)

    # -- the whole interval ------------------------------------------------------------------------
    def check_domain(self, lo: float, hi: float, samples: int = SAMPLES) -> None:
        """Check that the expression is defined everywhere on [lo, hi], not only at samples.

        Every sub-expression that can leave the real numbers is checked over the interval, inner
        ones first: denominators of ``/`` and bases of negative powers must not vanish, ``log``
        arguments must stay positive, ``sqrt`` arguments and bases of non-integer powers
        non-negative, ``asin``/``acos`` arguments within [-1, 1], and ``tan`` must not meet a pole.
        "Vanish" means smaller than :data:`POLE_TOLERANCE` times the largest value on the interval
        (found by :func:`prbcas.validation.refined_minimum`, which refines every local minimum of
        ``samples`` points by golden-section search).

        Parameters
        ----------
        lo, hi : float
            The interval of s, for a member [0, S] (mm).
        samples : int
            Grid points before refinement.

        Raises
        ------
        ExpressionError
            Naming the offending sub-expression and where on [lo, hi] it fails.
        """
        self._domain(self._tree, float(lo), float(hi), int(samples))

    def _sub(self, node):
        """The sub-expression ``node`` as a vectorised function of s (numeric path)."""

        def fn(x):
            with np.errstate(all="ignore"):
                return self._eval(node, x, False)

        return fn

    def _domain(self, node, lo, hi, n):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.expr):
                self._domain(child, lo, hi, n)
        grid = np.linspace(lo, hi, n) if hi > lo else np.array([lo])

        def vanishes(sub, what):
            f = self._sub(sub)
            scale = finite_scale(f(grid))
            where, value = refined_minimum(lambda x: np.abs(f(x)), lo, hi, n)
            if value <= POLE_TOLERANCE * scale:
                raise ExpressionError(
                    f"{what} at s = {where:.6g}: {ast.unparse(sub)} = {f(np.float64(where)):.3g} there "
                    f"(it must not reach 0 on [{lo:g}, {hi:g}])"
                )

        def below(sub, bound, what, allowed):
            f = self._sub(sub)
            scale = finite_scale(f(grid))
            where, value = refined_minimum(lambda x: f(x) - bound, lo, hi, n)
            if value < -POLE_TOLERANCE * max(scale, abs(bound)) or (allowed == "> 0" and value <= 0):
                raise ExpressionError(
                    f"{what} at s = {where:.6g}: {ast.unparse(sub)} = {value + bound:.3g} there "
                    f"(it must be {allowed} on [{lo:g}, {hi:g}])"
                )

        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div):
            vanishes(node.right, "division by zero")
        elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            exponent = node.right
            sign = 1.0
            if isinstance(exponent, ast.UnaryOp):
                sign = -1.0 if isinstance(exponent.op, ast.USub) else 1.0
                exponent = exponent.operand
            if isinstance(exponent, ast.Constant):
                p = sign * float(exponent.value)
                integer = p == int(p)
            elif exponent.id == "s":  # s >= 0 on a member; may take any non-integer value
                p, integer = (sign * max(abs(lo), abs(hi)) or 0.5), False
                if lo < 0 <= hi or hi < 0:
                    vanishes(node.left, f"{ast.unparse(node)} divides by zero")
            else:  # pi or e
                p, integer = sign * CONSTANTS[exponent.id], False
            if p < 0:
                vanishes(node.left, f"{ast.unparse(node)} divides by zero")
            if not integer:
                below(node.left, 0.0, f"{ast.unparse(node)} raises a negative base to a non-integer power", ">= 0")
        elif isinstance(node, ast.Call):
            name, arg = node.func.id, node.args[0]
            if name == "log":
                f = self._sub(arg)
                scale = finite_scale(f(grid))
                where, value = refined_minimum(f, lo, hi, n)
                if value <= POLE_TOLERANCE * scale:
                    raise ExpressionError(
                        f"log({ast.unparse(arg)}) is undefined at s = {where:.6g}: its argument is {value:.3g} "
                        f"there (it must be > 0 on [{lo:g}, {hi:g}])"
                    )
            elif name == "sqrt":
                below(arg, 0.0, f"sqrt({ast.unparse(arg)}) is undefined", ">= 0")
            elif name in ("asin", "acos"):
                f = self._sub(arg)
                where, value = refined_minimum(lambda x: 1.0 - np.abs(f(x)), lo, hi, n)
                if value < -1e-12:
                    raise ExpressionError(
                        f"{name}({ast.unparse(arg)}) is undefined at s = {where:.6g}: its argument is "
                        f"{f(np.float64(where)):.6g} there (it must lie in [-1, 1] on [{lo:g}, {hi:g}])"
                    )
            elif name == "tan":
                f = self._sub(arg)
                where, value = refined_minimum(lambda x: np.abs(np.cos(f(x))), lo, hi, n)
                if value <= POLE_TOLERANCE:
                    raise ExpressionError(
                        f"tan({ast.unparse(arg)}) has a pole at s = {where:.6g}, where its argument is "
                        f"{f(np.float64(where)):.6g} (an odd multiple of pi/2)"
                    )

    def check_bounded(self, lo: float, hi: float, low: float | None = None, high: float | None = None) -> None:
        """Prove by interval arithmetic that the expression is finite on [lo, hi] (and in [low, high]).

        Sound where sampling is not (:mod:`prbcas.core.profiles.intervals`): every value between any two
        points is covered. Expressions that cannot be bounded (a pole, a domain edge reached, an
        argument oscillating faster than the pieces can resolve) are refused.

        Raises
        ------
        ExpressionError
            With a counterexample (where the value is not finite or out of range) or the reason the
            expression could not be bounded and where.
        """
        try:
            prove_bounded(self._tree, self._sub(self._tree), float(lo), float(hi), low, high)
        except Unproven as exc:
            raise ExpressionError(str(exc)) from None

    def __eq__(self, other):
        return isinstance(other, SafeExpression) and other.text == self.text

    def __hash__(self):
        return hash(self.text)

    def __repr__(self):
        return f"SafeExpression({self.text!r})"
