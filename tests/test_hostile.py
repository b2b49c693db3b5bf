"""Hostile input, solver failure and reproducible output (issue 8).

Four parts:

1. Property-based tests (hypothesis) over random members (numbers, Python callables and expression
   strings: tapered EI, sinusoidal and linear-radius curvature) and loads scaled to each member:
   zero load gives the unloaded shape (checked against an independent ``solve_ivp`` integration of
   θ0′ = κ0), reversing fy and m on a straight member mirrors y and θ, the PRB Jacobian matches
   central finite differences of ``.tip``, Eq. (14) gives positive stiffness on sensible members,
   and every result is finite or explicitly failed. The safe expression parser is fuzzed with
   random text.
2. A table of malformed inputs to the library, each with the message fragment it must produce.
3. The same for config files, through the ``prbcas`` command: exit 2, one line, no traceback, and
   nothing written.
4. Failure semantics and reproducibility: fits on partly failed solves, no half-written output,
   byte-identical JSON on repeated runs.

The hypothesis runs are derandomised (the same cases every run, so CI cannot flake); set
``PRBCAS_HYPOTHESIS=explore`` for fresh random cases and ten times as many.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import prbcas
from prbcas import Beam, LoadSet, Mesh, PRBModel, fit_prb, solve_beam, solve_beams
from prbcas.core.profiles.expressions import ExpressionError, SafeExpression

EXPLORE = os.environ.get("PRBCAS_HYPOTHESIS", "") == "explore"


def hsettings(n: int):
    """Hypothesis settings: ``n`` derandomised examples (10·n random ones when exploring)."""
    return settings(
        max_examples=10 * n if EXPLORE else n,
        deadline=None,
        derandomize=not EXPLORE,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
        database=None,
    )


#: Example counts of the property tests (reported in the issue note).
N_EXAMPLES = {
    "unloaded": 20, "mirror": 25, "jacobian": 60, "stiffness": 15, "finite_continuum": 25,
    "finite_chain": 40, "expression_values": 40, "fuzz_parser": 400, "fuzz_beam": 150,
}


# =================================================================================================
# 1. Random members and loads
# =================================================================================================
@st.composite
def members(draw, straight: bool | None = None):
    """A Beam with its independent description: (beam, EI(s) reference, κ0(s) reference, EI_min).

    EI is a number, a tapered expression string, or a Python callable; the curvature is 0, a
    number, a sinusoidal expression or a linearly varying radius of curvature (as in Section V-C).
    """
    L = draw(st.floats(5.0, 80.0))
    EI0 = draw(st.floats(1.0, 500.0))
    kind = draw(st.sampled_from(["number", "tapered", "callable"]))
    if kind == "number":
        EI, ref_EI, EI_min = EI0, (lambda s: np.full_like(np.asarray(s, float), EI0)), EI0
    elif kind == "tapered":
        a = draw(st.floats(0.0, 0.7))
        EI = f"{EI0!r}*(1 - {a!r}*s/{L!r})"

        def ref_EI(s, EI0=EI0, a=a, L=L):
            return EI0 * (1 - a * np.asarray(s, float) / L)

        EI_min = EI0 * (1 - a)
    else:
        a = draw(st.floats(0.0, 0.5))

        def EI(s, EI0=EI0, a=a, L=L):  # a plain Python callable (vectorised by NumPy)
            return EI0 * (1 + a * np.cos(3 * np.pi * np.asarray(s) / L))

        ref_EI, EI_min = EI, EI0 * (1 - a)
    if straight is None:
        straight = draw(st.booleans())
    if straight:
        curvature, ref_k = 0.0, (lambda s: np.zeros_like(np.asarray(s, float)))
    else:
        ckind = draw(st.sampled_from(["number", "sine", "radius"]))
        if ckind == "number":
            c = draw(st.floats(-1.5, 1.5).filter(lambda v: abs(v) > 1e-3)) / L
            curvature, ref_k = c, (lambda s, c=c: np.full_like(np.asarray(s, float), c))
        elif ckind == "sine":
            amp = draw(st.floats(-1.5, 1.5)) / L
            period = draw(st.floats(0.5, 4.0)) * L
            curvature = f"{amp!r}*sin(2*pi*s/{period!r})"

            def ref_k(s, amp=amp, period=period):
                return amp * np.sin(2 * np.pi * np.asarray(s, float) / period)
        else:
            r0 = draw(st.floats(1.0, 3.0)) * L
            r1 = draw(st.floats(0.33, 3.0)) * L
            curvature = f"1/({r0!r} - ({r0!r} - {r1!r})*s/{L!r})"

            def ref_k(s, r0=r0, r1=r1, L=L):
                return 1.0 / (r0 - (r0 - r1) * np.asarray(s, float) / L)
    beam = Beam(L, EI, curvature, name=f"random {kind}")
    return beam, ref_EI, ref_k, EI_min


def scaled_wrench(draw, beam, EI_min, force=1.5, moment=1.5):
    """[fx, fy, m] with |f|·L²/EI_min <= force and |m|·L/EI_min <= moment (moderate bending)."""
    L = beam.length
    fx, fy = (draw(st.floats(-force, force)) * EI_min / L**2 for _ in range(2))
    m = draw(st.floats(-moment, moment)) * EI_min / L
    return np.array([fx, fy, m])


def unloaded_reference(ref_k, L, s_out):
    """[x, y, θ] of the unloaded centreline by solve_ivp of θ′ = κ0, x′ = cos θ, y′ = sin θ."""
    sol = solve_ivp(lambda s, u: [float(ref_k(s)), math.cos(u[0]), math.sin(u[0])], (0.0, L), [0.0, 0.0, 0.0],
                    t_eval=s_out, rtol=1e-12, atol=1e-13 * L, method="DOP853")
    return np.column_stack([sol.y[1], sol.y[2], sol.y[0]])


@hsettings(N_EXAMPLES["expression_values"])
@given(members())
def test_profiles_evaluate_like_their_independent_formula(member):
    """Expression strings (safe parser) and callables give the values of the same formula in NumPy."""
    beam, ref_EI, ref_k, _ = member
    s = np.linspace(0.0, beam.length, 37)
    np.testing.assert_allclose(beam.EI(s), ref_EI(s), rtol=1e-13)
    np.testing.assert_allclose(beam.curvature(s), ref_k(s), rtol=1e-13, atol=1e-15)
    # the plain-data round trip keeps numbers and expressions exactly
    try:
        data = beam.to_dict()
    except ValueError as exc:
        assert "callable" in str(exc)
    else:
        again = Beam.from_dict(json.loads(json.dumps(data)))
        np.testing.assert_array_equal(again.EI(s), beam.EI(s))
        np.testing.assert_array_equal(again.curvature(s), beam.curvature(s))


@hsettings(N_EXAMPLES["unloaded"])
@given(members(), st.sampled_from(["newton", "ipopt"]))
def test_zero_load_gives_the_unloaded_shape(member, solver):
    """w = 0: the no-load shape, θ′ = κ0; zero deflection for a straight member."""
    beam, _, ref_k, _ = member
    L = beam.length
    sol = solve_beam(beam, [0.0, 0.0, 0.0], solver=solver)
    assert sol.success, sol.status
    s = np.linspace(0.0, L, 9)
    ref = unloaded_reference(ref_k, L, s)
    np.testing.assert_allclose(sol.shape(s)[:, :2], ref[:, :2], atol=1e-8 * L, rtol=0)
    np.testing.assert_allclose(sol.shape(s)[:, 2], ref[:, 2], atol=1e-8, rtol=0)
    np.testing.assert_allclose(sol.moment(s), 0.0, atol=1e-12)
    if beam.is_straight:
        np.testing.assert_allclose(sol.tip, [L, 0.0, 0.0], atol=1e-12 * L)
        np.testing.assert_allclose(sol.shape(s)[:, 1:], 0.0, atol=1e-12 * L)


@hsettings(N_EXAMPLES["mirror"])
@given(st.data(), members(straight=True), st.sampled_from(["newton", "ipopt"]))
def test_reversing_fy_and_m_mirrors_a_straight_member(data, member, solver):
    """(fx, fy, m) → (fx, −fy, −m) on a straight member gives y → −y and θ → −θ along the member."""
    beam, _, _, EI_min = member
    w = scaled_wrench(data.draw, beam, EI_min)
    mirrored = w * np.array([1.0, -1.0, -1.0])
    a = solve_beam(beam, w, solver=solver)
    b = solve_beam(beam, mirrored, solver=solver)
    assert a.success and b.success, (a.status, b.status)
    s = np.linspace(0.0, beam.length, 7)
    sa, sb = a.shape(s), b.shape(s)
    L = beam.length
    np.testing.assert_allclose(sb[:, 0], sa[:, 0], atol=1e-9 * L, rtol=0)
    np.testing.assert_allclose(sb[:, 1], -sa[:, 1], atol=1e-9 * L, rtol=0)
    np.testing.assert_allclose(sb[:, 2], -sa[:, 2], atol=1e-9, rtol=0)
    # the batch path (continuation order, warm starts) mirrors too
    batch = solve_beams(beam, LoadSet(np.vstack([w, mirrored])), solver=solver)
    assert batch.n_failed == 0
    np.testing.assert_allclose(batch.tips[1] * [1, -1, -1], batch.tips[0], atol=1e-9 * L)


@st.composite
def prb_models(draw):
    n = draw(st.integers(1, 8))
    lengths = draw(st.lists(st.floats(0.1, 20.0), min_size=n, max_size=n))
    k = draw(st.lists(st.floats(0.01, 1000.0), min_size=n, max_size=n))
    phi0 = draw(st.lists(st.floats(-1.0, 1.0), min_size=n, max_size=n))
    offset = draw(st.floats(-1.0, 1.0))
    base = draw(st.sampled_from([0.0, draw(st.floats(0.0, 10.0))]))
    return PRBModel(lengths, k, phi0, offset, base)


@hsettings(N_EXAMPLES["jacobian"])
@given(st.data(), prb_models())
def test_prb_jacobian_matches_central_differences(data, model):
    """J = ∂p̂/∂φ (CasADi AD) against central differences of PRBModel.tip, single and batched."""
    n = model.dof
    phi = np.array(data.draw(st.lists(st.floats(-np.pi, np.pi), min_size=n, max_size=n)))
    h = 1e-6
    fd = np.empty((3, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        fd[:, j] = (model.tip(phi + e) - model.tip(phi - e)) / (2 * h)
    J = model.jacobian(phi)
    scale = model.total_length + 1.0
    # central-difference error ~ h²·|p'''| + eps·|p|/h, both below 1e-8·scale here
    np.testing.assert_allclose(J, fd, atol=1e-7 * scale, rtol=0)
    batch = model.jacobian(np.vstack([phi, phi[::-1]]))
    np.testing.assert_allclose(batch[0], J, rtol=0, atol=1e-14 * scale)
    np.testing.assert_allclose(batch[1], model.jacobian(phi[::-1]), rtol=0, atol=1e-14 * scale)
    # τ = Jᵀw (Eq. 7)
    w = np.array([0.3, -0.2, 0.1])
    np.testing.assert_allclose(model.torques(phi, w), J.T @ w, rtol=1e-12, atol=1e-14 * scale)


@hsettings(N_EXAMPLES["stiffness"])
@given(st.data(), members(), st.integers(1, 6))
def test_fitted_stiffness_is_positive_on_sensible_members(data, member, dof):
    """EI > 0 and loads that bend every joint: Eq. (14) gives finite k_i > 0, all loads used."""
    beam, _, _, EI_min = member
    L = beam.length
    f = data.draw(st.floats(0.2, 1.5)) * EI_min / L**2
    m = data.draw(st.floats(0.2, 1.5)) * EI_min / L
    loads = LoadSet.polar(f=(0.0, f, 3), psi=(0.0, 2 * np.pi, 7), m=(-m, m, 3))
    model = fit_prb(beam, loads, dof=dof)
    assert model.dof == dof
    assert np.all(np.isfinite(model.stiffness)) and np.all(model.stiffness > 0), model.stiffness
    assert model.info["n_failed"] == 0 and model.info["n_loads"] == len(loads)
    # each k_i is of the order of the member's bending stiffness over a segment (EI/l .. 2EI/l range)
    l = L / dof
    EI_max = float(beam.EI(np.linspace(0, L, 201)).max())
    assert np.all(model.stiffness > 0.2 * EI_min / l) and np.all(model.stiffness < 5 * EI_max / l)


@hsettings(N_EXAMPLES["finite_continuum"])
@given(st.data(), members(), st.sampled_from(["newton", "ipopt"]))
def test_continuum_results_are_finite_or_explicitly_failed(data, member, solver):
    """Large loads too: success means finite values; failure means success False with a status."""
    beam, _, _, EI_min = member
    loads = np.array([scaled_wrench(data.draw, beam, EI_min, force=40.0, moment=6.0) for _ in range(3)])
    for w in loads:
        sol = solve_beam(beam, w, solver=solver)
        assert isinstance(sol.success, bool) and isinstance(sol.status, str) and sol.status
        values = np.concatenate([sol.tip, sol.shape([0.0, beam.length / 2]).ravel(), sol.moment([0.0])])
        if sol.success:
            assert np.all(np.isfinite(values)), (w, sol.status, values)
        else:
            assert np.all(np.isnan(sol.tip)), "a failed load must not carry numbers that look like a result"
    batch = solve_beams(beam, loads, solver=solver)
    ok = batch.success
    assert np.all(np.isfinite(batch.tips[ok])) and np.all(np.isnan(batch.tips[~ok]))
    assert batch.n_failed == int((~ok).sum()) and all(isinstance(t, str) and t for t in batch.status)


@hsettings(N_EXAMPLES["finite_chain"])
@given(st.data(), prb_models())
def test_chain_equilibrium_is_finite_or_explicitly_failed(data, model):
    """K(φ−φ0) = J(φ)ᵀw: success means a finite φ with a small residual, else success False."""
    scale = float(model.stiffness.min()) / max(model.total_length, 1e-3)
    W = np.array([[data.draw(st.floats(-50, 50)) * scale, data.draw(st.floats(-50, 50)) * scale,
                   data.draw(st.floats(-20, 20)) * float(model.stiffness.min())] for _ in range(3)])
    eq = model.equilibrium(W)
    for q in range(len(W)):
        if eq.success[q]:
            assert np.all(np.isfinite(eq.phi[q])) and np.all(np.isfinite(eq.tip[q]))
            assert eq.residual[q] <= prbcas.ChainOptions().residual_tol
            np.testing.assert_allclose(model.stiffness * (eq.phi[q] - model.phi0), model.torques(eq.phi[q], W[q]),
                                       atol=1e-8 * (model.stiffness.max() * (1 + np.abs(eq.phi[q]).max())))
        else:  # failed: no converged equilibrium, or only unstable ones (issue 14: success means stable)
            assert (not np.isfinite(eq.residual[q]) or eq.residual[q] > prbcas.ChainOptions().residual_tol
                    or (eq.status[q] is prbcas.Status.UNSTABLE and not eq.stable[q]))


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


# =================================================================================================
# 2. Malformed input to the library: input → the message it must give
# =================================================================================================
S5 = 5.0  # a 5 mm member for the range checks
LIBRARY_CASES = [
    # -- expressions: attempts to run code
    ("import", lambda: SafeExpression("__import__('os').system('echo owned')"), "call of '__import__' not allowed"),
    ("attribute", lambda: SafeExpression("s.__class__"), "attribute access is not allowed"),
    ("dunder chain", lambda: SafeExpression("().__class__.__bases__[0].__subclasses__()"),
     "Tuple is not allowed"),
    ("lambda", lambda: SafeExpression("(lambda: 1)()"), "a lambda is not allowed"),
    ("call of a constant", lambda: SafeExpression("(2)(s)"), "only the whitelisted functions can be called"),
    ("bare lambda", lambda: SafeExpression("lambda s: s"), "a lambda is not allowed"),
    ("list comprehension", lambda: SafeExpression("[s for s in range(9)]"), "a comprehension is not allowed"),
    ("generator", lambda: SafeExpression("sum(s for s in (1, 2))"), "call of 'sum' not allowed"),
    ("subscript", lambda: SafeExpression("s[0]"), "subscripts is not allowed"),
    ("eval", lambda: SafeExpression("eval('1')"), "call of 'eval' not allowed"),
    ("open", lambda: SafeExpression("open('/etc/passwd')"), "call of 'open' not allowed"),
    ("walrus", lambda: SafeExpression("(x := 1)"), "assignment is not allowed"),
    ("string constant", lambda: SafeExpression("'abc'"), "only numbers are allowed as constants"),
    ("f-string", lambda: SafeExpression("f'{s}'"), "JoinedStr is not allowed"),
    ("keyword argument", lambda: SafeExpression("sin(x=s)"), "takes exactly one positional argument"),
    ("two arguments", lambda: SafeExpression("sin(s, s)"), "takes exactly one positional argument"),
    ("statement", lambda: SafeExpression("import os"), "invalid syntax"),
    ("two statements", lambda: SafeExpression("s; s"), "invalid syntax"),
    ("null byte", lambda: SafeExpression("s\x00"), "invalid syntax"),
    ("not a string", lambda: SafeExpression(b"s"), "must be a string, got bytes"),
    # -- expressions: resource exhaustion
    ("huge exponent", lambda: SafeExpression("s**1e9"), "too large; |exponent| <= 64"),
    ("tower exponent", lambda: SafeExpression("9**9**9"), "an exponent must be a number or a constant name"),
    ("exponent expression", lambda: SafeExpression("2**(s*1000)"), "an exponent must be a number"),
    ("huge integer", lambda: SafeExpression("1" + "0" * 400), "too large for a float"),
    ("infinite constant", lambda: SafeExpression("1e999"), "is not finite"),
    ("very long", lambda: SafeExpression("s+" * 400 + "s"), "at most 500 allowed"),
    ("deep nesting", lambda: SafeExpression("-" * 60 + "s"), "nests deeper than 40"),
    ("paren bomb", lambda: SafeExpression("(" * 100_000 + "s" + ")" * 100_000), "at most 500 allowed"),
    # -- expressions: names and operators outside the whitelist
    ("unknown name", lambda: SafeExpression("x + 1"), "unknown name 'x'"),
    ("unknown function", lambda: SafeExpression("gamma(s)"), "call of 'gamma' not allowed"),
    ("modulo", lambda: SafeExpression("s % 2"), "operator '%' is not allowed"),
    ("floor division", lambda: SafeExpression("s // 2"), "operator '//' is not allowed"),
    ("xor for power", lambda: SafeExpression("s ^ 2"), "operator '^' is not allowed"),
    ("comparison", lambda: SafeExpression("s > 1"), "comparisons is not allowed"),
    ("conditional", lambda: SafeExpression("1 if s else 2"), "conditional expressions is not allowed"),
    ("boolean", lambda: SafeExpression("True"), "only numbers are allowed as constants"),
    ("complex", lambda: SafeExpression("1j"), "only numbers are allowed as constants"),
    ("empty", lambda: SafeExpression(""), "empty expression"),
    ("blank", lambda: SafeExpression("   "), "empty expression"),
    # -- member profiles over [0, S]
    ("pole on a sample", lambda: Beam(S5, 1.0, "1/(s-2)"), "division by zero at s = 2"),
    ("pole between samples", lambda: Beam(S5, 1.0, "1/(s-2.0013)"), "division by zero at s = 2.0013"),
    ("double pole between samples", lambda: Beam(S5, "1/(s-2.0013)**2"), "division by zero at s = 2.0013"),
    ("pole at the base", lambda: Beam(S5, "1/s"), "division by zero at s = 0"),
    ("negative power pole", lambda: Beam(S5, "(s-1)**-2"), "divides by zero at s = 1"),
    ("tan pole", lambda: Beam(S5, 1.0, "tan(s)"), "tan(s) has a pole at s = 1.5708"),
    ("log of zero", lambda: Beam(S5, "2 + log(s)"), "log(s) is undefined at s = 0"),
    ("sqrt of negative", lambda: Beam(S5, "1 + sqrt(s - 1)"), "sqrt(s - 1) is undefined at s = 0"),
    ("fractional power of negative", lambda: Beam(S5, "2 + (s - 10)**0.5"), "negative base to a non-integer power"),
    ("asin out of range", lambda: Beam(S5, 1.0, "asin(s/4.9)"), "it must lie in [-1, 1]"),
    ("constant division by zero", lambda: Beam(S5, 1.0, "1/(2-2)"), "division by zero"),
    ("EI zero at the tip", lambda: Beam(S5, "1 - s/5"), "EI must be strictly positive on [0, 5] mm, but is 0"),
    ("EI negative inside", lambda: Beam(S5, "(s - 2.5)**2 - 0.01"), "EI must be strictly positive"),
    ("EI dip between samples", lambda: Beam(S5, "1 - 2*exp(-((s - 2.0013)/1e-3)**2)"), "between the sample points"),
    ("EI negative number", lambda: Beam(S5, -3.0), "EI must be strictly positive"),
    ("EI zero", lambda: Beam(S5, 0.0), "EI must be strictly positive"),
    ("EI subnormal", lambda: Beam(S5, 1e-320), "EI must lie in [1e-200, 1e+200]"),
    ("EI huge", lambda: Beam(S5, "1e250*(1 + s)"), "EI must lie in [1e-200, 1e+200]"),
    ("EI NaN", lambda: Beam(S5, float("nan")), "EI must be finite"),
    ("EI inf", lambda: Beam(S5, float("inf")), "EI must be finite"),
    ("EI overflow", lambda: Beam(S5, "exp(exp(exp(s)))"), "EI must be finite on [0, 5] mm, but is inf"),
    ("curvature NaN", lambda: Beam(S5, 1.0, float("nan")), "curvature must be finite"),
    ("EI callable NaN", lambda: Beam(S5, lambda s: np.where(np.asarray(s) > 4, np.nan, 1.0)), "EI must be finite"),
    ("EI callable raises", lambda: Beam(S5, lambda s: 1 / 0), "EI divides by zero somewhere"),
    ("EI a list", lambda: Beam(S5, [1, 2]), "EI must be a number, a function of arc length s"),
    ("EI a bool", lambda: Beam(S5, True), "got a bool"),
    ("EI unknown name", lambda: Beam(S5, "EI0*(1-s)"), "EI: unknown name 'EI0'"),
    ("length zero", lambda: Beam(0.0, 1.0), "length must be a positive finite number"),
    ("length negative", lambda: Beam(-5.0, 1.0), "length must be a positive finite number"),
    ("length NaN", lambda: Beam(float("nan"), 1.0), "length must be a positive finite number"),
    ("length inf", lambda: Beam(float("inf"), 1.0), "length must be a positive finite number"),
    ("length string", lambda: Beam("5", 1.0), "length must be a positive number"),
    ("beam dict missing EI", lambda: Beam.from_dict({"length": 5.0}), "lacks EI"),
    ("beam dict unknown key", lambda: Beam.from_dict({"length": 5.0, "EI": 1.0, "E": 2}), "unknown beam key(s) E"),
    ("beam dict not a dict", lambda: Beam.from_dict([5.0, 1.0]), "must be a mapping"),
    # -- loads
    ("load count zero", lambda: LoadSet.grid(fx=(0, 1, 0)), "fx count must be an integer >= 1, got 0"),
    ("load count float", lambda: LoadSet.polar(f=(0, 1, 2.5)), "f count must be an integer >= 1"),
    ("load count bool", lambda: LoadSet.polar(m=(0, 1, True)), "m count must be an integer >= 1"),
    ("load count 1 with a range", lambda: LoadSet.grid(fy=(0, 1, 1)), "a count of 1 needs start == stop"),
    ("load range pair", lambda: LoadSet.grid(fx=(0, 1)), "must be a number or a (start, stop, count) triple"),
    ("load range NaN", lambda: LoadSet.grid(fx=(0, float("nan"), 3)), "fx stop must be a finite number"),
    ("load value inf", lambda: LoadSet.grid(m=float("inf")), "m must be finite"),
    ("load range overflow", lambda: LoadSet.grid(fx=(-1e308, 1e308, 3)), "stop - start overflows"),
    ("load count huge", lambda: LoadSet.grid(fx=(0, 1, 10**5), fy=(0, 1, 10**5)), "at most 10000000 allowed"),
    ("load range string", lambda: LoadSet.grid(fx=("0", 1, 3)), "fx start must be a finite number"),
    ("wrench NaN", lambda: LoadSet([[0.0, float("nan"), 0.0]]), "row 0 is [0.0, nan, 0.0]"),
    ("wrench shape", lambda: LoadSet([[1.0, 2.0]]), "N×3 array"),
    ("wrench empty", lambda: LoadSet(np.zeros((0, 3))), "with N >= 1"),
    ("wrench strings", lambda: LoadSet([["1", "2", "3"]]), "got an array of strings"),
    ("wrench booleans", lambda: LoadSet([True, False, True]), "got an array of booleans"),
    ("wrench ragged", lambda: LoadSet([[1, 2, 3], [4]]), "N×3 array of numbers"),
    ("solve wrench inf", lambda: solve_beam(Beam(S5, 1.0), [0.0, np.inf, 0.0]), "wrench must be finite"),
    ("solve wrench shape", lambda: solve_beam(Beam(S5, 1.0), [0.0, 1.0]), "wrench must be three numbers"),
    # -- solver options
    ("unknown solver", lambda: solve_beam(Beam(S5, 1.0), [0, 0, 0], solver="fsolve"), "solver must be one of"),
    ("unknown batch solver", lambda: solve_beams(Beam(S5, 1.0), [[0, 0, 0]], solver="IPOPT"), "solver must be one of"),
    ("guess size", lambda: solve_beam(Beam(S5, 1.0), [0, 0, 0], guess=[0.0]), "guess must have 80 entries"),
    # -- mesh
    ("mesh zero intervals", lambda: Mesh(0, 5), "mesh intervals must be an integer in [1, 100000]"),
    ("mesh float degree", lambda: Mesh(16, 2.5), "mesh degree must be an integer in [1, 9]"),
    ("mesh degree too high", lambda: Mesh(16, 13), "mesh degree must be an integer in [1, 9]"),
    ("mesh not a Mesh", lambda: solve_beam(Beam(S5, 1.0), [0, 0, 0], mesh=(16, 5)), "mesh must be a prbcas.Mesh"),
    # -- DoF and segment lengths
    ("dof zero", lambda: fit_prb(Beam(S5, 1.0), LoadSet([0, 0, 0.1]), dof=0),
     "dof must be an integer >= 1 and <= 200, got 0"),
    ("dof negative", lambda: fit_prb(Beam(S5, 1.0), LoadSet([0, 0, 0.1]), dof=-3), "dof must be an integer >= 1"),
    ("dof float", lambda: fit_prb(Beam(S5, 1.0), LoadSet([0, 0, 0.1]), dof=2.5), "dof must be an integer >= 1"),
    ("dof string", lambda: fit_prb(Beam(S5, 1.0), LoadSet([0, 0, 0.1]), dof="3"), "dof must be an integer >= 1"),
    ("dof bool", lambda: fit_prb(Beam(S5, 1.0), LoadSet([0, 0, 0.1]), dof=True), "dof must be an integer >= 1"),
    ("dof empty list", lambda: fit_prb(Beam(S5, 1.0), LoadSet([0, 0, 0.1]), dof=[]), "non-empty sequence"),
    ("dof list with zero", lambda: fit_prb(Beam(S5, 1.0), LoadSet([0, 0, 0.1]), dof=[3, 0]), "dof must be an integer"),
    ("lengths wrong count", lambda: fit_prb(Beam(S5, 1.0), LoadSet([0, 0, 0.1]), dof=3, lengths=[2.5, 2.5]),
     "lengths must have dof = 3 entries, got 2"),
    ("lengths wrong sum", lambda: fit_prb(Beam(S5, 1.0), LoadSet([0, 0, 0.1]), dof=2, lengths=[1.0, 1.0]),
     "lengths must sum to the member length S = 5 mm"),
    ("lengths negative", lambda: fit_prb(Beam(S5, 1.0), LoadSet([0, 0, 0.1]), dof=2, lengths=[6.0, -1.0]),
     "lengths must be positive finite numbers"),
    ("lengths NaN", lambda: fit_prb(Beam(S5, 1.0), LoadSet([0, 0, 0.1]), dof=2, lengths=[np.nan, 5.0]),
     "lengths must be positive finite numbers"),
    ("lengths with several dof", lambda: fit_prb(Beam(S5, 1.0), LoadSet([0, 0, 0.1]), dof=[2, 3], lengths=[2.5, 2.5]),
     "lengths can only be given with a single integer dof"),
    ("no loads", lambda: fit_prb(Beam(S5, 1.0), dof=3), "give loads (a LoadSet) or a precomputed solution"),
    ("zero loads only", lambda: fit_prb(Beam(S5, 1.0), LoadSet([0, 0, 0]), dof=2), "never deflect under these loads"),
    # -- PRB models
    ("PRB no joints", lambda: PRBModel([], [], []), "at least one joint"),
    ("PRB zero length", lambda: PRBModel([1.0, 0.0], [1.0, 1.0], [0.0, 0.0]), "lengths must be positive"),
    ("PRB negative stiffness", lambda: PRBModel([1.0], [-1.0], [0.0]), "stiffness must be positive"),
    ("PRB stiffness count", lambda: PRBModel([1.0, 1.0], [1.0], [0.0, 0.0]), "stiffness must have 2 entries"),
    ("PRB NaN phi0", lambda: PRBModel([1.0], [1.0], [np.nan]), "phi0 must be finite"),
    ("PRB from_dict missing", lambda: PRBModel.from_dict({"lengths": [1.0]}), "lacks stiffness, phi0"),
    ("PRB phi size", lambda: PRBModel([1.0, 1.0], [1.0, 1.0], [0.0, 0.0]).tip([0.0]), "phi must have 2 entries"),
    ("PRB wrench NaN", lambda: PRBModel([1.0], [1.0], [0.0]).equilibrium([np.nan, 0, 0]), "wrench must be finite"),
]


@pytest.mark.parametrize("make, fragment", [c[1:] for c in LIBRARY_CASES], ids=[c[0] for c in LIBRARY_CASES])
def test_malformed_library_input_is_rejected_with_a_clear_message(make, fragment):
    with pytest.raises(ValueError) as info:
        make()
    message = str(info.value)
    assert fragment in message, message
    assert "\n" not in message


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


# =================================================================================================
# 3. Malformed config files through the prbcas command
# =================================================================================================
GOOD_CONFIG = """\
[beam]
length = 27.0
EI = 88.78
curvature = "1/27"
[loads]
kind = "polar"
f = [0.0, 0.0075, 3]
psi = [0.0, "2*pi", 5]
m = [0.0, 0.2, 2]
[prb]
dof = [1, 3]
"""


def _bad(old: str, new: str) -> str:
    assert old in GOOD_CONFIG
    return GOOD_CONFIG.replace(old, new)


#: (label, config text, fragment the one-line message must contain)
CONFIG_CASES = [
    ("unknown key", _bad("length = 27.0", "length = 27.0\nlenght = 27.0"), "beam.lenght"),
    ("unknown section", GOOD_CONFIG + "[plot]\nshow = true\n", "plot"),
    ("missing length", _bad("length = 27.0\n", ""), "beam.length is missing"),
    ("missing beam", GOOD_CONFIG.split("[loads]")[0].replace("[beam]", "[prb]").replace("length", "x") + "[loads]"
     + GOOD_CONFIG.split("[loads]")[1].split("[prb]")[0], "beam"),
    ("length as string", _bad("length = 27.0", 'length = "27"'), "beam.length"),
    ("negative length", _bad("length = 27.0", "length = -27.0"), "beam.length"),
    ("length NaN", _bad("length = 27.0", "length = nan"), "beam.length"),
    ("EI as table", _bad("EI = 88.78", "EI = {value = 88.78}"), "beam.EI"),
    ("EI negative", _bad("EI = 88.78", "EI = -88.78"), "beam.EI"),
    ("EI pole", _bad("EI = 88.78", 'EI = "1/(s - 13.0013)"'), "division by zero at s = 13.0013"),
    ("curvature tan pole", _bad('curvature = "1/27"', 'curvature = "tan(s/10)"'), "pole"),
    ("count below 1", _bad("f = [0.0, 0.0075, 3]", "f = [0.0, 0.0075, 0]"), "loads.f[2] (count)"),
    ("count float", _bad("f = [0.0, 0.0075, 3]", "f = [0.0, 0.0075, 3.5]"), "count"),
    ("range of two", _bad("f = [0.0, 0.0075, 3]", "f = [0.0, 0.0075]"), "loads.f"),
    ("too many loads", _bad("f = [0.0, 0.0075, 3]", "f = [0.0, 0.0075, 100000000]"), "at most"),
    ("unknown load kind", _bad('kind = "polar"', 'kind = "spiral"'), "loads.kind"),
    ("grid key in polar", _bad("m = [0.0, 0.2, 2]", "m = [0.0, 0.2, 2]\nfx = 1.0"), "loads.fx"),
    ("dof zero", _bad("dof = [1, 3]", "dof = 0"), "prb.dof"),
    ("dof string", _bad("dof = [1, 3]", 'dof = "3"'), "prb.dof"),
    ("dof huge", _bad("dof = [1, 3]", "dof = 100000"), "prb.dof"),
    ("lengths not summing", _bad("dof = [1, 3]", "dof = 2\nlengths = [1.0, 1.0]"), "prb.lengths"),
    ("mesh degree", GOOD_CONFIG + "[mesh]\ndegree = 40\n", "mesh.degree"),
    ("unknown solver", GOOD_CONFIG + '[solver]\nsolver = "scipy"\n', "solver.solver"),
    ("unknown solver option", GOOD_CONFIG + "[solver]\ntol = 1e-3\n", "solver.tol"),
    ("import", _bad("EI = 88.78", "EI = \"__import__('os').system('touch owned')\""), "__import__"),
    ("attribute access", _bad("EI = 88.78", 'EI = "s.__class__"'), "attribute access"),
    ("lambda", _bad("EI = 88.78", 'EI = "(lambda: 88.78)()"'), "not allowed"),
    ("comprehension", _bad("EI = 88.78", 'EI = "[s for s in range(3)]"'), "comprehension"),
    ("huge exponent", _bad("EI = 88.78", 'EI = "s**1e9"'), "exponent"),
    ("tower exponent", _bad("EI = 88.78", 'EI = "9**9**9"'), "exponent"),
    ("expression in a range", _bad("psi = [0.0, \"2*pi\", 5]", "psi = [0.0, \"__import__('os')\", 5]"), "loads.psi"),
    ("unknown name", _bad("EI = 88.78", 'EI = "EI0*(1 - s)"'), "unknown name 'EI0'"),
    ("very long", _bad("EI = 88.78", 'EI = "' + "s+" * 300 + '1"'), "at most 500"),
    ("not TOML", "this is not = = toml", "invalid TOML"),
    ("binary", "\udcff", "not UTF-8"),
]


def _prbcas_command() -> list[str]:
    exe = Path(sys.executable).with_name("prbcas")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "prbcas.cli"]


def _run(args, cwd=None):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run(_prbcas_command() + [str(a) for a in args], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=120)


def _write_config(path: Path, text: str) -> Path:
    if text == "\udcff":
        path.write_bytes(b"\xff\xfe[beam]\n")
    else:
        path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("text, fragment", [c[1:] for c in CONFIG_CASES], ids=[c[0] for c in CONFIG_CASES])
def test_malformed_config_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, text, fragment):
    """In-process ``prbcas fit`` (same entry point as the console script): exit 2, one line, no output dir."""
    from prbcas.cli import main

    cfg = _write_config(tmp_path / "bad.toml", text)
    out = tmp_path / "out"
    code = main(["fit", str(cfg), "--out", str(out), "-q"])
    captured = capsys.readouterr()
    assert code == 2, captured
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("prbcas: error:"), captured.err
    assert fragment in lines[0], lines[0]
    assert "Traceback" not in captured.err and captured.out == ""
    assert not out.exists(), "bad input must fail before anything is written"
    assert not (tmp_path / "owned").exists()


@pytest.mark.parametrize("label", ["unknown key", "import", "count below 1", "EI pole"])
def test_malformed_config_through_the_console_script(tmp_path, label):
    """A few of the table's cases through a real subprocess of the installed command."""
    text, fragment = next(c[1:] for c in CONFIG_CASES if c[0] == label)
    cfg = _write_config(tmp_path / "bad.toml", text)
    r = _run(["fit", cfg, "--out", tmp_path / "out"], cwd=tmp_path)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert len(r.stderr.strip().splitlines()) == 1 and fragment in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists() and not (tmp_path / "owned").exists()


