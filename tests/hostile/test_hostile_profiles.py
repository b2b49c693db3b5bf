"""Profiles bad between the check points (issue 15, cause 6): refused as expressions (interval
arithmetic) and, for callables, at the mesh's quadrature points; the interval bounds are checked
against plain evaluation.
"""

from __future__ import annotations

import numpy as np
import pytest
from hostile_support import hsettings
from hypothesis import given
from hypothesis import strategies as st

import prbcas
from prbcas import Beam, solve_beam
from prbcas.core.profiles.expressions import ExpressionError, SafeExpression

# -- cause 6: profiles bad between check points: validated as expressions, and at the quadrature points --
Q = 2.34375  # a Gauss point of the default mesh on a 5 mm member
BUMP = "exp(-((s-{c})/1e-4)**2)"
PROFILE_CASES = [
    # (label, EI, curvature, fragment): the examples, at s = 2.0013 and on a quadrature point
    ("1/sin(1e10 s)", 1.0, "1/sin(1e10*s + 0.5)", "cannot be shown finite"),
    ("tan(1e10 s)", 1.0, "tan(1e10*s)", "tan argument whose interval may contain a pole"),
    ("EI 0*exp(huge) NaN", "1 + 0*exp(1e5*" + BUMP.format(c=2.0013) + ")", 0.0, "is nan at s = 2.0013"),
    ("EI 0*exp(huge) NaN on Q", "1 + 0*exp(1e5*" + BUMP.format(c=Q) + ")", 0.0, f"is nan at s = {Q}"),
    ("EI exp(huge) inf", "1 + exp(1e5*" + BUMP.format(c=2.0013) + ")", 0.0, "is inf at s = 2.0013"),
    ("curvature inf - inf", 1.0, "exp(1e5*{b}) - exp(1e5*{b})".format(b=BUMP.format(c=Q)), f"is nan at s = {Q}"),
    ("acos out of range", 1.0, "acos(1 - 2*" + BUMP.format(c=2.0013) + "*1.5)", "is nan at s = 2.0013"),
    ("acos out of range on Q", 1.0, "acos(1 - 2*" + BUMP.format(c=Q) + "*1.5)", f"is nan at s = {Q}"),
    ("EI negative on a narrow interval", "1 - 2*" + BUMP.format(c=2.0013), 0.0, "is -0.6"),
    ("EI negative on Q", "1 - 2*" + BUMP.format(c=Q), 0.0, f"is -1 at s = {Q}"),
    # variants not in the issue
    ("1/cos(1e8 s)", 1.0, "1/cos(1e8*s)", "denominator that may vanish"),
    ("sqrt of a fast sine", 1.0, "sqrt(sin(1e9*s) + 1)", "cannot be shown finite"),
    ("log of a narrow zero", 1.0, "log(1 - " + BUMP.format(c=Q) + ")", f"at s = {Q}"),
    ("EI tiny on a narrow interval", "1 - (1 - 1e-250)*" + BUMP.format(c=3.10013), 0.0, "is 0 at s = 3.10013"),
    ("EI huge on a narrow interval", "1 + 1e250*" + BUMP.format(c=1.70125), 0.0, "outside [1e-200, 1e+200]"),
    ("narrow pole of a power", 1.0, "(" + BUMP.format(c=Q) + " - 1)**-2", "at s = 2.34375"),
]


@pytest.mark.parametrize("EI, curvature, fragment", [c[1:] for c in PROFILE_CASES], ids=[c[0] for c in PROFILE_CASES])
def test_profiles_bad_between_check_points_are_refused(EI, curvature, fragment):
    """Issue: these passed the sampled validation and solved with success=True or gave RuntimeError."""
    with pytest.raises(ValueError) as info:
        Beam(5.0, EI, curvature)
    assert fragment in str(info.value) and "\n" not in str(info.value), str(info.value)


@pytest.mark.parametrize("label, EI", [
    ("NaN at a quadrature point", lambda s: np.where(np.isclose(s, Q, rtol=0, atol=1e-12), np.nan, 1.0)),
    ("negative at a quadrature point", lambda s: np.where(np.isclose(s, Q, rtol=0, atol=1e-12), -1.0, 1.0)),
])
def test_a_callable_profile_is_checked_at_the_meshs_quadrature_points(label, EI):
    """A callable can only be sampled: its values where the solve uses them are checked before solving."""
    from prbcas.planar.collocation import discretise

    assert np.isclose(discretise(Beam(5.0, 1.0)).quad_s, Q, rtol=0, atol=1e-12).any()  # Q is a Gauss point
    assert not np.isclose(np.linspace(0.0, 5.0, 2001), Q, rtol=0, atol=1e-12).any()  # the samples miss it
    beam = Beam(5.0, EI)
    with pytest.raises(ValueError, match=r"EI is (nan|-1) at s = 2\.34375 mm, a quadrature point of the mesh"):
        solve_beam(beam, [0.0, 0.001, 0.0])


_TERMINALS = st.sampled_from(["s", "0.5", "2", "pi", "(s - 1.3)", "1e-3"])


@st.composite
def _expressions(draw, depth=3):
    if depth == 0 or draw(st.integers(0, 3)) == 0:
        return draw(_TERMINALS)
    kind = draw(st.sampled_from(["bin", "call", "pow"]))
    if kind == "bin":
        op = draw(st.sampled_from(["+", "-", "*", "/"]))
        return f"({draw(_expressions(depth - 1))} {op} {draw(_expressions(depth - 1))})"
    if kind == "pow":
        return f"({draw(_expressions(depth - 1))})**{draw(st.sampled_from(['2', '3', '-1', '0.5', '-2', 's']))}"
    fn = draw(st.sampled_from(sorted(prbcas.core.profiles.expressions.FUNCTIONS)))
    return f"{fn}({draw(_expressions(depth - 1))})"


@hsettings(150)
@given(text=_expressions(), a=st.floats(0.0, 4.0), width=st.floats(1e-6, 3.0))
def test_interval_bounds_contain_every_value(text, a, width):
    """Soundness of the interval arithmetic against the plain evaluation at 257 points of [a, b]:
    every finite value lies inside the computed interval of its piece, and a piece whose interval
    is marked as proven has no NaN or infinity."""
    from prbcas.core.profiles.intervals import _Evaluator

    expr = SafeExpression(text)
    b = a + width
    ev = _Evaluator(np.array([a]), np.array([b]))
    lo, hi = ev.eval(expr._tree)
    s = np.linspace(a, b, 257)
    try:
        with np.errstate(all="ignore"):
            values = np.asarray(expr(s), dtype=float) * np.ones(s.shape)
    except ZeroDivisionError:  # a division by an exact constant 0: refused by the domain checks instead
        return
    finite = np.isfinite(values)
    assert np.all((values[finite] >= lo[0]) & (values[finite] <= hi[0])), (text, lo, hi, values[finite].min(),
                                                                            values[finite].max())
    if not ev.bad[0] and np.isfinite(lo[0]) and np.isfinite(hi[0]):
        assert finite.all(), text


@hsettings(60)
@given(text=_expressions())
def test_a_proven_profile_is_finite_at_points_the_proof_never_looked_at(text):
    expr = SafeExpression(text)
    try:
        expr.check_bounded(0.0, 5.0)
    except ExpressionError:
        return
    s = np.random.default_rng(len(text)).uniform(0.0, 5.0, 4000)
    with np.errstate(all="ignore"):
        assert np.isfinite(np.asarray(expr(s), float) * np.ones(s.shape)).all(), text
