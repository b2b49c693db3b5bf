"""Input files, round three (items 9, 11 and 13): every file a command reads is opened once, as a
regular file, size-capped; a CSV with a UTF-8 byte-order mark is read and an endless cell refused in
one line; a spatial model file is parsed as strictly as a planar one, with the same DoF bound.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from hostile_support import GOOD_CONFIG, _cli, _one_error_line, _write_config

from prbcas.core.limits import MAX_DOF
from prbcas.io.export import read_model
from prbcas.io.files import read_regular_file
from prbcas.spatial.chain import SpatialPRBModel
from prbcas.spatial.export import read_spatial_model, spatial_model_document

pytestmark = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs (POSIX)")

#: Each library reader of an input file, called on ``sys.argv[1]`` in a child process.
_READERS = """
import sys
from prbcas.io.config import load_config
from prbcas.io.export import read_model
from prbcas.spatial.config import load_spatial_config
from prbcas.spatial.export import read_spatial_model
from prbcas.cli.estimate import read_csv_columns
for name, read in [("config", load_config), ("spatial config", load_spatial_config), ("model", read_model),
                   ("spatial model", read_spatial_model),
                   ("csv", lambda p: read_csv_columns(p, ({"x", "y"},), "points"))]:
    try:
        read(sys.argv[1])
        print(name, "ACCEPTED")
    except ValueError as exc:
        print(name, "|", exc)
