"""Command lines and exit codes of ``prbcas`` (issues 8 and 15, causes 5 and 12): bad command lines
exit 2 in one line before any solve or folder; failed solves exit 1 with what could be written
and their status; negative numbers in exponent notation are values.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hostile_support import GOOD_CONFIG, SMALL_CONFIG, _cli, _one_error_line, _write_config

from prbcas import solve_beam, solve_beams
from prbcas.core.limits import MAX_DOF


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