@pytest.mark.parametrize("args, fragment", [
    (["fit", "{missing}"], "no such config file"),
    (["fit", "{dir}"], "is a directory"),
    (["solve", "{good}", "--wrench", "0", "nan", "0"], "must be finite"),
    (["solve", "{good}", "--wrench", "0", "1"], "--wrench takes 3 numbers"),
    (["fit", "{good}", "--dof", "0"], "must be an integer >= 1"),
    (["fit", "{good}", "--solver", "fsolve"], "invalid choice"),
    (["export", "{missing}", "--out", "{tmp}/x"], "cannot read the model file"),
    (["export", "{good}", "--out", "{tmp}/x"], "not valid JSON"),
    (["frobnicate"], "invalid choice"),
], ids=["missing file", "directory", "NaN wrench", "two numbers", "dof 0", "bad solver", "missing model",
        "model not JSON", "unknown command"])
def test_bad_command_lines_exit_2_with_one_line(tmp_path, capsys, args, fragment):
    from prbcas.cli import main

    good = _write_config(tmp_path / "good.toml", GOOD_CONFIG)
    subs = {"{missing}": str(tmp_path / "nope.toml"), "{dir}": str(tmp_path), "{good}": str(good)}
    argv = [subs.get(a, a.replace("{tmp}", str(tmp_path))) for a in args]
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and fragment in err, err
    assert not (tmp_path / "x").exists()


