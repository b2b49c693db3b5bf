"""The ``prbcas`` command, run as a subprocess (and in-process where a failure must be injected)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from small_configs import SMALL

import prbcas
from prbcas import PRBModel, cli, fit_prb, solve_beam, solve_beams
from prbcas.io.config import load_config
from prbcas.planar.metrics import ERROR_KEYS


def run(*args, cwd=None):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-m", "prbcas.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=120)


@pytest.fixture
def small(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    return path


def assert_one_line_error(proc, *words):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr and lines[0].startswith("prbcas: error: ")
    for word in words:
        assert word in lines[0], (word, lines[0])


def test_solve_prints_json_matching_the_library(small):
    proc = run("solve", small, "--wrench", "0.005", "-0.002", "0.1")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert {"tip", "success", "status", "iterations", "solver"} <= set(out)
    assert out["success"] is True and out["solver"] in ("newton", "ipopt", "continuation")
    cfg = load_config(small)
    ref = solve_beam(cfg.beam, [0.005, -0.002, 0.1], mesh=cfg.mesh)
    np.testing.assert_allclose(out["tip"], ref.tip, rtol=0, atol=1e-12)
    proc = run("solve", small, "--wrench", "0.005", "-0.002", "0.1", "--solver", "ipopt")
    assert proc.returncode == 0 and json.loads(proc.stdout)["solver"] == "ipopt"
    np.testing.assert_allclose(json.loads(proc.stdout)["tip"], ref.tip, rtol=0, atol=1e-9)


def test_fit_writes_models_and_is_byte_identical(small, tmp_path):
    out = tmp_path / "models"
    proc = run("fit", small, "--out", out)
    assert proc.returncode == 0, proc.stderr
    files = sorted(p.name for p in out.iterdir())
    assert files == ["prb_n3.json", "prb_n4.json"]
    table = proc.stdout.splitlines()
    assert any(line.split()[:1] == ["3"] for line in table) and any(line.split()[:1] == ["4"] for line in table)
    assert "\r" not in proc.stderr  # no progress bar when stderr is not a terminal

    cfg = load_config(small)
    sol = solve_beams(cfg.beam, cfg.loads, mesh=cfg.mesh)
    refs = fit_prb(cfg.beam, dof=[3, 4], solution=sol)
    for n, ref in zip((3, 4), refs):
        data = json.loads((out / f"prb_n{n}.json").read_text())
        for key in ("dof", "lengths", "stiffness", "phi0", "tip_offset", "errors", "units"):
            assert key in data, key
        assert set(data["errors"]) == set(ERROR_KEYS)
        assert data["dof"] == n and data["counts"]["n_loads"] == 45 and data["counts"]["n_failed_continuum"] == 0
        assert data["versions"]["casadi"] == ca.__version__
        model = PRBModel.from_dict(data)
        np.testing.assert_allclose(model.stiffness, ref.stiffness, rtol=1e-12)
        np.testing.assert_allclose(model.phi0, ref.phi0, rtol=0, atol=1e-14)
        errs = prbcas.evaluate(model, cfg.beam, solution=sol)
        for key in ERROR_KEYS:
            np.testing.assert_allclose(data["errors"][key], errs[key], rtol=1e-10)
        # the JSON model evaluates exactly as a model built from the same numbers
        phi = model.phi0 + 0.1
        assert np.array_equal(model.tip(phi), PRBModel(data["lengths"], data["stiffness"], data["phi0"],
                                                       data["tip_offset"]).tip(phi))

    first = {p.name: p.read_bytes() for p in out.iterdir()}
    proc = run("fit", small, "--out", out, "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert {p.name: p.read_bytes() for p in out.iterdir()} == first
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary files left


def test_fit_dof_override_then_export_end_to_end(small, tmp_path):
    out = tmp_path / "m"
    proc = run("fit", small, "--dof", "5", "--out", out, "-q")
    assert proc.returncode == 0, proc.stderr
    assert [p.name for p in out.iterdir()] == ["prb_n5.json"]
    model = PRBModel.from_dict(json.loads((out / "prb_n5.json").read_text()))
    proc = run("export", out / "prb_n5.json", "--out", tmp_path / "c", "-q")
    assert proc.returncode == 0, proc.stderr
    J = ca.Function.load(str(tmp_path / "c" / "prb_jacobian.casadi"))
    fk = ca.Function.load(str(tmp_path / "c" / "prb_fk.casadi"))
    phi = model.phi0 + np.linspace(-0.2, 0.3, 5)
    np.testing.assert_allclose(np.asarray(J(phi)), model.jacobian(phi), rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(fk(phi)).ravel(), model.tip(phi), rtol=0, atol=1e-12)


def test_fit_checks_the_output_directory_before_solving(small, tmp_path):
    blocker = tmp_path / "afile"
    blocker.write_text("")
    proc = run("fit", small, "--out", blocker / "sub")
    assert_one_line_error(proc, "not writable")
    assert "solving" not in proc.stderr
    proc = run("fit", small, "--out", blocker)
    assert_one_line_error(proc, "not a directory")


BAD_EDITS = [
    ("unknown key", ("[beam]\n", "[beam]\ncolour = 1\n"), ["beam.colour", "unknown key"]),
    ("missing length", ("length = 27.0\n", ""), ["beam.length", "missing"]),
    ("wrong type", ("length = 27.0", 'length = "long"'), ["beam.length", "number"]),
    ("count below 1", ("m = [0.0, 0.2, 3]", "m = [0.0, 0.2, 0]"), ["loads.m[2]", ">= 1"]),
    ("unknown name", ('curvature = "1/27"', 'curvature = "1/radius"'), ["beam.curvature", "radius"]),
    ("attribute access", ('curvature = "1/27"', 'curvature = "s.real"'), ["beam.curvature", "attribute"]),
    ("import", ('curvature = "1/27"', "curvature = \"__import__('os').getcwd()\""), ["beam.curvature", "not allowed"]),
    ("lambda", ('curvature = "1/27"', 'curvature = "lambda s: 1/27"'), ["beam.curvature", "lambda"]),
    ("bad TOML", ("[loads]", "[loads"), ["small.toml", "TOML"]),
]


@pytest.mark.parametrize("label, edit, words", BAD_EDITS, ids=[b[0] for b in BAD_EDITS])
def test_config_errors_exit_2_with_one_line(tmp_path, label, edit, words):
    old, new = edit
    assert old in SMALL
    path = tmp_path / "small.toml"
    path.write_text(SMALL.replace(old, new, 1))
    for command in (("fit", path, "--out", tmp_path / "o"), ("solve", path, "--wrench", "0", "0", "0")):
        proc = run(*command)
        assert_one_line_error(proc, "small.toml", *words)
    assert not (tmp_path / "o").exists() or not list((tmp_path / "o").iterdir())


@pytest.mark.parametrize("args, words", [
    (("solve", "CONFIG"), ["--wrench"]),
    (("solve", "CONFIG", "--wrench", "1", "x", "0"), ["number"]),
    (("fit", "CONFIG", "--dof", "0"), ["--dof", ">= 1"]),
    (("frobnicate",), ["invalid choice"]),
    (("reproduce", "nonsense"), ["invalid choice"]),
    (("fit", "missing.toml"), ["missing.toml"]),
])
def test_usage_errors_exit_2_with_one_line(small, args, words):
    args = [small if a == "CONFIG" else a for a in args]
    assert_one_line_error(run(*args), *words)


def test_no_command_is_a_usage_error():
    assert_one_line_error(run(), "required")


# -- in-process: injected solver failure, and reproduce with a fake studies folder -------------------
def test_fit_exits_1_on_solver_failure_after_writing(small, tmp_path, monkeypatch, capsys):
    real = cli.solve_beams

    def failing(beam, loads, **kw):
        sol = real(beam, loads, **kw)
        sol.success[[0, 7]] = False
        sol.Z[[0, 7]] = np.nan
        sol.status[0] = sol.status[7] = "injected failure"
        return sol

    monkeypatch.setattr(cli, "solve_beams", failing)
    code = cli.main(["fit", str(small), "--out", str(tmp_path / "o"), "-q"])
    err = capsys.readouterr().err
    assert code == 1
    assert "2 of 45" in err
    data = json.loads((tmp_path / "o" / "prb_n3.json").read_text())
    assert data["counts"]["n_failed_continuum"] == 2 and data["info"]["n_loads"] == 43


def test_solve_exits_1_when_the_solve_fails(small, monkeypatch, capsys):
    real = cli.solve_beam

    def failing(*a, **kw):
        sol = real(*a, **kw)
        sol.success, sol.status = False, "injected failure"
        return sol

    monkeypatch.setattr(cli, "solve_beam", failing)
    assert cli.main(["solve", str(small), "--wrench", "0", "0", "0.01"]) == 1
    captured = capsys.readouterr()
    assert json.loads(captured.out)["success"] is False and "injected failure" in captured.err


FAKE_STUDY = """
from pathlib import Path
def main(quick: bool = False, progress: bool = True):
    Path(__file__).with_suffix(".ran").write_text(f"quick={quick} progress={progress}")
