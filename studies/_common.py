"""What every case study and benchmark shares: where its outputs go, how they are written, its
command line, progress lines and the solve → fit → evaluate pipeline of a table.

Output folders
--------------
Full runs write tables to ``studies/results/`` and figures to ``figures/`` (committed, shown by the
README). Quick runs (``main(quick=True)``, ``--quick``) write to ``studies/results/quick/`` so that
they never overwrite the full results. ``--out DIR``, or the environment variable
``PRBCAS_STUDIES_OUT`` (what ``prbcas reproduce --out DIR`` sets), redirects both to ``DIR/results``
and ``DIR/figures``.

Writing
-------
Every file goes through :mod:`prbcas.io.files` (a temporary file in the target folder, then a
rename): never half-written, and with the mode the user's umask gives a new file (0o666 & ~umask).
Figures are rendered in memory and written the same way (:func:`save_figure`).

A text result (table, JSON, XML) whose file already holds the same text with every number equal to
within :data:`RESULT_RTOL` (relative) or :data:`RESULT_ATOL` (absolute) is left alone
(:func:`same_result`): digits below the methods' accuracy (the continuum solve accepts a relative
residual of 1e-9, ``SolveOptions.residual_tol``) differ in the last bits from machine to machine
and BLAS to BLAS, and a rerun must not rewrite a committed table for them. Timings are kept out of
the result files: :func:`write_json` drops the keys of :data:`TIMING_KEYS` (``timing_s``), and
:func:`finish` prints them instead.

Command line
------------
``python -m studies.NAME [--quick] [--out DIR]`` from the checkout root; ``--help`` prints the
script's description and options and exits before anything runs or is written (:func:`run`,
:func:`parser`).

This module imports only the standard library at import time, prbcas inside the functions that use
it, and no other module of ``studies``: the benchmark workers of ``studies/benchmarks/round_two.py``
import it under an older prbcas (their baseline), and ``prbcas reproduce`` imports it to say where
the tables went.
"""

from __future__ import annotations

import argparse
import io
import os
import re
import sys
import time
from contextlib import contextmanager
from pathlib import Path

STUDIES = Path(__file__).resolve().parent
REPO = STUDIES.parent

#: The environment variable that redirects the outputs (``prbcas reproduce --out``).
OUT_ENV = "PRBCAS_STUDIES_OUT"


# -- output folders ---------------------------------------------------------------------------------
def output_dirs(quick: bool, out=None) -> tuple[Path, Path]:
    """(results folder, figures folder) for a full or quick run; created if missing.

    Parameters
    ----------
    quick : bool
        A quick run: ``studies/results/quick/`` (and its ``figures/``) unless redirected.
    out : str or Path, optional
        Redirect to ``out/results`` and ``out/figures``; default ``$PRBCAS_STUDIES_OUT`` if set.
    """
    root = out if out is not None else os.environ.get(OUT_ENV)
    if root:
        res, fig = Path(root) / "results", Path(root) / "figures"
    elif quick:
        res = STUDIES / "results" / "quick"
        fig = res / "figures"
    else:
        res, fig = STUDIES / "results", REPO / "figures"
    res.mkdir(parents=True, exist_ok=True)
    fig.mkdir(parents=True, exist_ok=True)
    return res, fig


def timings_dir(res_dir) -> Path:
    """``res_dir/timings``, created: where studies put wall times (machine-dependent; ignored by git, so a
    rerun leaves the committed results alone)."""
    path = Path(res_dir) / "timings"
    path.mkdir(parents=True, exist_ok=True)
    return path