# =================================================================================================
# 4. Failure semantics, nothing half-written, reproducible output
# =================================================================================================
def test_fit_uses_converged_loads_and_counts_the_failed():
    """Loads marked failed are left out of Eq. (14) and counted, in fit_prb and evaluate."""
    beam = Beam(30.0, 40.0, 1 / 60)
    loads = LoadSet.polar(f=(0.0, 0.05, 3), psi=(0.0, 2 * np.pi, 7), m=(-0.5, 0.5, 3))
    sol = solve_beams(beam, loads)
    assert sol.n_failed == 0
    failed = np.zeros(len(loads), bool)
    failed[[3, 10, 11, 40]] = True
    sol.success = sol.success & ~failed
    sol.Z = np.where(failed[:, None], np.nan, sol.Z)
    sol.status = ["forced failure" if f else s for f, s in zip(failed, sol.status)]
    model = fit_prb(beam, dof=3, solution=sol)
    reference = fit_prb(beam, loads.subset(~failed), dof=3)
    np.testing.assert_allclose(model.stiffness, reference.stiffness, rtol=1e-9)
    assert model.info["n_failed"] == 4 and model.info["n_loads"] == len(loads) - 4
    errors = prbcas.evaluate(model, beam, solution=sol)
    assert errors["n_failed_continuum"] == 4 and errors["n_used"] <= len(loads) - 4
    assert all(np.isfinite(errors[k]) for k in ("e_x", "e_y", "e_theta", "e_fx", "e_fy", "e_m"))
    sol.success[:] = False
    with pytest.raises(ValueError, match="continuum solves failed"):
        fit_prb(beam, dof=3, solution=sol)


