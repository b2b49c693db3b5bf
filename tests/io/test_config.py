"""TOML configs: the paper's members, the format, and strict validation with one-line messages."""

import copy
import math

import numpy as np
import pytest
from paths import CONFIGS  # noqa: E402

from prbcas import Beam, LoadSet
from prbcas.io.config import ConfigError, load_config, parse_config

PRESETS = {
    "catheter": (Beam.catheter, 3410),
    "ctr_inner_tube": (Beam.ctr_inner_tube, 6820),
    "variable_curvature": (Beam.variable_curvature_tube, 6820),
    "variable_stiffness": (Beam.variable_stiffness_catheter, 3410),
}


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_paper_configs_describe_the_paper_members(name):
    preset, n_loads = PRESETS[name]
    cfg = load_config(CONFIGS / f"{name}.toml")
    ref = preset()
    assert cfg.beam.length == ref.length
    s = np.linspace(0.0, ref.length, 41)
    np.testing.assert_allclose(cfg.beam.EI(s), ref.EI(s), rtol=1e-14)
    np.testing.assert_allclose(cfg.beam.curvature(s), ref.curvature(s), rtol=1e-14, atol=1e-16)
    assert len(cfg.loads) == n_loads  # the counts the paper states
    assert cfg.dof == [3, 4, 10, 15, 20]


def test_ctr_config_loads_are_the_paper_grid():
    cfg = load_config(CONFIGS / "ctr_inner_tube.toml")
    ref = LoadSet.polar(f=(0, 0.0075, 11), psi=(0, 2 * np.pi, 31), m=(0, 0.2, 20))
    np.testing.assert_array_equal(cfg.loads.wrenches, ref.wrenches)
    # 31 directions over [0, 2π]: ψ = π/2 is not among them, so max |fy| = f·max|sin ψ_i| < f
    fy_max = 0.0075 * np.abs(np.sin(2 * np.pi * np.arange(31) / 30)).max()
    np.testing.assert_allclose(cfg.loads.max_abs, [0.0075, fy_max, 0.2], rtol=1e-14)


def test_catheter_loads_span_the_stated_ranges():
    cfg = load_config(CONFIGS / "catheter.toml")
    lo, hi = cfg.loads.wrenches.min(axis=0), cfg.loads.wrenches.max(axis=0)
    sin_max = np.abs(np.sin(2 * np.pi * np.arange(31) / 30)).max()
    np.testing.assert_allclose(hi, [0.004, 0.004 * sin_max, 0.25], rtol=1e-12)
    np.testing.assert_allclose(lo, [-0.004, -0.004 * sin_max, -0.25], rtol=1e-12)
    assert len(np.unique(cfg.loads.wrenches[:, 2])) == 10 and not np.any(cfg.loads.wrenches[:, 2] == 0)


BASE = {
    "beam": {"length": 27.0, "EI": 88.0, "curvature": "1/27", "name": "tube"},
    "loads": {"kind": "polar", "f": [0.0, 0.0075, 3], "psi": [0.0, 6.283185307179586, 5], "m": [0.0, 0.2, 3]},
    "prb": {"dof": [3, 4]},
}


def _with(path, value=None, delete=False):
    data = copy.deepcopy(BASE)
    table = data
    for key in path[:-1]:
        table = table.setdefault(key, {})
    if delete:
        del table[path[-1]]
    else:
        table[path[-1]] = value
    return data


def test_minimal_valid_config_and_defaults():
    data = {"beam": {"length": 50, "EI": "17.185*(1 - s/100)"}, "loads": {"kind": "grid", "fy": [0, 0.004, 5]}}
    cfg = parse_config(data, "min.toml")
    assert cfg.dof == [3] and cfg.lengths is None and cfg.solver == "newton"
    assert cfg.mesh.intervals == 16 and cfg.mesh.degree == 5
    np.testing.assert_allclose(cfg.loads.wrenches[:, 1], np.linspace(0, 0.004, 5))
    assert np.all(cfg.loads.wrenches[:, [0, 2]] == 0)  # omitted components are 0
    np.testing.assert_allclose(cfg.beam.EI([0.0, 50.0]), [17.185, 8.5925], rtol=1e-15)


def test_single_numbers_lengths_mesh_and_solver():
    data = _with(("loads", "m"), 0.1)
    data["prb"] = {"dof": 3, "lengths": [10.0, 10.0, 7.0]}
    data["mesh"] = {"intervals": 8, "degree": 4}
    data["solver"] = {"solver": "ipopt"}
    cfg = parse_config(data, "x.toml")
    assert len(cfg.loads) == 15 and np.all(cfg.loads.wrenches[:, 2] == 0.1)
    assert cfg.lengths == [10.0, 10.0, 7.0] and cfg.dof == [3]
    assert (cfg.mesh.intervals, cfg.mesh.degree, cfg.solver) == (8, 4, "ipopt")


