"""Shared helpers of the hostile-input tests (``tests/hostile/test_hostile_*.py``, issues 8 and 15).

Hypothesis settings and example counts, the reference config and PRB model, and the ``prbcas``
command run in-process (``_cli``) or as a subprocess (``_run``, optionally under a file-size limit).

The hypothesis runs are derandomised (the same cases every run, so CI cannot flake); set
``PRBCAS_HYPOTHESIS=explore`` for fresh random cases and ten times as many.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

from hypothesis import HealthCheck, settings

from prbcas import PRBModel
from prbcas.cli import main as cli_main

EXPLORE = os.environ.get("PRBCAS_HYPOTHESIS", "") == "explore"


def hsettings(n: int):
    """Hypothesis settings: ``n`` derandomised examples (10·n random ones when exploring)."""
    return settings(
        max_examples=10 * n if EXPLORE else n,
        deadline=None,
        derandomize=not EXPLORE,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
        database=None,
    )


#: Example counts of the property tests (reported in the issue note).
N_EXAMPLES = {
    "unloaded": 20, "mirror": 25, "jacobian": 60, "stiffness": 15, "finite_continuum": 25,
    "finite_chain": 40, "expression_values": 40, "fuzz_parser": 400, "fuzz_beam": 150,
}

S5 = 5.0  # a 5 mm member for the range checks

#: A valid config of the small planar tube: the malformed configs are edits of it.
GOOD_CONFIG = """\
[beam]
length = 27.0
EI = 88.78
curvature = "1/27"
[loads]
kind = "polar"
f = [0.0, 0.0075, 3]
psi = [0.0, "2*pi", 5]
m = [0.0, 0.2, 2]
[prb]
dof = [1, 3]
"""

#: GOOD_CONFIG with fewer loads (2·3·2 = 12), for the tests that run a fit.
SMALL_CONFIG = GOOD_CONFIG.replace("f = [0.0, 0.0075, 3]", "f = [0.0, 0.0075, 2]").replace(
    'psi = [0.0, "2*pi", 5]', 'psi = [0.0, "2*pi", 3]')
MODEL3 = PRBModel([9.0, 9.0, 9.0], [20.0, 10.0, 10.0], [0.1, 0.2, 0.3], 0.05)


def _prbcas_command() -> list[str]:
    """The installed ``prbcas`` console script, else ``python -m prbcas.cli``."""
    exe = Path(sys.executable).with_name("prbcas")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "prbcas.cli"]


def _limited(kib: int):
    """preexec_fn: a file-size limit of ``kib`` KiB for the child (``ulimit -f``)."""
    def set_limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (kib * 1024, kib * 1024))
    return set_limit


def _run(args, cwd, kib: int | None = None):
    """``prbcas args`` in a subprocess working in ``cwd`` (a test's tmp_path, never the checkout),
    under a file-size limit of ``kib`` KiB if given."""
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run(_prbcas_command() + [str(a) for a in args], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=120, preexec_fn=None if kib is None else _limited(kib))


def _write_config(path: Path, text: str) -> Path:
    """Write a config file; the text ``"\\udcff"`` stands for a file that is not UTF-8."""
    if text == "\udcff":
        path.write_bytes(b"\xff\xfe[beam]\n")
    else:
        path.write_text(text, encoding="utf-8")
    return path


def _cli(argv, capsys):
    """In-process ``prbcas``: (exit code, stdout, the lines of stderr)."""
    code = cli_main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err.strip().splitlines()


def _one_error_line(lines, fragment=""):
    """The command's stderr is one ``prbcas:`` line containing ``fragment``, with no traceback."""
    assert len(lines) == 1 and lines[0].startswith("prbcas:"), lines
    assert fragment in lines[0], lines[0]
    assert "Traceback" not in lines[0]