def _failing(real, failed_indices):
    """A solve_beams that marks some loads failed, as a non-converging load would be."""

    def solve(beam, loads, **kw):
        sol = real(beam, loads, **kw)
        idx = [q for q in failed_indices if q < len(sol)] if failed_indices != "all" else list(range(len(sol)))
        sol.success[idx] = False
        sol.Z[idx] = np.nan
        for q in idx:
            sol.status[q] = "continuation stalled at lambda=0.5 (injected by the test)"
        return sol

    return solve


def test_fit_with_failed_loads_writes_what_it_can_and_exits_1(tmp_path, capsys, monkeypatch):
    from prbcas import cli

    cfg = _write_config(tmp_path / "ctr.toml", GOOD_CONFIG)
    monkeypatch.setattr(cli, "solve_beams", _failing(solve_beams, [0, 7, 29]))
    code = cli.main(["fit", str(cfg), "--out", str(tmp_path / "out"), "-q"])
    captured = capsys.readouterr()
    assert code == 1
    assert "3 of 30 continuum solves failed" in captured.err and "Traceback" not in captured.err
    for n in (1, 3):
        doc = json.loads((tmp_path / "out" / f"prb_n{n}.json").read_text())
        assert doc["counts"]["n_failed_continuum"] == 3 and doc["counts"]["n_used"] <= 27
        assert doc["info"]["n_failed"] == 3 and all(v is not None for v in doc["errors"].values())
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["prb_n1.json", "prb_n3.json"]