def test_constant_expression_in_a_range():
    cfg = parse_config(_with(("loads", "psi"), [0.0, "2*pi", 5]), "x.toml")
    ref = parse_config(BASE, "x.toml")
    np.testing.assert_array_equal(cfg.loads.wrenches, ref.loads.wrenches)


# Each bad config: the change, and words its message must contain (besides the file name).
BAD = [
    ("unknown key", ("beam", "colour"), "red", ["beam.colour", "unknown key", "length, EI"]),
    ("unknown section", ("plot",), {}, ["plot", "unknown key", "beam, loads"]),
    ("missing length", ("beam", "length"), None, ["beam.length", "missing"]),
    ("missing EI", ("beam", "EI"), None, ["beam.EI", "missing"]),
    ("wrong type", ("beam", "length"), "27 mm", ["beam.length", "'27 mm'", "number"]),
    ("count below 1", ("loads", "f"), [0.0, 0.0075, 0], ["loads.f[2]", "0", ">= 1"]),
    ("non-integer count", ("loads", "m"), [0.0, 0.2, 2.5], ["loads.m[2]", "2.5", "integer"]),
    ("unknown name", ("beam", "EI"), "88*foo(s)", ["beam.EI", "foo", "allowed are"]),
    ("unknown variable", ("beam", "EI"), "88 + x", ["beam.EI", "'x'", "allowed are"]),
    ("attribute access", ("beam", "curvature"), "s.__class__", ["beam.curvature", "attribute access"]),
    ("import call", ("beam", "EI"), "__import__('os').system('echo pwned')", ["beam.EI", "not allowed"]),
    ("import statement", ("beam", "EI"), "import os", ["beam.EI", "syntax"]),
    ("lambda", ("beam", "EI"), "(lambda: 1)()", ["beam.EI", "not allowed"]),
    ("bare lambda", ("beam", "EI"), "lambda s: 88", ["beam.EI", "lambda"]),
    ("negative EI", ("beam", "EI"), "88*(1 - s/10)", ["beam.EI", "positive"]),
    ("unknown load kind", ("loads", "kind"), "cartesian", ["loads.kind", "polar", "grid"]),
    ("component of the other kind", ("loads", "fx"), 0.1, ["loads.fx", "f, psi, m"]),
    ("dof zero", ("prb", "dof"), 0, ["prb.dof", ">= 1"]),
    ("dof float", ("prb", "dof"), [3, 4.0], ["prb.dof[1]", "integer"]),
    ("lengths with many dofs", ("prb", "lengths"), [9.0, 9.0, 9.0], ["prb.lengths", "single"]),
    ("unknown solver", ("solver", "solver"), "scipy", ["solver.solver", "newton", "ipopt"]),
    ("range of two", ("loads", "m"), [0.0, 0.2], ["loads.m", "[start, stop, count]"]),
    ("boolean", ("beam", "EI"), True, ["beam.EI", "True"]),
    ("infinite number", ("beam", "length"), math.inf, ["beam.length", "finite"]),
    ("mesh degree", ("mesh", "degree"), 40, ["mesh.degree", "40"]),
]


@pytest.mark.parametrize("label, path, value, words", BAD, ids=[b[0] for b in BAD])
def test_bad_configs_raise_one_line_config_errors(label, path, value, words):
    data = _with(path, value, delete=value is None)
    with pytest.raises(ConfigError) as info:
        parse_config(data, "member.toml")
    msg = str(info.value)
    assert isinstance(info.value, ValueError)
    assert "\n" not in msg
    assert msg.startswith("member.toml: ")
    for word in words:
        assert word in msg, (word, msg)


def test_lengths_must_match_dof_and_sum_to_length():
    data = _with(("prb", "dof"), 3)
    data["prb"]["lengths"] = [9.0, 9.0, 8.0]
    with pytest.raises(ConfigError, match="prb.lengths.*sum"):
        parse_config(data, "x.toml")
    data["prb"]["lengths"] = [13.5, 13.5]
    with pytest.raises(ConfigError, match="prb.lengths"):
        parse_config(data, "x.toml")


def test_expressions_never_run_code(tmp_path):
    target = tmp_path / "pwned"
    for text in (f"__import__('os').system('touch {target}')", f"open('{target}', 'w')",
                 "().__class__.__bases__[0].__subclasses__()", "[c for c in ()]", "s if s else 1"):
        with pytest.raises(ConfigError):
            parse_config(_with(("beam", "EI"), text), "x.toml")
    assert not target.exists()