# -- writing (prbcas.io.files) ------------------------------------------------------------------------
def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (:func:`prbcas.io.files.atomic_write_bytes`; umask mode)."""
    from prbcas.io.files import atomic_write_bytes as write

    return write(path, data)


#: Two numbers of a result file are the same result when they differ by at most RESULT_RTOL of the
#: larger magnitude: the continuum solve's acceptance test (``SolveOptions.residual_tol`` = 1e-9)
#: resolves no more, and the last-bit differences between machines are ~1e-15 relative.
RESULT_RTOL = 1e-9
#: ... or by at most RESULT_ATOL: numbers that are zero up to round-off (residuals, gaps; the Newton
#: and IPOPT stopping tests are at 1e-12 and below).
RESULT_ATOL = 1e-12
#: Keys of a study's summary that hold wall times: printed, never written to a result file.
TIMING_KEYS = frozenset({"timing_s"})
#: A number as the writers print it (integer, decimal, exponent); used to split a text into numbers
#: and the text between them.
_NUMBER = re.compile(r"([-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?)")


def _same_number(a: str, b: str) -> bool:
    """Two printed numbers are one result: integers exactly equal, others within the tolerances."""
    if a == b:
        return True
    if not any(c in a + b for c in ".eE"):  # counts, indices, seeds: exact
        return int(a) == int(b)
    x, y = float(a), float(b)
    return abs(x - y) <= max(RESULT_RTOL * max(abs(x), abs(y)), RESULT_ATOL)


def same_result(old: str, new: str) -> bool:
    """True when two texts of a result file are the same result.

    The texts must agree character for character outside their numbers, have the same numbers in
    the same places, and each pair of numbers must agree: integers exactly, decimals to within
    :data:`RESULT_RTOL` relative or :data:`RESULT_ATOL` absolute.
    """
    if old == new:
        return True
    a, b = _NUMBER.split(old), _NUMBER.split(new)
    if len(a) != len(b) or a[0::2] != b[0::2]:
        return False
    return all(_same_number(x, y) for x, y in zip(a[1::2], b[1::2]))


def atomic_write_text(path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically (:func:`prbcas.io.files.atomic_write_text`; umask mode),
    unless the file already holds the same result (:func:`same_result`): then it is left alone, byte
    for byte, so that a rerun on another machine does not rewrite a committed table for last-bit
    differences."""
    from prbcas.io.files import atomic_write_text as write

    path = Path(path)
    try:
        if path.is_file() and path.stat().st_size <= 4 * len(text.encode()) + 4096:
            if same_result(path.read_text(encoding="utf-8"), text):
                return path
    except (OSError, UnicodeDecodeError):
        pass  # unreadable: write it anew
    return write(path, text)


def split_timings(data):
    """(``data`` without its :data:`TIMING_KEYS`, dict of the timings removed); non-dicts unchanged."""
    if not isinstance(data, dict):
        return data, {}
    return ({k: v for k, v in data.items() if k not in TIMING_KEYS},
            {k: v for k, v in data.items() if k in TIMING_KEYS})


def write_json(path, data) -> Path:
    """Write ``data`` as canonical JSON (:func:`prbcas.io.export.dumps`: sorted keys, two-space indent,
    UTF-8; NumPy scalars and arrays as numbers and lists, non-finite floats as null) with
    :func:`atomic_write_text` (left alone when it holds the same result). Top-level keys of
    :data:`TIMING_KEYS` (wall times) are not written."""
    from prbcas.io.export import dumps

    return atomic_write_text(path, dumps(split_timings(data)[0]))


def save_figure(fig, path, **savefig_kw) -> Path:
    """Render ``fig`` in memory (format from the suffix; ``savefig_kw`` as for ``Figure.savefig``),
    close it, and write it with :func:`atomic_write_bytes`."""
    import matplotlib.pyplot as plt

    path = Path(path)
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format=path.suffix.lstrip(".") or "png", **savefig_kw)
    finally:
        plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())