def test_fit_with_every_load_failed_writes_nothing_and_exits_1(tmp_path, capsys, monkeypatch):
    from prbcas import cli

    cfg = _write_config(tmp_path / "ctr.toml", GOOD_CONFIG)
    monkeypatch.setattr(cli, "solve_beams", _failing(solve_beams, "all"))
    code = cli.main(["fit", str(cfg), "--out", str(tmp_path / "out"), "-q"])
    err = capsys.readouterr().err
    assert code == 1 and "all 30 continuum solves failed" in err and "nothing written" in err
    assert not (tmp_path / "out").exists() or list((tmp_path / "out").iterdir()) == []


def test_solve_that_fails_prints_valid_json_with_its_status_and_exits_1(tmp_path, capsys, monkeypatch):
    from prbcas import cli
    from prbcas.planar.solution import BeamSolution

    def failed_solve(beam, wrench, **kw):
        good = solve_beam(beam, wrench, **kw)
        return BeamSolution(good.collocation, good.wrench, good.z * np.nan, False,
                            "continuation stalled at lambda=0.5 (injected by the test)", good.iterations,
                            "continuation")

    cfg = _write_config(tmp_path / "ctr.toml", GOOD_CONFIG)
    monkeypatch.setattr(cli, "solve_beam", failed_solve)
    code = cli.main(["solve", str(cfg), "--wrench", "0", "0.001", "0"])
    captured = capsys.readouterr()
    doc = json.loads(captured.out)  # strict JSON: NaN is written as null, never as NaN
    assert code == 1 and doc["success"] is False and "injected" in doc["status"]
    assert doc["tip"] == [None, None, None] and "failed" in captured.err


def _json_files(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_same_config_gives_byte_identical_json(tmp_path):
    """Two runs of ``prbcas fit`` (separate processes) and of ``prbcas solve`` give identical bytes."""
    cfg = _write_config(tmp_path / "ctr.toml", GOOD_CONFIG)
    outs = []
    for run in ("a", "b"):
        r = _run(["fit", cfg, "--out", tmp_path / run, "-q"], cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        outs.append(_json_files(tmp_path / run))
    assert sorted(outs[0]) == ["prb_n1.json", "prb_n3.json"]
    assert outs[0] == outs[1]
    for text in outs[0].values():
        doc = json.loads(text)  # strict JSON, no NaN
        assert doc["counts"]["n_failed_continuum"] == 0 and doc["errors"]["e_x"] >= 0
    solves = [_run(["solve", cfg, "--wrench", "0.001", "-0.002", "0.05"]).stdout for _ in range(2)]
    assert solves[0] == solves[1] and json.loads(solves[0])["success"] is True


def test_fit_into_an_unusable_directory_fails_before_solving_and_writes_nothing(tmp_path):
    cfg = _write_config(tmp_path / "ctr.toml", GOOD_CONFIG.replace("f = [0.0, 0.0075, 3]", "f = [0.0, 0.0075, 300]"))
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    before = sorted(p.name for p in tmp_path.iterdir())
    for out in (blocker, blocker / "sub"):
        r = _run(["fit", cfg, "--out", out], cwd=tmp_path)
        assert r.returncode == 2, (r.stdout, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
        assert "solving" not in r.stderr and r.stdout == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == before and blocker.read_text() == "not a directory"


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root can write into a read-only directory")
def test_fit_into_a_read_only_directory_writes_nothing(tmp_path):
    cfg = _write_config(tmp_path / "ctr.toml", GOOD_CONFIG)
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o500)
    try:
        r = _run(["fit", cfg, "--out", out], cwd=tmp_path)
        assert r.returncode == 2 and "not writable" in r.stderr
        assert list(out.iterdir()) == []
    finally:
        out.chmod(0o700)


def test_a_failed_write_leaves_no_partial_file(tmp_path, monkeypatch):
    """Outputs are written to a temporary file then renamed: a failure mid-write leaves nothing."""
    from prbcas.io import export

    target = tmp_path / "prb_n3.json"
    target.write_text("old complete file")

    def broken_fsync(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(export.os, "fsync", broken_fsync)
    model = PRBModel([1.0, 1.0, 1.0], [2.0, 1.0, 1.0], [0.0, 0.0, 0.0])
    with pytest.raises(OSError):
        export.write_model(model, target)
    assert target.read_text() == "old complete file"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["prb_n3.json"]


# =================================================================================================
# Bugs this suite found in the continuum solver (fixed: a-posteriori stability and resolution checks)
# =================================================================================================
def test_newton_does_not_return_an_unstable_equilibrium():
    beam = Beam.catheter()  # EI = 17.185 N·mm², S = 50 mm: Euler load π²EI/(4S²) = 0.017 N
    w = [-0.1, 1e-4, 0.0]  # axial compression 6× the Euler load, a small lateral force
    from prbcas.planar.collocation import discretise

    col = discretise(beam)
    newton = solve_beam(beam, w, solver="newton")
    ipopt = solve_beam(beam, w, solver="ipopt")
    assert newton.success and ipopt.success
    eig_newton = np.linalg.eigvalsh(np.array(col.hessian(newton.z, w))).min()
    assert np.linalg.eigvalsh(np.array(col.hessian(ipopt.z, w))).min() > 0  # IPOPT: a minimum
    # a success must be a stable equilibrium: the energy Hessian positive definite (and the solvers agree)
    assert eig_newton > 0, f"Newton's solution is a saddle (min eigenvalue {eig_newton:.3g})"
    assert np.abs(newton.tip - ipopt.tip).max() < 1e-9 * beam.length
    assert newton.status is prbcas.Status.SUCCESS_STABILISED and "unstable" in newton.message


def test_unresolved_deformation_is_not_marked_success():
    beam = Beam(50.0, 17.185)
    theta = 291.0  # pure end moment: exact circle θ(s) = m·s/EI
    m = theta * 17.185 / 50.0
    sol = solve_beam(beam, [0.0, 0.0, m])
    R = 17.185 / m
    exact = np.array([R * np.sin(theta), R * (1 - np.cos(theta))])
    accurate = np.abs(sol.tip[:2] - exact).max() <= 1e-6 * beam.length
    assert accurate or not sol.success, f"success with a tip error of {np.abs(sol.tip[:2] - exact).max():.3g} mm"
    assert not sol.success and sol.status is prbcas.Status.MESH_TOO_COARSE
    fine = solve_beam(beam, [0.0, 0.0, m], mesh=Mesh(160, 6))  # 1.8 rad per interval: resolved
    assert fine.success and np.abs(fine.tip[:2] - exact).max() <= 1e-6 * beam.length


@pytest.mark.parametrize("extra", [{"tip_offset": "x"}, {"tip_offset": None}, {"base_length": [1.0]}, {"info": 5},
                                   {"dof": None}], ids=["tip_offset str", "tip_offset None", "base_length list",
                                                        "info int", "dof None"])
def test_prb_model_data_of_the_wrong_type_gives_value_error(extra):
    data = {"lengths": [1.0, 1.0], "stiffness": [1.0, 1.0], "phi0": [0.0, 0.0], **extra}
    with pytest.raises(ValueError, match=next(iter(extra))):
        PRBModel.from_dict(data)


# =================================================================================================
# 5. Round two (issue 15): every example of the issue and at least one variant per cause
# =================================================================================================
import resource  # noqa: E402
import signal  # noqa: E402

import casadi as ca  # noqa: E402

from prbcas.cli import main as cli_main  # noqa: E402
from prbcas.core.limits import MAX_DOF  # noqa: E402
from prbcas.io import export as export_io  # noqa: E402
from prbcas.io import files as files_io  # noqa: E402
from prbcas.io.export import export_model, read_model  # noqa: E402
from prbcas.planar import compiled as compiled_cache  # noqa: E402

SMALL_CONFIG = GOOD_CONFIG.replace("f = [0.0, 0.0075, 3]", "f = [0.0, 0.0075, 2]").replace(
    'psi = [0.0, "2*pi", 5]', 'psi = [0.0, "2*pi", 3]')
MODEL3 = PRBModel([9.0, 9.0, 9.0], [20.0, 10.0, 10.0], [0.1, 0.2, 0.3], 0.05)


def _cli(argv, capsys):
    """In-process ``prbcas``: (exit code, stdout, the lines of stderr)."""
    code = cli_main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err.strip().splitlines()


def _one_error_line(lines, fragment=""):
    assert len(lines) == 1 and lines[0].startswith("prbcas:"), lines
    assert fragment in lines[0], lines[0]
    assert "Traceback" not in lines[0]


def _snapshot(folder: Path) -> dict:
    """Every entry of ``folder`` (hidden ones too) with its bytes: what 'unchanged' is compared on."""
    return {p.name: (p.read_bytes() if p.is_file() else "dir") for p in sorted(folder.iterdir())}


def _limited(kib: int):
    """preexec_fn: a file-size limit of ``kib`` KiB for the child (``ulimit -f``)."""
    def set_limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (kib * 1024, kib * 1024))
    return set_limit


def _run_limited(args, kib, cwd):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run(_prbcas_command() + [str(a) for a in args], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=120, preexec_fn=_limited(kib))


# -- cause 1: a failed export never replaces good files ---------------------------------------------
def test_export_under_a_file_size_limit_leaves_the_complete_export_untouched(tmp_path):
    """Issue: `ulimit -f 8; prbcas export` shrank prb_cartesian_stiffness.casadi from 12932 to 8192 bytes."""
    model_file = export_io.write_model(MODEL3, tmp_path / "prb_n3.json")
    gen = tmp_path / "gen"
    export_model(MODEL3, gen)
    before = _snapshot(gen)
    assert max(len(v) for v in before.values()) > 8 * 1024  # the limit bites on a real file
    r = _run_limited(["export", model_file, "--out", gen], 8, tmp_path)
    assert r.returncode == 3, (r.stdout, r.stderr)
    _one_error_line(r.stderr.strip().splitlines(), "nothing was written")
    assert _snapshot(gen) == before  # byte for byte, and no staging folder left
    # ulimit -f 4 into an empty folder: nothing at all (it used to leave three truncated .casadi files)
    r = _run_limited(["export", model_file, "--out", tmp_path / "gen4"], 4, tmp_path)
    assert r.returncode == 3 and not (tmp_path / "gen4").exists(), r.stderr


def test_a_casadi_file_that_does_not_reload_is_never_swapped_in(tmp_path, monkeypatch):
    """Variant: Function.save reports nothing when its file is cut short; the reload check catches it."""
    gen = tmp_path / "gen"
    export_model(MODEL3, gen)
    before = _snapshot(gen)
    real_save = ca.Function.save

    def truncated_save(self, path, *args):
        real_save(self, path, *args)
        with open(path, "r+b") as fh:
            fh.truncate(os.path.getsize(path) // 2)

    monkeypatch.setattr(ca.Function, "save", truncated_save)
    with pytest.raises(OSError, match="incomplete after writing"):
        export_model(PRBModel([9.0, 9.0, 9.0], [1.0, 2.0, 3.0], [0.0, 0.0, 0.0]), gen)
    assert _snapshot(gen) == before


def test_an_export_interrupted_during_the_swap_is_rolled_back(tmp_path, monkeypatch):
    """Variant: the third rename raises KeyboardInterrupt; the two already swapped are restored."""
    gen = tmp_path / "gen"
    export_model(MODEL3, gen)
    before = _snapshot(gen)
    real_replace, calls = os.replace, []

    def interrupted_replace(src, dst):
        calls.append(dst)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real_replace(src, dst)

    monkeypatch.setattr(files_io.os, "replace", interrupted_replace)
    with pytest.raises(KeyboardInterrupt):
        export_model(PRBModel([9.0, 9.0, 9.0], [1.0, 2.0, 3.0], [0.0, 0.0, 0.0]), gen)
    monkeypatch.undo()
    assert _snapshot(gen) == before


def test_an_export_of_fewer_joints_removes_the_stale_stiffness_file(tmp_path):
    """Variant: a 2-DoF export over a 3-DoF one must not leave the 3-DoF model's stiffness beside it."""
    gen = tmp_path / "gen"
    export_model(MODEL3, gen)
    written = export_model(PRBModel([13.5, 13.5], [5.0, 6.0], [0.0, 0.1]), gen)
    assert sorted(p.name for p in gen.iterdir()) == sorted(p.name for p in written.values())
    assert "prb_cartesian_stiffness.casadi" not in {p.name for p in gen.iterdir()}
    assert ca.Function.load(str(gen / "prb_fk.casadi")).size1_in(0) == 2


# -- cause 2: the compiled-engine cache ---------------------------------------------------------------
def _tiny_functions():
    x = ca.SX.sym("x", 2)
    return [ca.Function("prbcas_hostile_probe", [x], [ca.sin(x) * 3])]


@pytest.mark.skipif(compiled_cache.compiler() is None, reason="needs a C compiler")
def test_a_truncated_cached_library_is_rebuilt_never_loaded(tmp_path, monkeypatch, capsys):
    """Issue: `truncate -s 150000` of the cached engine, then PRBCAS_COMPILE=1 → bus error (exit 135)."""
    from prbcas.planar import compiled

    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path / "cache"))
    fns = _tiny_functions()
    lib, ready = compiled.compile_functions(fns, "hostile_probe")
    assert ready and compiled.verified(lib)
    with open(lib, "r+b") as fh:
        fh.truncate(lib.stat().st_size // 2)
    assert not compiled.verified(lib)
    assert compiled.load_compiled({"f": fns[0]}, lib) is None  # refused: never handed to dlopen
    assert "does not match its checksum" in capsys.readouterr().err
    lib2, ready = compiled.compile_functions(fns, "hostile_probe", build=False)
    assert lib2 == lib and not ready  # not rebuilt unless asked, and not trusted
    lib3, ready = compiled.compile_functions(fns, "hostile_probe")  # rebuilt
    assert ready and lib3 == lib
    loaded = compiled.load_compiled({"f": fns[0]}, lib3)
    np.testing.assert_allclose(np.asarray(loaded["f"]([0.3, -1.0])).ravel(), 3 * np.sin([0.3, -1.0]), rtol=1e-15)
    # variant: a garbage (or huge) checksum file is not a match either
    (lib.parent / (lib.name + ".sha256")).write_bytes(b"0" * 10_000)
    assert not compiled.verified(lib)


def test_a_recipe_entry_naming_another_file_is_ignored(tmp_path, monkeypatch):
    """A recipe entry is trusted only to name a verified engine library in the cache folder itself."""
    from prbcas.planar import compiled

    monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path))
    (tmp_path / "secret.so").write_bytes(b"x")
    for text in ("../secret.so", "/etc/passwd", "prbcas_engine_missing.so", "secret.so", "\xff\xfe"):
        (tmp_path / "prbcas_engine_recipe_abc.txt").write_text(text, encoding="latin-1")
        assert compiled.recipe_library("prbcas_engine", "abc") is None, text
    assert compiled.recipe_library("prbcas_engine", "nothing-recorded") is None