def test_file_level_errors(tmp_path):
    with pytest.raises(ConfigError, match="nope.toml"):
        load_config(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[beam\nlength = 1\n")
    with pytest.raises(ConfigError, match="bad.toml: invalid TOML") as info:
        load_config(bad)
    assert "\n" not in str(info.value)
    with pytest.raises(ConfigError, match="is a directory"):
        load_config(tmp_path)


def test_toml_file_round_trip(tmp_path):
    path = tmp_path / "tube.toml"
    path.write_text('[beam]\nlength = 27\nEI = "71000*pi*(0.406**4 - 0.203**4)/64"\ncurvature = "1/27"\n'
                    '[loads]\nkind = "grid"\nfx = [-0.001, 0.001, 3]\nm = 0.05\n')
    cfg = load_config(path)
    assert cfg.source == str(path) and cfg.beam.name == "tube"
    np.testing.assert_allclose(cfg.beam.EI(0.0), 71000 * math.pi * (0.406**4 - 0.203**4) / 64, rtol=1e-15)
    assert len(cfg.loads) == 3


SPATIAL = {"member": {"kind": "spatial", "length": 27.0, "EI": 88.0, "GJ": 66.0},
           "loads": {"kind": "grid", "fz": [0.0, 0.001, 2]}}
# [prb], [mesh] and [solver] are read by one reader for both member kinds: the same mistake, the same message.
SHARED = [
    ("prb", {"dof": [3, 3]}, "prb.dof = [3, 3]: must not repeat a DoF"),
    ("prb", {"dof": []}, "prb.dof = []: must be an integer in [1, 200] or a non-empty list of them"),
    ("prb", {"dof": 201}, "prb.dof = 201: must be an integer >= 1 and <= 200"),
    ("prb", {"dof": [3, 4], "lengths": [9.0, 9.0, 9.0]},
     "prb.lengths = [9.0, 9.0, 9.0]: needs a single integer prb.dof (lengths are per DoF)"),
    ("prb", {"dof": 2, "lengths": 27.0}, "prb.lengths = 27.0: must be a list of 2 positive numbers (mm)"),
    ("prb", {"dof": 2, "lengths": [13.5, -1.0]}, "prb.lengths[1] = -1.0: must be a number > 0"),
    ("mesh", {"degree": 10}, "mesh.degree = 10: must be an integer >= 1 and <= 9"),
    ("mesh", {"intervals": 0}, "mesh.intervals = 0: must be an integer >= 1 and <= 100000"),
    ("mesh", {"order": 3}, "mesh.order = 3: unknown key; allowed keys are intervals, degree"),
    ("solver", {"solver": "scipy"}, "solver.solver = 'scipy': must be one of 'newton', 'ipopt'"),
]


@pytest.mark.parametrize("section, value, message", SHARED, ids=[f"{s[0]}-{i}" for i, s in enumerate(SHARED)])
def test_shared_sections_give_the_same_messages_for_planar_and_spatial_configs(section, value, message):
    from prbcas.spatial.config import parse_spatial_config

    for base, parse in ((BASE, parse_config), (SPATIAL, parse_spatial_config)):
        with pytest.raises(ConfigError) as info:
            parse({**copy.deepcopy(base), section: value}, "member.toml")
        assert str(info.value) == f"member.toml: {message}"


def test_a_spatial_config_reads_its_member_loads_and_the_shared_sections(tmp_path):
    from prbcas.spatial.config import load_spatial_config

    path = tmp_path / "rod.toml"
    path.write_text('[member]\nkind = "spatial"\nlength = 27\nEI = [88, 90]\nGJ = 66\n'
                    '[loads]\nkind = "grid"\nfz = [0, 0.001, 3]\nmx = 0.05\n'
                    '[prb]\ndof = 3\nlengths = [9, 9, 9]\n[mesh]\nintervals = 8\ndegree = 4\n'
                    '[solver]\nsolver = "ipopt"\n')
    cfg = load_spatial_config(path)
    assert cfg.source == str(path) and cfg.rod.name == "rod" and cfg.rod.length == 27.0
    assert (cfg.dof, cfg.lengths, cfg.mesh.intervals, cfg.mesh.degree, cfg.solver) == ([3], [9.0] * 3, 8, 4, "ipopt")
    assert len(cfg.loads) == 3
    assert cfg.load_spec == {"kind": "grid", "fx": 0.0, "fy": 0.0, "fz": [0.0, 0.001, 3], "mx": 0.05, "my": 0.0,
                             "mz": 0.0}
    with pytest.raises(ConfigError, match="nope.toml: no such config file"):
        load_spatial_config(tmp_path / "nope.toml")