"""


def _readers_on(path, cwd) -> list[str]:
    """What each reader says of ``path``, run in a child that must finish within 60 s (no hang)."""
    done = subprocess.run([sys.executable, "-c", _READERS, str(path)], capture_output=True, text=True, cwd=cwd,
                          timeout=60, env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)))
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout.strip().splitlines()


# -- item 9: FIFOs and endless files -------------------------------------------------------------------------
def test_every_reader_refuses_a_fifo_without_waiting(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    lines = _readers_on(fifo, tmp_path)
    assert len(lines) == 5, lines
    for line in lines:
        assert "FIFO" in line and str(fifo) in line, line


def test_every_reader_refuses_an_endless_device(tmp_path):
    lines = _readers_on("/dev/zero", tmp_path)
    assert len(lines) == 5, lines
    for line in lines:
        assert "/dev/zero: is a device" in line, line


def test_read_regular_file_caps_the_size_and_reads_the_file_opened(tmp_path):
    path = tmp_path / "f.toml"
    path.write_bytes(b"x" * 1001)
    assert read_regular_file(path, 1001) == b"x" * 1001
    with pytest.raises(ValueError, match="larger than 1000 bytes"):
        read_regular_file(path, 1000)


def test_spatial_model_files_have_the_size_cap(tmp_path):
    path = tmp_path / "m.json"
    path.write_bytes(b'{"kind": "spatial-prb", "note": "' + b" " * (17 * 2**20) + b'"}')
    with pytest.raises(ValueError, match="larger than"):
        read_spatial_model(path)


def test_estimate_refuses_a_fifo_of_points_in_one_line(tmp_path, capsys):
    config = _write_config(tmp_path / "c.toml", GOOD_CONFIG)
    fifo = tmp_path / "points.csv"
    os.mkfifo(fifo)
    code, out, err = _cli(["estimate", config, "--points", fifo], capsys)
    assert code == 2 and out == ""
    _one_error_line(err, "is a FIFO (named pipe); the points file must be a regular file")


# -- item 13: the CSV reader -----------------------------------------------------------------------------------
def test_a_csv_with_a_byte_order_mark_is_read(tmp_path):
    from prbcas.cli.estimate import read_csv_columns

    path = tmp_path / "p.csv"
    path.write_bytes("x,y\n1.5,2\n3,4e-1\n".encode("utf-8-sig"))
    assert read_csv_columns(path, ({"x", "y"},), "points") == {"x": [1.5, 3.0], "y": [2.0, 0.4]}


@pytest.mark.parametrize("cell", ["9" * 200_000, '"' + "1" * 200_000 + '"'], ids=["bare", "quoted"])
def test_an_endless_csv_cell_is_one_line(tmp_path, capsys, cell):
    config = _write_config(tmp_path / "c.toml", GOOD_CONFIG)
    path = tmp_path / "p.csv"
    path.write_text(f"x,y\n1,2\n3,{cell}\n")
    code, out, err = _cli(["estimate", config, "--points", path], capsys)
    assert code == 2 and out == ""
    _one_error_line(err, "line 3: not valid CSV: field larger than field limit")


# -- item 11: spatial model files parsed strictly --------------------------------------------------------------
_SPATIAL = SpatialPRBModel([10.0, 20.0], np.full((2, 3), 5.0), np.zeros((2, 3)), [0.0, 0.0, 0.1])


def _spatial_doc(**changes):
    doc = spatial_model_document(_SPATIAL, config="x.toml")
    doc.update(changes)
    return doc


SPATIAL_CASES = [
    ("lengths strings", {"lengths": ["10", "20"]}, "lengths[0] must be a number, got '10'"),
    ("stiffness booleans", {"stiffness": [[True, 5, 5], [5, 5, 5]]}, "stiffness[0][0] must be a number, got True"),
    ("phi0 nested", {"phi0": [[[0], 0, 0], [0, 0, 0]]}, "phi0[0][0] must be a number, got [0]"),
    ("lengths nested", {"lengths": [[10, 20]]}, "lengths[0] must be a number"),
    ("stiffness flat", {"stiffness": [5.0, 5.0]}, "stiffness[0] must be a list of 3 numbers, got 5.0"),
    ("tip_offset a string", {"tip_offset": "0 0 0"}, "tip_offset must be a list of 3 numbers"),
    ("tip_offset a bool", {"tip_offset": [0, False, 0]}, "tip_offset[0][1] must be a number, got False"),
    ("unknown key", {"stifness": 1}, "unknown key 'stifness' (did you mean 'stiffness'?)"),
    ("subnormal stiffness", {"stiffness": [[1e-320, 5, 5], [5, 5, 5]]}, "stiffness must lie in [1e-100, 1e+100]"),
    ("stiffness ratio", {"stiffness": [[1e-3, 5, 5], [5, 5, 1e8]]}, "stiffness spans a ratio max/min = 1e+11"),
    ("info a list", {"info": [1]}, "info must be a mapping"),
    ("300 joints", {"lengths": [0.1] * 300, "stiffness": [[1.0] * 3] * 300, "phi0": [[0.0] * 3] * 300},
     f"lengths has 300 entries; a model has at most {MAX_DOF} joints"),
    ("phi0 short", {"phi0": [[0, 0, 0]]}, "phi0 has 1 entries, expected 2 (one per joint)"),
]


@pytest.mark.parametrize("changes, fragment", [c[1:] for c in SPATIAL_CASES], ids=[c[0] for c in SPATIAL_CASES])
@pytest.mark.parametrize("reader", [read_spatial_model, read_model], ids=["read_spatial_model", "read_model"])
def test_spatial_model_files_are_parsed_strictly(tmp_path, changes, fragment, reader):
    path = tmp_path / "m.json"
    path.write_text(json.dumps(_spatial_doc(**changes)))
    with pytest.raises(ValueError) as info:
        reader(path)
    message = str(info.value)
    assert fragment in message and str(path) in message and "\n" not in message, message


def test_a_written_spatial_model_file_reads_back_exactly(tmp_path):
    path = tmp_path / "m.json"
    path.write_text(json.dumps(_spatial_doc()))
    again = read_spatial_model(path)
    assert np.array_equal(again.lengths, _SPATIAL.lengths) and np.array_equal(again.stiffness, _SPATIAL.stiffness)
    assert np.array_equal(again.tip_offset, _SPATIAL.tip_offset)


def test_export_refuses_a_300_joint_spatial_model_at_once(tmp_path, capsys):
    path = tmp_path / "m.json"
    n = 300
    path.write_text(json.dumps(_spatial_doc(lengths=[0.1] * n, stiffness=[[1.0] * 3] * n, phi0=[[0.0] * 3] * n)))
    code, out, err = _cli(["export", path, "--out", tmp_path / "out"], capsys)
    assert code == 2 and out == "" and not (tmp_path / "out").exists()
    _one_error_line(err, "at most 200 joints")
