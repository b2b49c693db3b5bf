"""Interrupts (issue 15, cause 4): SIGINT in any phase of ``prbcas fit`` exits 130 with one line and
nothing half-written, in-process and to the running command.
"""

from __future__ import annotations

import os
import signal
import subprocess

import pytest
from hostile_support import GOOD_CONFIG, SMALL_CONFIG, _cli, _one_error_line, _prbcas_command, _write_config

from prbcas import solve_beams
from prbcas.io import files as files_io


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
                            stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=tmp_path,
                            env=dict(os.environ, OMP_NUM_THREADS="1"))
    line = proc.stderr.readline()  # "prbcas: solving N loads ...": the solve starts now
    assert "solving" in line, line
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    _one_error_line(err.strip().splitlines(), "interrupted")
    assert not (tmp_path / "out").exists()