# -- the command line --------------------------------------------------------------------------------
def parser(doc: str | None, spec=None, outputs: bool = True) -> argparse.ArgumentParser:
    """The command line of a study or benchmark: ``--help``, ``--out DIR`` and ``--quick``.

    Parameters
    ----------
    doc : str
        The script's docstring, printed by ``--help`` as its description.
    spec : ModuleSpec, optional
        The script's ``__spec__``: names the command ``python -m studies.NAME``.
    outputs : bool
        Add ``--out`` and ``--quick`` (False for a tool that writes nothing, such as compare_tables).

    Returns
    -------
    argparse.ArgumentParser
        To which a script adds its own options before ``parse_args``.
    """
    prog = f"python -m {spec.name}" if spec is not None else None
    p = argparse.ArgumentParser(prog=prog, description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    if not outputs:
        return p
    p.add_argument("--out", metavar="DIR", help="write tables to DIR/results and figures to DIR/figures (default: "
                   "studies/results/ and figures/; with --quick studies/results/quick/)")
    p.add_argument("--quick", action="store_true", help="a quick run: reduced loads, DoFs and repeats (a smoke run)")
    return p


def run(main, argv=None) -> int:
    """Run a study's ``main(quick, progress)`` from the command line; return its exit status.

    The options are those of :func:`parser` (the description is the study module's docstring);
    ``--out`` is passed to the study as ``PRBCAS_STUDIES_OUT`` for the run. The status is ``main``'s
    return value when that is an int, else 0.
    """
    from prbcas.reproduce import studies_output

    module = sys.modules[main.__module__]
    args = parser(module.__doc__, module.__spec__).parse_args(argv)
    with studies_output(args.out):
        result = main(quick=args.quick, progress=True)
    return result if isinstance(result, int) and not isinstance(result, bool) else 0


# -- progress and timing -------------------------------------------------------------------------------
def progress_iter(iterable, progress: bool, desc: str, total: int | None = None):
    """``iterable`` wrapped in a tqdm bar on stderr when ``progress`` is true."""
    if not progress:
        return iterable
    from tqdm import tqdm

    return tqdm(iterable, desc=desc, total=total, leave=False)


@contextmanager
def timed(record: dict, key: str):
    """Store the wall time (s) of the ``with`` block in ``record[key]``."""
    t0 = time.perf_counter()
    try:
        yield
    finally:
        record[key] = time.perf_counter() - t0


def say(progress: bool, msg: str) -> None:
    """Print a status line when running interactively (``progress`` true)."""
    if progress:
        print(msg, flush=True)


def finish(res_dir, name: str, summary: dict, progress: bool, msg: str) -> dict:
    """Write a study's ``summary`` to ``res_dir/name.json`` (without its timings, :func:`write_json`),
    print ``msg`` and the timings, and return the summary (timings included)."""
    write_json(Path(res_dir) / f"{name}.json", summary)
    say(progress, msg)
    for key, value in split_timings(summary)[1].items():
        if isinstance(value, dict) and value:
            say(progress, f"[{name}] {key} (machine-dependent, not stored): "
                + ", ".join(f"{k} {float(v):.2f}" for k, v in sorted(value.items())))
    return summary


# -- the pipeline of a table ------------------------------------------------------------------------------
def fit_and_evaluate(beam, sol, dofs, progress: bool = False, label: str = "", links: str = "arc"):
    """Fit every DoF by Algorithm 2 (Eq. 10, 14) from one continuum solution and evaluate Eq. (16).

    Returns
    -------
    (dict DoF → PRBModel, dict DoF → :func:`prbcas.evaluate` dict)
    """
    import prbcas

    models = dict(zip(dofs, prbcas.fit_prb(beam, dof=list(dofs), solution=sol, links=links)))
    errors = {n: prbcas.evaluate(models[n], beam, solution=sol)
              for n in progress_iter(dofs, progress, f"evaluate ({label})")}
    return models, errors


def solve_fit_evaluate(beam, loads, dofs, progress: bool, label: str, links: str = "arc"):
    """Solve the continuum model once, then :func:`fit_and_evaluate`.

    Returns
    -------
    (BatchSolution, dict DoF → PRBModel, dict DoF → evaluate() dict)
    """
    import prbcas

    sol = prbcas.solve_beams(beam, loads, progress=progress)
    models, errors = fit_and_evaluate(beam, sol, dofs, progress, label, links)
    return sol, models, errors
