"""The safe expression parser under hostile text (issues 8 and 15).

Random text and random token soup either parse or raise ``ExpressionError`` (and random profiles
build a valid Beam or raise ``ValueError``); payloads that would run code do not; the paper's
profiles pass the checks; flat chains count as one level of nesting, real nesting stays bounded.
"""

from __future__ import annotations

import numpy as np
import pytest
from hostile_support import N_EXAMPLES, S5, hsettings
from hypothesis import given
from hypothesis import strategies as st

from prbcas import Beam
from prbcas.core.profiles.expressions import ExpressionError, SafeExpression

# -- the safe parser under random text ------------------------------------------------------------
_FUZZ_ALPHABET = "s pie()+-*/.,_[]{}:;'\"=<>!%^&|~@#$\\0123456789abcdefghijklmnopqrstuvwxyzSOLI\n\t"
_FUZZ_WORDS = ["s", "pi", "e", "sin", "cos", "exp", "log", "sqrt", "tan", "asin", "__import__", "os", "lambda",
               "for", "in", "if", "else", ".", "__class__", "__subclasses__", "(", ")", "[", "]", "**", "*", "/",
               "+", "-", "1", "0", "2.5", "1e308", "9", ",", ":", "=", ":=", "'x'", "open", "eval", "exec", "0x10",
               "1_000", "j", " "]


@hsettings(N_EXAMPLES["fuzz_parser"])
@given(st.one_of(st.text(_FUZZ_ALPHABET, max_size=60),
                 st.lists(st.sampled_from(_FUZZ_WORDS), max_size=25).map("".join)))
def test_fuzzed_expressions_parse_or_raise_expression_error(text):
    """Random text: parsed, or ExpressionError; evaluation gives floats (inf/NaN allowed), never code."""
    try:
        expr = SafeExpression(text)
    except ExpressionError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    for s in (0.0, 0.5, 3.0):
        try:
            v = expr(s)
        except ZeroDivisionError:
            continue
        assert isinstance(float(v), float)
    try:
        v = expr(np.linspace(0.0, 3.0, 5))
    except ZeroDivisionError:  # documented: a constant sub-expression divided by an exact 0
        return
    assert np.shape(v) in ((), (5,))


@hsettings(N_EXAMPLES["fuzz_beam"])
@given(st.lists(st.sampled_from(_FUZZ_WORDS[:11] + ["(", ")", "**", "*", "/", "+", "-", "1", "0", "2.5", "9"]),
                min_size=1, max_size=15).map("".join),
       st.floats(0.5, 50.0))
def test_fuzzed_profiles_build_a_valid_beam_or_raise_value_error(text, length):
    """A Beam from a random expression is valid on [0, S] (finite, EI > 0 there) or a ValueError."""
    try:
        beam = Beam(length, text, text)
    except ValueError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    s = np.linspace(0.0, length, 3001)
    EI, k = beam.EI(s), beam.curvature(s)
    assert np.all(np.isfinite(EI)) and np.all(EI > 0) and np.all(np.isfinite(k))


def test_no_code_runs_from_an_expression(tmp_path):
    """Payloads that would write a file if evaluated by Python do not."""
    marker = tmp_path / "owned"
    payloads = [f"__import__('pathlib').Path({str(marker)!r}).touch()",
                f"open({str(marker)!r}, 'w')",
                "[c for c in ().__class__.__base__.__subclasses__()]"]
    for text in payloads:
        with pytest.raises(ValueError):
            Beam(S5, text)
        with pytest.raises(ExpressionError):
            SafeExpression(text)
    assert not marker.exists()


def test_valid_expressions_of_the_paper_pass_the_domain_checks():
    """The checks do not reject sensible profiles (Sections V-C and V-D) or sharp but finite peaks."""
    for length, EI, curvature in [(27.0, 88.78, "1/(27 - 18*s/27)"), (50.0, "17.185*(1 - s/(2*50))", 0.0),
                                  (40.0, "50*(1 - 0.6*s/40)", "0.06*sin(2*pi*s/30)"),
                                  (5.0, "1/(1e-6 + (s - 2.0013)**2)", "sqrt(s)"), (5.0, "s**s", "log(1 + s)")]:
        beam = Beam(length, EI, curvature)
        assert np.all(np.isfinite(beam.EI(np.linspace(0, length, 11))))


@pytest.mark.parametrize("text", ["+".join(["s"] * 42), "*".join(["s"] * 42), "-".join(["s"] * 120),
                                  "/".join(["(s+1)"] * 60), "(" * 45 + "s" + ")" * 45])
def test_flat_chains_are_one_level_deep(text):
    """Issue: an 83-character flat sum was refused as 'nests deeper than 40 levels'."""
    assert np.isfinite(SafeExpression(text)(1.5))


@pytest.mark.parametrize("text", ["-" * 41 + "s", "sin(" * 41 + "s" + ")" * 41, "s*(" * 41 + "s" + ")" * 41])
def test_real_nesting_is_still_bounded(text):
    with pytest.raises(ExpressionError, match="nests deeper than 40 levels"):
        SafeExpression(text)
