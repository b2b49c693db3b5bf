"""Malformed input to the library (issue 8, part 2): a table of inputs, each with the message
fragment its one-line ``ValueError`` must contain; and empty batches (issue 15, cause 11).
"""

from __future__ import annotations

import numpy as np
import pytest
from hostile_support import MODEL3, S5

from prbcas import Beam, LoadSet, Mesh, PRBModel, fit_prb, solve_beam, solve_beams
from prbcas.core.profiles.expressions import SafeExpression

#: (label, input, fragment its message must contain): input → the message it must give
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


def test_empty_batches_give_empty_results():
    """Issue: model.equilibrium(np.zeros((0, 3))) and .jacobian(np.zeros((0, 3))) raised 'Degenerate map'."""
    eq = MODEL3.equilibrium(np.zeros((0, 3)))
    assert eq.phi.shape == (0, 3) and eq.tip.shape == (0, 3) and eq.success.shape == (0,)
    assert eq.residual.shape == (0,) and eq.stable.shape == (0,)
    assert MODEL3.jacobian(np.zeros((0, 3))).shape == (0, 3, 3)
    assert MODEL3.tip(np.zeros((0, 3))).shape == (0, 3)  # variants
    assert MODEL3.torques(np.zeros((0, 3)), [0.0, 0.0, 1.0]).shape == (0, 3)
    assert MODEL3.estimate_wrench(np.zeros((0, 3))).shape == (0, 3)