"""


def test_reproduce_runs_the_study_scripts(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cli, "studies_dir", lambda: tmp_path)
    for script in cli.STUDIES.values():
        (tmp_path / script).write_text(FAKE_STUDY)
    assert cli.main(["reproduce", "ctr", "--quick", "-q"]) == 0
    assert (tmp_path / "v_b_ctr.ran").read_text() == "quick=True progress=False"
    assert not (tmp_path / "v_a_catheter.ran").exists()
    assert cli.main(["reproduce", "-q"]) == 0  # default: all
    assert all((tmp_path / s).with_suffix(".ran").read_text() == "quick=False progress=False"
               for s in cli.STUDIES.values())


def test_reproduce_reports_a_missing_studies_folder_or_script(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cli, "studies_dir", lambda: tmp_path / "nowhere")
    assert cli.main(["reproduce", "catheter"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no studies folder" in err[0]
    monkeypatch.setattr(cli, "studies_dir", lambda: tmp_path)
    (tmp_path / "v_a_catheter.py").write_text(FAKE_STUDY)
    assert cli.main(["reproduce", "all"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "v_b_ctr.py" in err[0] and "missing" in err[0]
    assert not (tmp_path / "v_a_catheter.ran").exists()  # nothing runs when a script is missing
    (tmp_path / "v_a_catheter.py").write_text("x = 1\n")
    assert cli.main(["reproduce", "catheter"]) == 2
    assert "main(" in capsys.readouterr().err


def test_studies_dir_is_next_to_the_package():
    assert cli.studies_dir() == Path(prbcas.__file__).resolve().parent.parent / "studies"


def test_help_and_version():
    proc = run("--help")
    assert proc.returncode == 0 and "reproduce" in proc.stdout and "export" in proc.stdout
    proc = run("--version")
    assert proc.returncode == 0 and ca.__version__ in proc.stdout


def test_reproduce_goes_on_after_a_crashing_study_and_exits_1(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cli, "studies_dir", lambda: tmp_path)
    for script in cli.STUDIES.values():
        (tmp_path / script).write_text(FAKE_STUDY)
    (tmp_path / "v_b_ctr.py").write_text("def main(quick=False, progress=True):\n    raise KeyError(10)\n")
    assert cli.main(["reproduce", "all", "-q"]) == 1
    err = capsys.readouterr().err
    assert "study ctr (v_b_ctr.py) failed: KeyError" in err and f"1 of {len(cli.STUDIES)} studies failed: ctr" in err
    assert (tmp_path / "v_e_variable_length.ran").exists()  # the later studies still ran


def test_fit_with_config_lengths(small, tmp_path, capsys):
    path = tmp_path / "lengths.toml"
    path.write_text(SMALL.replace("dof = [3, 4]", "dof = 3\nlengths = [12.0, 9.0, 6.0]"))
    assert cli.main(["fit", str(path), "--out", str(tmp_path / "o"), "-q"]) == 0
    data = json.loads((tmp_path / "o" / "prb_n3.json").read_text())
    assert data["lengths"] == [12.0, 9.0, 6.0]
    capsys.readouterr()
    assert cli.main(["fit", str(path), "--dof", "4", "--out", str(tmp_path / "o"), "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "prb.lengths" in err[0]
