"""Malformed config files through the ``prbcas`` command (issue 8, part 3; issue 15, causes 6-8
and 11): exit 2, one line, no traceback, and nothing written.
"""

from __future__ import annotations

import pytest
from hostile_support import GOOD_CONFIG, SMALL_CONFIG, _cli, _one_error_line, _run, _write_config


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


@pytest.mark.parametrize("mesh_toml, fragment", [
    ("degree = 10", "mesh.degree = 10"), ("degree = 11", "mesh.degree = 11"), ("degree = 12", "mesh.degree = 12"),
    ("intervals = 30000\ndegree = 5", "needs about"), ("intervals = 100000\ndegree = 9", "needs about"),
], ids=["10", "11", "12", "30000x5", "100000x9"])
def test_mesh_limits_in_a_config_exit_2_at_once(tmp_path, capsys, mesh_toml, fragment):
    cfg = _write_config(tmp_path / "m.toml", SMALL_CONFIG + "[mesh]\n" + mesh_toml + "\n")
    code, _, err = _cli(["fit", cfg, "--out", tmp_path / "out", "-q"], capsys)
    assert code == 2
    _one_error_line(err, fragment)


def test_large_curvature_in_a_config_names_the_key(tmp_path, capsys):
    cfg = _write_config(tmp_path / "k.toml", SMALL_CONFIG.replace('curvature = "1/27"', "curvature = 1e5"))
    code, _, err = _cli(["fit", cfg, "--out", tmp_path / "out", "-q"], capsys)
    assert code == 2
    _one_error_line(err, "beam.curvature = 100000.0")


def test_a_bad_profile_through_the_command_exits_2(tmp_path, capsys):
    cfg = _write_config(tmp_path / "c.toml", SMALL_CONFIG.replace('curvature = "1/27"', 'curvature = "tan(1e10*s)"'))
    code, _, err = _cli(["fit", cfg, "--out", tmp_path / "out", "-q"], capsys)
    assert code == 2
    _one_error_line(err, "beam.curvature")
    assert not (tmp_path / "out").exists()