@pytest.mark.parametrize("where", ["cache dir is a file", "no home directory"])
def test_an_unusable_cache_falls_back_to_the_vm_with_one_notice(tmp_path, monkeypatch, capsys, where):
    """Issue: PRBCAS_CACHE_DIR set to a file, or HOME=/proc/self/nohome → FileExistsError/FileNotFoundError."""
    from prbcas.planar import compiled

    if where == "cache dir is a file":
        (tmp_path / "afile").write_text("x")
        monkeypatch.setenv("PRBCAS_CACHE_DIR", str(tmp_path / "afile"))
    else:
        monkeypatch.delenv("PRBCAS_CACHE_DIR", raising=False)
        monkeypatch.setenv("HOME", "/proc/self/nohome")
    if compiled.compiler() is not None:
        path, ready = compiled.compile_functions(_tiny_functions(), "hostile_probe")
        assert path is None and not ready
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "using CasADi's virtual machine instead" in err[0]
    # through the command, compiled engine forced on: the fit runs on the VM and says so once
    monkeypatch.setenv("PRBCAS_COMPILE", "1")
    cfg = _write_config(tmp_path / "ctr.toml", SMALL_CONFIG)
    code, out, err = _cli(["fit", cfg, "--out", tmp_path / "out", "-q"], capsys)
    assert code == 0 and "prb_n3.json" in out
    assert len(err) <= 1 and all("virtual machine" in line for line in err), err


# -- cause 3: write errors are one line and leave nothing half-done -----------------------------------
def test_fit_under_a_file_size_limit_exits_3_in_one_line_and_keeps_old_files(tmp_path):
    """Issue: `ulimit -f 1; prbcas fit` kept the old files but printed a traceback."""
    cfg = _write_config(tmp_path / "ctr.toml", SMALL_CONFIG)
    out = tmp_path / "out"
    out.mkdir()
    (out / "prb_n1.json").write_text("old 1\n")
    (out / "prb_n3.json").write_text("old 3\n")
    r = _run_limited(["fit", cfg, "--out", out, "-q"], 1, tmp_path)
    assert r.returncode == 3, (r.stdout, r.stderr)
    _one_error_line(r.stderr.strip().splitlines(), "File too large")
    assert _snapshot(out) == {"prb_n1.json": b"old 1\n", "prb_n3.json": b"old 3\n"}


@pytest.mark.parametrize("case", ["300-character component", "4051-character path", "a file on the way"])
def test_output_paths_the_file_system_refuses_exit_2_before_anything(tmp_path, capsys, monkeypatch, case):
    """Issue: ENAMETOOLONG from Path.exists(); a 4051-character path passed the check, then a traceback."""
    from prbcas import cli

    monkeypatch.setattr(cli, "solve_beams", lambda *a, **k: pytest.fail("solved before checking the output"))
    cfg = _write_config(tmp_path / "ctr.toml", SMALL_CONFIG)
    model_file = export_io.write_model(MODEL3, tmp_path / "m.json")
    (tmp_path / "blocker").write_text("x")
    before = sorted(p.name for p in tmp_path.iterdir())
    if case == "300-character component":
        out = tmp_path / ("x" * 300)
        argv = ["fit", cfg, "--out", out, "-q"]
        fragment = "File name too long"
    elif case == "4051-character path":
        out = str(tmp_path / "deep")
        while len(out) < 4051:
            out += "/" + "d" * 200
        out = out[:4051]
        argv = ["export", model_file, "--out", out, "-q"]
        fragment = "PATH_MAX"
    else:
        argv = ["export", model_file, "--out", tmp_path / "blocker" / "gen", "-q"]
        fragment = "is not a directory"
    code, out_text, err = _cli(argv, capsys)
    assert code == 2 and out_text == ""
    _one_error_line(err, fragment)
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_a_directory_in_place_of_an_output_file_is_found_before_the_solve(tmp_path, capsys, monkeypatch):
    """Issue: a directory prb_n3.json in the output folder → IsADirectoryError after the solve,
    with prb_n1.json already written."""
    from prbcas import cli

    monkeypatch.setattr(cli, "solve_beams", lambda *a, **k: pytest.fail("solved before checking the output"))
    cfg = _write_config(tmp_path / "ctr.toml", SMALL_CONFIG)
    (tmp_path / "out" / "prb_n3.json").mkdir(parents=True)
    code, _, err = _cli(["fit", cfg, "--out", tmp_path / "out", "-q"], capsys)
    assert code == 2
    _one_error_line(err, "prb_n3.json' exists and is not a regular file")
    assert _snapshot(tmp_path / "out") == {"prb_n3.json": "dir"}


def test_a_disk_that_fills_during_the_second_file_leaves_neither(tmp_path, capsys, monkeypatch):
    """Variant: ENOSPC on the second model file of a fit: exit 3, the first is not left behind."""
    real, calls = files_io._write_and_sync, []

    def full_disk(path, data):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(28, "No space left on device", path)
        return real(path, data)

    monkeypatch.setattr(files_io, "_write_and_sync", full_disk)
    cfg = _write_config(tmp_path / "ctr.toml", SMALL_CONFIG)
    code, out, err = _cli(["fit", cfg, "--out", tmp_path / "out", "-q"], capsys)
    assert code == 3 and out == ""
    _one_error_line(err, "No space left on device")
    assert not (tmp_path / "out").exists()


