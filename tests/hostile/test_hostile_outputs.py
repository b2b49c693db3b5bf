"""Outputs (issue 8, part 4; issue 15, causes 1 and 3): byte-identical JSON on repeated runs, and a
failed or refused write (file-size limit, full disk, unusable paths, truncated CasADi files, an
interrupted swap) leaves the previous complete files and nothing half-written.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import casadi as ca
import pytest
from hostile_support import GOOD_CONFIG, MODEL3, SMALL_CONFIG, _cli, _one_error_line, _run, _write_config

from prbcas import PRBModel
from prbcas.io import export as export_io
from prbcas.io import files as files_io
from prbcas.io.export import export_model


def _snapshot(folder: Path) -> dict:
    """Every entry of ``folder`` (hidden ones too) with its bytes: what 'unchanged' is compared on."""
    return {p.name: (p.read_bytes() if p.is_file() else "dir") for p in sorted(folder.iterdir())}


def test_same_config_gives_byte_identical_json(tmp_path):
    """Two runs of ``prbcas fit`` (separate processes) and of ``prbcas solve`` give identical bytes."""
    cfg = _write_config(tmp_path / "ctr.toml", GOOD_CONFIG)
    outs = []
    for run in ("a", "b"):
        r = _run(["fit", cfg, "--out", tmp_path / run, "-q"], cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        outs.append(_snapshot(tmp_path / run))
    assert sorted(outs[0]) == ["prb_n1.json", "prb_n3.json"]
    assert outs[0] == outs[1]
    for text in outs[0].values():
        doc = json.loads(text)  # strict JSON, no NaN
        assert doc["counts"]["n_failed_continuum"] == 0 and doc["errors"]["e_x"] >= 0
    solves = [_run(["solve", cfg, "--wrench", "0.001", "-0.002", "0.05"], cwd=tmp_path).stdout
              for _ in range(2)]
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


# -- cause 1: a failed export never replaces good files ---------------------------------------------
def test_export_under_a_file_size_limit_leaves_the_complete_export_untouched(tmp_path):
    """Issue: `ulimit -f 8; prbcas export` shrank prb_cartesian_stiffness.casadi from 12932 to 8192 bytes."""
    model_file = export_io.write_model(MODEL3, tmp_path / "prb_n3.json")
    gen = tmp_path / "gen"
    export_model(MODEL3, gen)
    before = _snapshot(gen)
    assert max(len(v) for v in before.values()) > 8 * 1024  # the limit bites on a real file
    r = _run(["export", model_file, "--out", gen], cwd=tmp_path, kib=8)
    assert r.returncode == 3, (r.stdout, r.stderr)
    _one_error_line(r.stderr.strip().splitlines(), "nothing was written")
    assert _snapshot(gen) == before  # byte for byte, and no staging folder left
    # ulimit -f 4 into an empty folder: nothing at all (it used to leave three truncated .casadi files)
    r = _run(["export", model_file, "--out", tmp_path / "gen4"], cwd=tmp_path, kib=4)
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


# -- cause 3: write errors are one line and leave nothing half-done -----------------------------------
def test_fit_under_a_file_size_limit_exits_3_in_one_line_and_keeps_old_files(tmp_path):
    """Issue: `ulimit -f 1; prbcas fit` kept the old files but printed a traceback."""
    cfg = _write_config(tmp_path / "ctr.toml", SMALL_CONFIG)
    out = tmp_path / "out"
    out.mkdir()
    (out / "prb_n1.json").write_text("old 1\n")
    (out / "prb_n3.json").write_text("old 3\n")
    r = _run(["fit", cfg, "--out", out, "-q"], cwd=tmp_path, kib=1)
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
