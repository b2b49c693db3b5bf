"""What the subcommands of :mod:`prbcas.cli` share.

Exit codes and the two exceptions :func:`prbcas.cli.main` maps to them, the argument parser with
one-line errors and its argument types, the ``--quiet`` switch (notes and progress bars on stderr),
the member kind of an input file (planar or spatial), and the all-or-nothing write of the output
folder.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import tomllib

from ..core.limits import MAX_DOF, MAX_MODEL_FILE_BYTES
from ..io.config_reader import MAX_CONFIG_BYTES
from ..io.files import commit_files, read_regular_file
from ..spatial.config import is_spatial

#: Success; a solver failed (after writing what could be written); a usage or input error found
#: before anything is solved or created; an output could not be written; Ctrl-C.
EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_WRITE, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


class UsageError(ValueError):
    """An input error reported as one line with exit code 2."""


class Interrupted(KeyboardInterrupt):
    """Ctrl-C was pressed (possibly swallowed by CasADi on the way): stop before writing anything."""


#: What argparse must read as a (negative) number rather than an option.
NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2) instead of the usage block.

    Any number, also in exponent notation (``-1e-3``) or ``-inf``/``-nan``, is read as a value, not as
    an option: argparse's own test only knows ``-1`` and ``-0.001``.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message):
        raise UsageError(f"{message} (see '{self.prog} --help')")


def add_solver_option(parser: argparse.ArgumentParser) -> None:
    """``--solver newton|ipopt``, overriding the config's ``[solver] solver``."""
    parser.add_argument("--solver", choices=("newton", "ipopt"), help="override [solver] solver")


# -- argument types (argparse shows their message after "argument --NAME: ") -----------------------
def _converted(text: str, convert, expected: str):
    """``convert(text)``, or the one-line refusal "``expected``, got 'text'"."""
    try:
        return convert(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{expected}, got {text!r}") from None


def _refuse(expected: str, got) -> argparse.ArgumentTypeError:
    return argparse.ArgumentTypeError(f"{expected}, got {got}")


def positive_int(text: str) -> int:
    """An integer >= 1."""
    value = _converted(text, int, "must be an integer >= 1")
    if value < 1:
        raise _refuse("must be an integer >= 1", value)
    return value


def dof_count(text: str) -> int:
    """A number of PRB joints, in [1, MAX_DOF] (:data:`prbcas.core.limits.MAX_DOF`)."""
    value = positive_int(text)
    if value > MAX_DOF:
        raise _refuse(f"must be an integer in [1, {MAX_DOF}] (prbcas.core.limits.MAX_DOF)", value)
    return value


def finite_float(text: str) -> float:
    """A finite number."""
    value = _converted(text, float, "must be a number")
    if not math.isfinite(value):
        raise _refuse("must be finite", repr(text))
    return value


def positive_float(text: str) -> float:
    """A finite number > 0."""
    value = _converted(text, float, "must be a positive number")
    if not (math.isfinite(value) and value > 0):
        raise _refuse("must be a positive finite number", repr(text))
    return value


# -- stderr -----------------------------------------------------------------------------------------
def version() -> str:
    """The installed version of prbcas, or "unknown" when running from a bare checkout."""
    try:
        from importlib.metadata import version

        return version("prbcas")
    except Exception:  # not installed (running from a bare checkout)
        return "unknown"


def show_progress(args) -> bool:
    """Progress bars: on unless ``--quiet`` or stderr is not a terminal."""
    return not getattr(args, "quiet", False) and sys.stderr.isatty()


def say(args, text: str) -> None:
    """A note on stderr, unless ``--quiet``."""
    if not getattr(args, "quiet", False):
        print(text, file=sys.stderr)


def report(text: str) -> None:
    """``prbcas: text`` on stderr, with or without ``--quiet`` (a failure, a warning)."""
    print(f"prbcas: {text}", file=sys.stderr)


def one_line(exc: BaseException) -> str:
    """The message of ``exc`` on one line."""
    return " ".join(str(exc).split())


def write_error(exc: OSError) -> str:
    """What a failed write (exit 3) says."""
    what = exc.strerror or one_line(exc)  # (the file name would be a staging file, already removed)
    return f"could not write the output: {what}; nothing was written and any previous files are unchanged"


# -- the output folder ------------------------------------------------------------------------------
def write_all(args, out, files: dict) -> dict:
    """Write the output files all together (or none), unless Ctrl-C was pressed meanwhile.

    Returns :func:`prbcas.io.files.commit_files`'s name -> path of each file written.
    """
    if getattr(args, "interrupted", None):  # an interrupt that CasADi turned into a failed solve: write nothing
        raise Interrupted()
    return commit_files(out, files)


# -- the member kind of an input file -----------------------------------------------------------------
def is_spatial_config(path) -> bool:
    """True when the TOML file at ``path`` has ``[member] kind = "spatial"``.

    A file that cannot be read or parsed is not spatial here: the planar loader then reports it.
    """
    try:  # read once, as a regular size-capped file: a FIFO or /dev/zero never hangs or floods here
        return is_spatial(tomllib.loads(read_regular_file(path, MAX_CONFIG_BYTES, "config file").decode("utf-8-sig")))
    except (OSError, ValueError, tomllib.TOMLDecodeError, UnicodeDecodeError, RecursionError, MemoryError):
        return False  # the planar loader reads the file again and reports what is wrong, in one line


def is_spatial_model(path) -> bool:
    """True when the JSON model file at ``path`` has ``"kind": "spatial-prb"`` (else the planar reader runs)."""
    try:
        data = json.loads(read_regular_file(path, MAX_MODEL_FILE_BYTES, "model file"))
    except (OSError, ValueError, UnicodeDecodeError, RecursionError, MemoryError):
        return False
    return isinstance(data, dict) and data.get("kind") == "spatial-prb"