# -- cause 4: interrupts, whatever the phase ------------------------------------------------------------
def _interrupt_then(result):
    """A stand-in that delivers a real SIGINT, then behaves as CasADi did when it swallowed one."""
    def fake(*args, **kwargs):
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt:
            pass  # CasADi catches it inside its C++ code and carries on...
        return result(*args, **kwargs)  # ...with a None result, a wrong-arguments error, ...
    return fake


def _none_solution(*args, **kwargs):
    return None  # later: AttributeError: 'NoneType' object has no attribute ...


def _wrong_arguments(*args, **kwargs):
    raise NotImplementedError("Wrong number or type of arguments for overloaded function")


def _keyboard_runtime_error(*args, **kwargs):
    raise RuntimeError(".../casadi/core/function.cpp: Error in Function::call: KeyboardInterrupt")


@pytest.mark.parametrize("phase, target, result", [
    ("solve", "solve_beams", _none_solution),
    ("fit", "fit_prb", _wrong_arguments),
    ("evaluation", "evaluate", _keyboard_runtime_error),
    ("solve, swallowed entirely", "solve_beams", solve_beams),
    ("writing", "commit_files", None),
], ids=["solve", "fit", "evaluation", "swallowed", "writing"])
def test_an_interrupt_in_any_phase_exits_130_in_one_line_with_nothing_written(tmp_path, capsys, monkeypatch,
                                                                               phase, target, result):
    """Issue: SIGINT during the solve, the fit or the evaluation gave AttributeError, NotImplementedError or
    RuntimeError tracebacks with exit 1."""
    from prbcas import cli

    if target == "commit_files":
        real = files_io._swap

        def swap_then_interrupt(*args):
            real(*args)
            signal.raise_signal(signal.SIGINT)  # held back during the swap, delivered right after it

        monkeypatch.setattr(files_io, "_swap", swap_then_interrupt)
    else:
        monkeypatch.setattr(cli, target, _interrupt_then(result))
    handler = signal.getsignal(signal.SIGINT)
    cfg = _write_config(tmp_path / "ctr.toml", SMALL_CONFIG)
    code, _, err = _cli(["fit", cfg, "--out", tmp_path / "out", "-q"], capsys)
    assert code == 130
    _one_error_line(err, "interrupted")
    out = tmp_path / "out"
    if target == "commit_files":  # the interrupt came after a complete swap: the complete output
        assert sorted(p.name for p in out.iterdir()) == ["prb_n1.json", "prb_n3.json"]
    else:
        assert not out.exists()
    assert signal.getsignal(signal.SIGINT) is handler  # the command's handler is removed again


def test_sigint_to_the_running_command_exits_130_in_one_line(tmp_path):
    """The issue's `timeout --preserve-status -s INT T prbcas fit long.toml`, once, mid-solve."""
    cfg = _write_config(tmp_path / "long.toml", GOOD_CONFIG.replace("f = [0.0, 0.0075, 3]", "f = [0.0, 0.0075, 400]"))
    proc = subprocess.Popen(_prbcas_command() + ["fit", str(cfg), "--out", str(tmp_path / "out")],
                            stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            env=dict(os.environ, OMP_NUM_THREADS="1"))
    line = proc.stderr.readline()  # "prbcas: solving N loads ...": the solve starts now
    assert "solving" in line, line
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    _one_error_line(err.strip().splitlines(), "interrupted")
    assert not (tmp_path / "out").exists()


# -- cause 5: options checked before any solve and before creating anything ----------------------------
@pytest.mark.parametrize("argv, fragment", [
    (["fit", "{cfg}", "--dof", "1001"], "must be an integer in [1, 200]"),
    (["fit", "{cfg}", "--dof", "3", f"{MAX_DOF + 1}"], "must be an integer in [1, 200]"),
    (["fit", "{cfg}", "--dof", "2", "--solver", "scipy"], "invalid choice"),
    (["fit", "{dof201}"], "prb.dof = 201"),
], ids=["dof 1001", "dof 201 after a good one", "bad solver", "config dof 201"])
def test_every_option_is_checked_before_any_solve_or_folder(tmp_path, capsys, monkeypatch, argv, fragment):
    """Issue: --dof 1001 was refused after the solve, leaving an empty output folder."""
    from prbcas import cli

    monkeypatch.setattr(cli, "solve_beams", lambda *a, **k: pytest.fail("solved before checking the options"))
    cfg = _write_config(tmp_path / "ctr.toml", SMALL_CONFIG)
    dof201 = _write_config(tmp_path / "d.toml", SMALL_CONFIG.replace("dof = [1, 3]", "dof = 201"))
    subs = {"{cfg}": cfg, "{dof201}": dof201}
    code, _, err = _cli([subs.get(a, a) for a in argv] + ["--out", tmp_path / "out", "-q"], capsys)
    assert code == 2
    _one_error_line(err, fragment)
    assert not (tmp_path / "out").exists()


def test_a_fit_whose_solves_all_fail_creates_no_folder(tmp_path, capsys, monkeypatch):
    """Variant: the output folder is created only when there is something to write."""
    from prbcas import cli

    monkeypatch.setattr(cli, "solve_beams", _failing(solve_beams, "all"))
    cfg = _write_config(tmp_path / "ctr.toml", SMALL_CONFIG)
    code, _, err = _cli(["fit", cfg, "--out", tmp_path / "new" / "out", "-q"], capsys)
    assert code == 1 and "nothing written" in err[-1]
    assert not (tmp_path / "new").exists()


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


def test_a_bad_profile_through_the_command_exits_2(tmp_path, capsys):
    cfg = _write_config(tmp_path / "c.toml", SMALL_CONFIG.replace('curvature = "1/27"', 'curvature = "tan(1e10*s)"'))
    code, _, err = _cli(["fit", cfg, "--out", tmp_path / "out", "-q"], capsys)
    assert code == 2
    _one_error_line(err, "beam.curvature")
    assert not (tmp_path / "out").exists()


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


# -- cause 7: mesh limits ----------------------------------------------------------------------------------
@pytest.mark.parametrize("make, fragment", [
    (lambda: Mesh(16, 10), "mesh degree must be an integer in [1, 9]"),
    (lambda: Mesh(16, 11), "CasADi's Legendre collocation supports degree <= 9"),
    (lambda: Mesh(30000, 5), "needs about"),
    (lambda: Mesh(100000, 9), "at most 2 GiB"),
    (lambda: Mesh(100000, 2), "use intervals*degree <= 134217"),  # variant: the bound is on K·d, not on K
    (lambda: Mesh(100001, 1), "mesh intervals must be an integer in [1, 100000]"),
], ids=["degree 10", "degree 11", "30000x5", "100000x9", "100000x2", "100001x1"])
def test_meshes_beyond_the_solver_or_memory_are_refused_before_allocating(make, fragment):
    with pytest.raises(ValueError) as info:
        make()
    assert fragment in str(info.value)


def test_the_mesh_memory_bound_follows_its_documented_formula():
    import re

    with pytest.raises(ValueError, match=r"use intervals\*degree <= (\d+)") as info:
        Mesh(100000, 9)
    n_max = int(re.search(r"<= (\d+)", str(info.value)).group(1))
    a, b = Mesh.BYTES_PER_UNKNOWN_SQUARED, Mesh.BYTES_PER_UNKNOWN
    assert a * n_max**2 + b * n_max <= Mesh.MEMORY_BUDGET < a * (n_max + 1) ** 2 + b * (n_max + 1)
    k = n_max // 9
    m = Mesh(k, 9)  # the largest mesh of degree 9 accepted, and one more interval is refused
    assert m.memory_estimate() == a * (9 * k) ** 2 + b * 9 * k
    with pytest.raises(ValueError, match="needs about"):
        Mesh(k + 1, 9)


@pytest.mark.parametrize("mesh_toml, fragment", [
    ("degree = 10", "mesh.degree = 10"), ("degree = 11", "mesh.degree = 11"), ("degree = 12", "mesh.degree = 12"),
    ("intervals = 30000\ndegree = 5", "needs about"), ("intervals = 100000\ndegree = 9", "needs about"),
], ids=["10", "11", "12", "30000x5", "100000x9"])
def test_mesh_limits_in_a_config_exit_2_at_once(tmp_path, capsys, mesh_toml, fragment):
    cfg = _write_config(tmp_path / "m.toml", SMALL_CONFIG + "[mesh]\n" + mesh_toml + "\n")
    code, _, err = _cli(["fit", cfg, "--out", tmp_path / "out", "-q"], capsys)
    assert code == 2
    _one_error_line(err, fragment)


# -- cause 8: large curvature --------------------------------------------------------------------------------
@pytest.mark.parametrize("length, curvature", [(5.0, 1e5), (5.0, 1e10), (5.0, 1e300), (4.0, "exp(exp(s))"),
                                               (5.0, -1e5), (5.0, "1e5*sin(s)")],
                         ids=["1e5", "1e10", "1e300", "exp(exp(s))", "-1e5", "1e5 sin(s)"])
def test_a_member_the_mesh_cannot_resolve_is_refused_with_the_reason(length, curvature):
    """Issue: `RuntimeError: the unloaded shape could not be solved` as a traceback."""
    with pytest.raises(ValueError, match="turns by .* rad within one mesh interval.*no mesh within the limits"):
        solve_beam(Beam(length, 1.0, curvature), [0.0, 0.0, 0.0])


def test_the_suggested_mesh_solves_the_member_it_was_suggested_for():
    """Variant: 400 rad on 16 intervals is refused with a mesh size that then solves (closed form:
    under a pure moment m the tip angle is κ·S + m·S/EI)."""
    beam = Beam(5.0, 1.0, 80.0)
    with pytest.raises(ValueError, match=r"use at least (\d+) intervals") as info:
        solve_beam(beam, [0.0, 0.0, 0.01])
    import re

    need = int(re.search(r"use at least (\d+) intervals", str(info.value)).group(1))
    sol = solve_beam(beam, [0.0, 0.0, 0.01], mesh=Mesh(need, 5))
    assert sol.success
    assert abs(sol.tip[2] - (80.0 * 5.0 + 0.01 * 5.0)) < 1e-9 * 400.0
    radius = 1.0 / (80.0 + 0.01)  # constant curvature: the tip lies on a circle
    phi = 5.0 / radius
    # a success promises the tip to the resolution tolerance (ContinuumOptions.resolution_tol·S)
    tol = prbcas.ContinuumOptions().resolution_tol * 5.0
    np.testing.assert_allclose(sol.tip[:2], [radius * np.sin(phi), radius * (1 - np.cos(phi))], rtol=0, atol=tol)


