"""Output folders, round three (item 1): an export replaces the whole set of files it owns, and two
processes never commit into one folder at once (an exclusive lock on the folder during the swap).
"""

from __future__ import annotations

import errno
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from hostile_support import MODEL3, _cli

from prbcas import PRBModel
from prbcas.io import files
from prbcas.io.export import export_file_set, write_model
from prbcas.spatial.chain import SpatialPRBModel
from prbcas.spatial.export import write_spatial_model

MODEL10 = PRBModel([2.7] * 10, [40.0] * 10, [0.01] * 10, 0.0)
CASADI10 = {"prb_fk.casadi", "prb_jacobian.casadi", "prb_equilibrium_residual.casadi",
            "prb_cartesian_stiffness.casadi", "prb_model.c", "prb_model.h"}


def _visible(folder):
    return {p.name for p in folder.iterdir() if not p.name.startswith(".")}


def test_a_default_export_removes_the_robot_files_of_an_earlier_format_all(tmp_path, capsys):
    m3, m10, out = tmp_path / "m3.json", tmp_path / "m10.json", tmp_path / "out"
    write_model(MODEL3, m3)
    write_model(MODEL10, m10)
    assert _cli(["export", m3, "--out", out, "--format", "all"], capsys)[0] == 0
    assert {"prb_model.xml", "prb_model.urdf", "prb_model.json"} <= _visible(out)
    assert _cli(["export", m10, "--out", out], capsys)[0] == 0
    assert _visible(out) == CASADI10
    assert " *   dof        = 10\n" in (out / "prb_model.c").read_text()


@pytest.mark.parametrize("fmt, left, file, joint", [("mjcf", {"prb_model.xml"}, "prb_model.xml", "<joint"),
                                                   ("urdf", {"prb_model.urdf", "prb_model.json"}, "prb_model.urdf",
                                                    'type="revolute"')])
def test_a_robot_only_export_removes_an_earlier_export_of_another_model(tmp_path, capsys, fmt, left, file, joint):
    m3, m10, out = tmp_path / "m3.json", tmp_path / "m10.json", tmp_path / "out"
    write_model(MODEL3, m3)
    write_model(MODEL10, m10)
    assert _cli(["export", m10, "--out", out, "--format", "all"], capsys)[0] == 0
    assert _cli(["export", m3, "--out", out, "--format", fmt], capsys)[0] == 0
    assert _visible(out) == left  # no 10-DoF C code or other format beside the 3-DoF file
    assert (out / file).read_text().count(joint) == 3  # the 3-DoF model's


def test_a_planar_export_removes_an_earlier_spatial_export(tmp_path, capsys):
    spatial, planar, out = tmp_path / "s.json", tmp_path / "p.json", tmp_path / "out"
    write_spatial_model(SpatialPRBModel([10.0, 20.0], np.full((2, 3), 5.0), np.zeros((2, 3))), spatial)
    write_model(MODEL10, planar)
    assert _cli(["export", spatial, "--out", out], capsys)[0] == 0
    assert any(n.startswith("sprb_") for n in _visible(out))
    assert _cli(["export", planar, "--out", out], capsys)[0] == 0
    assert _visible(out) == CASADI10


def test_files_the_export_does_not_own_are_kept(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "prb_model.json").write_text("my own model")  # no prb_model.urdf beside it: not an export's copy
    (out / "notes.txt").write_text("mine")
    write_model(MODEL10, tmp_path / "m.json")
    assert _cli(["export", tmp_path / "m.json", "--out", out], capsys)[0] == 0
    assert _visible(out) == CASADI10 | {"prb_model.json", "notes.txt"}
    assert (out / "prb_model.json").read_text() == "my own model"
    assert set(export_file_set()) >= CASADI10 | {"prb_model.xml", "prb_model.urdf", "sprb_fk.casadi"}


_CHILD = """
import sys
from prbcas.io.files import commit_files
commit_files(sys.argv[1], {"a.json": b"child"})
"""


def test_a_commit_waits_for_another_process_committing_into_the_folder(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    with files.folder_lock(out):
        child = subprocess.Popen([sys.executable, "-c", _CHILD, str(out)], env=env, cwd=tmp_path)
        try:
            time.sleep(3.0)  # the child imports prbcas and stages its file, then waits for the lock
            assert child.poll() is None and not (out / "a.json").exists()
        except BaseException:
            child.kill()
            raise
    assert child.wait(timeout=60) == 0
    assert (out / "a.json").read_bytes() == b"child"


def test_a_commit_gives_up_after_the_lock_timeout_and_writes_nothing(tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.json").write_bytes(b"old")
    monkeypatch.setattr(files, "LOCK_TIMEOUT", 0.2)
    with files.folder_lock(out):  # a second open file description: flock conflicts within one process too
        with pytest.raises(OSError) as info:
            files.commit_files(out, {"a.json": b"new", "b.json": b"new"})
    assert info.value.errno == errno.EBUSY and "another prbcas command" in str(info.value)
    assert (out / "a.json").read_bytes() == b"old" and sorted(p.name for p in out.iterdir()) == ["a.json"]
