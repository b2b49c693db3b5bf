"""SIGTERM and SIGHUP (round three, item 14) are treated like Ctrl-C: the command stops in one line
with exit code 128 + the signal's number, the staging folder of an export under way is removed and
nothing is written.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest
from hostile_support import GOOD_CONFIG, _one_error_line, _prbcas_command, _write_config

from prbcas.io.export import write_model
from prbcas.planar.chain.model import PRBModel

pytestmark = pytest.mark.skipif(not hasattr(signal, "SIGHUP"), reason="POSIX signals")

#: ``prbcas export`` in a child whose first staged file write is hit by the signal ``sys.argv[1]``.
_EXPORT_HIT_BY = """
import signal, sys
from prbcas import cli
from prbcas.io import files

real, hit = files._write_and_sync, []
def write_then_signal(path, data):
    real(path, data)
    if not hit:
        hit.append(1)
        signal.raise_signal(getattr(signal, sys.argv[1]))
files._write_and_sync = write_then_signal
sys.exit(cli.main(["export", sys.argv[2], "--out", sys.argv[3], "--format", "all"]))
"""


@pytest.mark.parametrize("name", ["SIGTERM", "SIGHUP", "SIGINT"])
def test_a_signal_during_an_export_leaves_no_staging_folder(tmp_path, name):
    model = tmp_path / "m.json"
    write_model(PRBModel([9.0, 9.0, 9.0], [20.0, 10.0, 10.0], [0.1, 0.2, 0.3], 0.05), model)
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("before")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    done = subprocess.run([sys.executable, "-c", _EXPORT_HIT_BY, name, str(model), str(out)], capture_output=True,
                          text=True, cwd=tmp_path, timeout=120, env=env)
    signum = getattr(signal, name)
    assert done.returncode == (130 if name == "SIGINT" else 128 + signum), (done.returncode, done.stderr)
    _one_error_line(done.stderr.strip().splitlines(), "interrupted")
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]  # no staging folder, no export file


@pytest.mark.parametrize("name", ["SIGTERM", "SIGHUP"])
def test_a_signal_to_the_running_fit_exits_in_one_line_with_nothing_written(tmp_path, name):
    cfg = _write_config(tmp_path / "long.toml", GOOD_CONFIG.replace("f = [0.0, 0.0075, 3]", "f = [0.0, 0.0075, 400]"))
    proc = subprocess.Popen(_prbcas_command() + ["fit", str(cfg), "--out", str(tmp_path / "out")],
                            stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=tmp_path,
                            env=dict(os.environ, OMP_NUM_THREADS="1"))
    line = proc.stderr.readline()  # "prbcas: solving N loads ...": the solve starts now
    assert "solving" in line, line
    proc.send_signal(getattr(signal, name))
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + getattr(signal, name), err
    _one_error_line(err.strip().splitlines(), f"interrupted by {name}; nothing was written")
    assert not (tmp_path / "out").exists()