def test_large_curvature_in_a_config_names_the_key(tmp_path, capsys):
    cfg = _write_config(tmp_path / "k.toml", SMALL_CONFIG.replace('curvature = "1/27"', "curvature = 1e5"))
    code, _, err = _cli(["fit", cfg, "--out", tmp_path / "out", "-q"], capsys)
    assert code == 2
    _one_error_line(err, "beam.curvature = 100000.0")


# -- causes 9 and 10: model files parsed strictly, one DoF bound -----------------------------------------------
def _model_doc(**changes):
    doc = export_io.model_document(MODEL3, config="x.toml")
    doc.update(changes)
    return doc


MODEL_CASES = [
    ("lengths strings", {"lengths": ["9", "9", "9"]}, "lengths[0] must be a number, got '9'"),
    ("phi0 booleans", {"phi0": [True, False, True]}, "phi0[0] must be a number, got True"),
    ("lengths nested", {"lengths": [[9, 9, 9]]}, "lengths[0] must be a number, got [9, 9, 9]"),
    ("misspelt tip_offset", {"tip_ofset": 0.5}, "unknown key 'tip_ofset' (did you mean 'tip_offset'?)"),
    ("subnormal stiffness", {"stiffness": [1e-320, 1, 1]}, "stiffness must lie in [1e-100, 1e+100]"),
    # variants
    ("stiffness ratio", {"stiffness": [1e-3, 1e8, 1.0]}, "stiffness spans a ratio max/min = 1e+11"),
    ("stiffness null", {"stiffness": None}, "stiffness must be a list of numbers, got NoneType"),
    ("stiffness a dict", {"stiffness": {"k1": 1}}, "stiffness must be a list of numbers, got dict"),
    ("dof a string", {"dof": "3"}, "dof must be the integer 3"),
    ("dof a float", {"dof": 3.0}, "dof must be the integer 3"),
    ("tip_offset a bool", {"tip_offset": True}, "tip_offset must be a finite number"),
    ("units in metres", {"units": {**PRBModel.UNITS, "lengths": "m"}}, "units.lengths must be 'mm'"),
    ("units a string", {"units": "SI"}, "units.units must be"),
    ("unknown key", {"stifness": [1, 1, 1]}, "unknown key 'stifness' (did you mean 'stiffness'?)"),
    ("2000 joints", {"dof": 2000, "lengths": [0.01] * 2000, "stiffness": [1.0] * 2000, "phi0": [0.0] * 2000},
     "lengths has 2000 entries; a model has at most 200 joints"),
    ("20000 joints", {"dof": 20000, "lengths": [0.01] * 20000, "stiffness": [1.0] * 20000, "phi0": [0.0] * 20000},
     "lengths has 20000 entries"),
    ("201 joints", {"dof": 201, "lengths": [0.1] * 201, "stiffness": [1.0] * 201, "phi0": [0.0] * 201},
     "at most 200 joints"),
]


@pytest.mark.parametrize("changes, fragment", [c[1:] for c in MODEL_CASES], ids=[c[0] for c in MODEL_CASES])
def test_model_files_are_parsed_strictly(tmp_path, changes, fragment):
    path = tmp_path / "m.json"
    path.write_text(json.dumps(_model_doc(**changes)))
    with pytest.raises(ValueError) as info:
        read_model(path)
    assert fragment in str(info.value) and str(path) in str(info.value), str(info.value)


def test_a_bad_model_file_through_export_exits_2_quickly_and_writes_nothing(tmp_path, capsys):
    path = tmp_path / "big.json"
    path.write_text(json.dumps(_model_doc(dof=2000, lengths=[0.01] * 2000, stiffness=[1.0] * 2000, phi0=[0.0] * 2000)))
    code, _, err = _cli(["export", path, "--out", tmp_path / "gen", "-q"], capsys)
    assert code == 2
    _one_error_line(err, "at most 200 joints")
    assert not (tmp_path / "gen").exists()


def test_the_dof_bound_is_the_same_for_fits_model_files_and_exports(tmp_path):
    assert MAX_DOF == prbcas.planar.fit.joints.MAX_DOF == 200
    with pytest.raises(ValueError, match="<= 200"):
        fit_prb(Beam(5.0, 1.0), LoadSet([0, 0, 0.1]), dof=201)
    big = PRBModel(np.full(201, 0.1), np.ones(201), np.zeros(201))
    with pytest.raises(ValueError, match="at most 200 joints"):
        export_io.exported_functions(big)
    with pytest.raises(ValueError, match="at most 200 joints"):
        PRBModel.from_dict(big.to_dict())
    edge = PRBModel.from_dict(PRBModel(np.full(200, 0.1), np.ones(200), np.zeros(200)).to_dict())
    assert edge.dof == 200
    with pytest.raises(ValueError, match="stiffness must lie in"):  # and no NaN stiffness is exported
        export_model(PRBModel([9.0, 9.0, 9.0], [1e-320, 1.0, 1.0], [0.0, 0.0, 0.0]), tmp_path / "gen")
    assert not (tmp_path / "gen").exists()


def test_a_model_file_can_only_carry_known_provenance(tmp_path):
    """Variant: what write_model writes, read_model reads: unknown extra keys are refused on writing."""
    with pytest.raises(ValueError, match="not provenance keys"):
        export_io.write_model(MODEL3, tmp_path / "m.json", comment="x")
    path = export_io.write_model(MODEL3, tmp_path / "m.json", note="a note", config="c.toml")
    assert np.array_equal(read_model(path).parameters, MODEL3.parameters)


# -- cause 11: types and nesting ---------------------------------------------------------------------------------
@pytest.mark.parametrize("old, new, fragment", [
    ('kind = "polar"', 'kind = ["polar"]', "loads.kind = ['polar']: must be one of"),
    ('kind = "polar"', "kind = {a = 1}", "loads.kind = {'a': 1}: must be one of"),
    ("dof = [1, 3]", "dof = " + "[" * 500 + "3" + "]" * 500, "nests too deeply"),
    ("dof = [1, 3]", "dof = " + "{a = " * 50000 + "1" + "}" * 50000, "nests too deeply"),
    ("dof = [1, 3]", "dof = " + "[" * 40 + "3" + "]" * 40, "nests deeper than 32 levels"),  # parsed, then refused
    ("[prb]", '[solver]\nsolver = ["newton"]\n[prb]', "solver.solver = ['newton']: must be one of"),
    ("length = 27.0", 'length = 27.0\nname = ["x"]', "beam.name"),
], ids=["kind list", "kind table", "dof 500 deep", "50000 inline tables", "dof 40 deep", "solver list", "name list"])
def test_wrong_types_and_deep_nesting_in_a_config_exit_2(tmp_path, capsys, old, new, fragment):
    cfg = _write_config(tmp_path / "t.toml", SMALL_CONFIG.replace(old, new, 1))
    code, _, err = _cli(["fit", cfg, "--out", tmp_path / "out", "-q"], capsys)
    assert code == 2
    _one_error_line(err, fragment)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("depth, fragment", [(5000, "too deep to read"), (40, "nests deeper than 32 levels")])
def test_deeply_nested_model_json_is_refused(tmp_path, depth, fragment):
    path = tmp_path / "deep.json"
    path.write_text('{"lengths": [9, 9, 9], "stiffness": [1, 1, 1], "phi0": [0, 0, 0], "info": '
                    + "[" * depth + "]" * depth + "}")
    with pytest.raises(ValueError, match=fragment):
        read_model(path)


def test_empty_batches_give_empty_results():
    """Issue: model.equilibrium(np.zeros((0, 3))) and .jacobian(np.zeros((0, 3))) raised 'Degenerate map'."""
    eq = MODEL3.equilibrium(np.zeros((0, 3)))
    assert eq.phi.shape == (0, 3) and eq.tip.shape == (0, 3) and eq.success.shape == (0,)
    assert eq.residual.shape == (0,) and eq.stable.shape == (0,)
    assert MODEL3.jacobian(np.zeros((0, 3))).shape == (0, 3, 3)
    assert MODEL3.tip(np.zeros((0, 3))).shape == (0, 3)  # variants
    assert MODEL3.torques(np.zeros((0, 3)), [0.0, 0.0, 1.0]).shape == (0, 3)
    assert MODEL3.estimate_wrench(np.zeros((0, 3))).shape == (0, 3)


# -- cause 12: the command line --------------------------------------------------------------------------------------
@pytest.mark.parametrize("wrench", [["0", "-1e-3", "0"], ["0", "-1E-3", "-.5e-1"], ["-1e-4", "0", "-2e-2"]],
                         ids=["issue", "capital E, leading dot", "all negative"])
def test_negative_numbers_in_exponent_notation_are_values(tmp_path, capsys, wrench):
    """Issue: `--wrench 0 -1e-3 0` failed with 'expected 3 arguments'."""
    cfg = _write_config(tmp_path / "ctr.toml", SMALL_CONFIG)
    code, out, err = _cli(["solve", cfg, "--wrench", *wrench], capsys)
    assert code == 0, err
    assert json.loads(out)["wrench"] == [float(w) for w in wrench]


def test_negative_infinity_is_read_as_a_value_and_refused(tmp_path, capsys):
    cfg = _write_config(tmp_path / "ctr.toml", SMALL_CONFIG)
    code, _, err = _cli(["solve", cfg, "--wrench", "0", "-inf", "0"], capsys)
    assert code == 2
    _one_error_line(err, "must be finite, got '-inf'")


@pytest.mark.parametrize("text", ["+".join(["s"] * 42), "*".join(["s"] * 42), "-".join(["s"] * 120),
                                  "/".join(["(s+1)"] * 60), "(" * 45 + "s" + ")" * 45])
def test_flat_chains_are_one_level_deep(text):
    """Issue: an 83-character flat sum was refused as 'nests deeper than 40 levels'."""
    assert np.isfinite(SafeExpression(text)(1.5))


@pytest.mark.parametrize("text", ["-" * 41 + "s", "sin(" * 41 + "s" + ")" * 41, "s*(" * 41 + "s" + ")" * 41])
def test_real_nesting_is_still_bounded(text):
    with pytest.raises(ExpressionError, match="nests deeper than 40 levels"):
        SafeExpression(text)
