"""``prbcas reproduce [NAME|all] [--quick] [--out DIR]``: the paper's case studies, from a source checkout.

Runs the study scripts of the checkout's ``studies/`` folder through the registry
:mod:`prbcas.reproduce` (which study is which script, how each is loaded and run, where its tables
and figures go). Exit code 1 when a study failed (the others still run); 2 for a missing studies
folder or script. With ``--quiet`` only failures and, at the end, where the outputs went are shown.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from .. import cli  # the package: studies_dir is looked up on it, where a test may replace it
from .. import reproduce as registry
from ..io.export import check_writable_dir
from .common import EXIT_FAILED, EXIT_OK, say, show_progress


def studies_dir() -> Path:
    """The ``studies/`` folder of the checkout the package was imported from."""
    import prbcas

    return Path(prbcas.__file__).resolve().parent.parent / "studies"


def add_parser(subparsers, parents) -> None:
    """Register ``reproduce`` on the ``prbcas`` subparsers."""
    names = [*registry.STUDIES, "all"]
    p = subparsers.add_parser("reproduce", parents=parents, help="run the paper's case studies (studies/*.py)",
                              description="Run the case-study scripts of the checkout's studies/ folder.")
    p.add_argument("name", nargs="?", default="all", choices=names, metavar="NAME",
                   help="one of " + ", ".join(names) + " (default: all)")
    p.add_argument("--quick", action="store_true", help="reduced load sets and DoFs (a smoke run)")
    p.add_argument("--out", metavar="DIR", help="write tables to DIR/results and figures to DIR/figures "
                   "(default: studies/results/ and figures/; with --quick studies/results/quick/)")
    p.set_defaults(func=run)


def run(args) -> int:
    """``prbcas reproduce``: run the studies one after the other; exit code 1 if any failed."""
    folder = cli.studies_dir()
    names, paths = registry.select(folder, args.name)  # ValueError (exit 2) for a missing folder or script
    if args.out is not None:
        check_writable_dir(args.out)
    with registry.studies_output(args.out):
        failed = registry.run_studies(names, paths, args.quick, show_progress(args), lambda t: say(args, t))
        if args.quiet:  # the notes above were silent: say once where the outputs went
            _say_where(folder, [n for n in names if n not in failed and _runnable(n)], args.quick)
    if failed:
        print(f"prbcas: {len(failed)} of {len(names)} studies failed: {', '.join(failed)}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _runnable(name: str) -> bool:
    """False for a study the registry skips, one whose optional extra is not installed."""
    return all(importlib.util.find_spec(m) is not None for m in registry.STUDY_NEEDS.get(name, ()))


def _say_where(folder: Path, done: list, quick: bool) -> None:
    """One line: where the tables and figures of the studies that ran went (nothing if none ran)."""
    where = registry.output_dirs(folder, quick) if done else None
    if where is not None:
        label = done[0] if len(done) == 1 else f"{len(done)} studies"
        print(f"prbcas: {label}: tables in {registry.shown(where[0])}, figures in {registry.shown(where[1])}",
              file=sys.stderr)
