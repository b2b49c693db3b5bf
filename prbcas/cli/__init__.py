"""The ``prbcas`` command: solve, fit, export, estimate and reproduce from the shell.

::

    prbcas solve CONFIG --wrench FX FY M        # continuum tip pose as JSON on stdout (6 numbers: spatial)
    prbcas fit CONFIG [--dof N ...] [--out DIR] [--links arc|chord]
                                                # DIR/prb_n{N}.json per DoF + a table (Algorithm 2)
    prbcas export MODEL.json --out DIR          # .casadi files + prb_model.c/.h
    prbcas export MODEL.json --out DIR --format mjcf|urdf|all [--units mm|si]  # MuJoCo / URDF files
    prbcas reproduce [NAME|all] [--quick] [--out DIR]  # the paper's case studies (studies/*.py)
    prbcas estimate CONFIG --points FILE.csv | --curvatures FILE.csv [--sigma S] [--model M.json]

Exit codes: 0 on success; 2 on a usage or input error, found before any solve and before anything is
created; 1 when a solver failed (after writing what could be written, with the number of failed
loads); 3 when an output could not be written (disk full, file-size limit): nothing is half-written,
the previous files stay as they were; 130 when interrupted (Ctrl-C), whatever the phase, with nothing
half-written, and likewise 143 for SIGTERM and 129 for SIGHUP. Every error is one line on stderr,
never a traceback. Progress bars go to stderr and are off with ``--quiet`` or when stderr is not a
terminal.

One module per subcommand (:mod:`~prbcas.cli.solve`, :mod:`~prbcas.cli.fit`,
:mod:`~prbcas.cli.export`, :mod:`~prbcas.cli.estimate`, :mod:`~prbcas.cli.reproduce`), each with its
parser (``add_parser``) and its ``run(args)``, which dispatches on the member kind of the input file to
a ``planar`` or a ``spatial`` function; :mod:`~prbcas.cli.common` holds what they share. The
subcommands call the library's :func:`solve_beam`, :func:`solve_beams`, :func:`fit_prb`,
:func:`evaluate` and :func:`studies_dir` as attributes of this package, so that replacing one here
(``monkeypatch.setattr(prbcas.cli, "solve_beams", ...)``) reaches every subcommand.
"""

from __future__ import annotations

import signal
import sys
import threading

import casadi as ca

from ..io.config import ConfigError
from ..planar.fit import fit_prb
from ..planar.metrics import evaluate
from ..planar.solve import solve_beam, solve_beams
from ..reproduce import STUDIES, STUDY_NEEDS
from . import estimate, export, fit, reproduce, solve
from .common import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_USAGE,
    EXIT_WRITE,
    NEGATIVE_NUMBER,
    Interrupted,
    Parser,
    UsageError,
    one_line,
    version,
    write_error,
)
from .reproduce import studies_dir

__all__ = ["main", "build_parser", "studies_dir", "UsageError", "Interrupted", "NEGATIVE_NUMBER", "STUDIES",
           "STUDY_NEEDS", "EXIT_OK", "EXIT_FAILED", "EXIT_USAGE", "EXIT_WRITE", "EXIT_INTERRUPTED",
           "solve_beam", "solve_beams", "fit_prb", "evaluate"]

#: The subcommand modules, in the order ``prbcas --help`` lists them.
SUBCOMMANDS = (solve, fit, export, estimate, reproduce)


def build_parser() -> Parser:
    """The argparse parser of the ``prbcas`` command."""
    common = Parser(add_help=False)
    common.add_argument("-q", "--quiet", action="store_true", help="no progress bars or notes on stderr")
    parser = Parser(prog="prbcas", description="Pseudo-rigid-body models of highly flexible members "
                    "(Molaei, Aghdam, Dargahi: A Versatile Pseudo-Rigid Body Modeling Method).")
    parser.add_argument("--version", action="version", version=f"prbcas {version()} (casadi {ca.__version__})")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for module in SUBCOMMANDS:
        module.add_parser(sub, [common])
    return parser


#: The signals a command treats as Ctrl-C: stop, remove what was staged, write nothing, one line.
INTERRUPT_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))


def _handle_interrupts(flag: list) -> dict:
    """Install handlers of :data:`INTERRUPT_SIGNALS` that record the signal; returns the previous handlers.

    The first SIGINT, SIGTERM or SIGHUP raises KeyboardInterrupt and is recorded, so that whatever
    exception CasADi turns it into on the way (a failed solve, a RuntimeError, a None result) still
    ends as an interrupt, and the staging folder of a write under way is removed (a SIGTERM or
    SIGHUP used to kill the process and leave it behind); later ones are ignored so the clean-up
    can finish.
    """
    if threading.current_thread() is not threading.main_thread():
        return {}

    def on_interrupt(signum, frame):
        if flag:
            return
        flag.append(signum)
        raise Interrupted()

    return {signum: signal.signal(signum, on_interrupt) for signum in INTERRUPT_SIGNALS}


def _interrupt_exit(interrupted: list) -> int:
    """Report an interrupt in one line; 130 for Ctrl-C, 128 + the signal's number for SIGTERM/SIGHUP."""
    signum = interrupted[0] if interrupted else signal.SIGINT
    if signum == signal.SIGINT:
        print("prbcas: interrupted; nothing was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(f"prbcas: interrupted by {signal.Signals(signum).name}; nothing was written", file=sys.stderr)
    return 128 + int(signum)


def _error_exit(exc: BaseException, interrupted: list) -> int | None:
    """Print ``exc`` as one line on stderr and return its exit code; None for a bug (re-raised)."""
    if interrupted or isinstance(exc, KeyboardInterrupt):
        return _interrupt_exit(interrupted)
    if isinstance(exc, (UsageError, ConfigError, ValueError)):
        # input validated by the library (a config, a model file, a wrench, lengths, a path, ...)
        print(f"prbcas: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    if isinstance(exc, OSError):
        print(f"prbcas: error: {write_error(exc)}", file=sys.stderr)
        return EXIT_WRITE
    if isinstance(exc, (RecursionError, MemoryError)):
        print(f"prbcas: error: the input is too large or too deeply nested to process ({type(exc).__name__})",
              file=sys.stderr)
        return EXIT_USAGE
    return None


def main(argv=None) -> int:
    """Entry point of the ``prbcas`` console script; returns the exit code (see the module notes)."""
    interrupted: list = []
    previous = _handle_interrupts(interrupted)
    try:
        args = build_parser().parse_args(argv)
        args.interrupted = interrupted
        # BLAS splits its sums by thread count, which changes the last bit of some results: with one
        # BLAS thread every command writes the same bytes whatever the machine's thread settings.
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1):
            code = args.func(args)
        if interrupted:
            raise Interrupted()
        return code
    except SystemExit:  # --help, --version
        raise
    except BaseException as exc:  # one line and an exit code for everything but a bug
        code = _error_exit(exc, interrupted)
        if code is None:
            raise
        return code
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
