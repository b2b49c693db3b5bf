"""``prbcas estimate CONFIG --points FILE.csv | --curvatures FILE.csv [--sigma S] [--model MODEL.json] [--contacts K]``.

With ``--contacts K`` (an integer, or ``auto``) the K point contact forces at unknown arcs are
estimated instead of the tip wrench (:func:`prbcas.estimate_contact_forces`; ``--tip free`` also
estimates the tip wrench; ``--model`` uses the chain's fast path), printed as the JSON of
:meth:`prbcas.ContactEstimate.to_dict`.

Prints JSON on stdout: the wrench, its standard deviations and covariance, the fit residual, the
status (:func:`prbcas.estimation.estimate_wrench_from_shape`). CSV files have a header row:

* points: columns ``x,y`` (mm) and optionally ``s`` (mm, the arc length of each point when known);
* curvatures: columns ``s,kappa`` (mm, 1/mm).

A bad file (missing, empty, wrong columns, a non-numeric or non-finite value) raises a ValueError
with one line naming the file, the row and what is allowed; the CLI turns it into exit code 2, as
it does a spatial config or model file (estimation from shape is planar only).
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from pathlib import Path

from ..estimation.shape import estimate_wrench_from_shape
from ..io.config import load_config
from ..io.export import dumps, read_model
from ..io.files import InputFileError, read_regular_file
from .common import EXIT_FAILED, EXIT_OK, UsageError, is_spatial_config, is_spatial_model, positive_float

_POINT_COLUMNS = ({"x", "y"}, {"x", "y", "s"})
_CURVATURE_COLUMNS = ({"s", "kappa"},)


#: Largest CSV file read (bytes): a shape of 10⁵ points is a few MB.
MAX_CSV_BYTES = 64 * 2**20


def read_csv_columns(path, allowed: tuple, what: str) -> dict:
    """Columns of a CSV file with a header row, as lists of finite floats keyed by lower-case name.

    The file is read once as a regular file of at most :data:`MAX_CSV_BYTES`
    (:func:`prbcas.io.files.read_regular_file`: a FIFO or a device is refused, never waited on), as
    UTF-8 with or without a byte-order mark; a cell longer than the :mod:`csv` module's field limit
    or any other malformed CSV is refused in one line naming the line.
    """
    path = Path(path)
    spec = " or ".join(",".join(sorted(c)) for c in allowed)
    try:
        text = read_regular_file(path, MAX_CSV_BYTES, f"{what} file").decode("utf-8-sig")
    except InputFileError as exc:
        raise ValueError(str(exc)) from None
    except UnicodeDecodeError:
        raise ValueError(f"cannot read {what} file {str(path)!r}: not UTF-8 text") from None
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        rows = [r for r in reader if r and any(cell.strip() for cell in r)]
    except csv.Error as exc:
        raise ValueError(f"{what} file {str(path)!r} line {reader.line_num}: not valid CSV: {exc}") from None
    if not rows:
        raise ValueError(f"{what} file {str(path)!r} is empty (expected a header row with columns {spec})")
    header = [h.strip().lower() for h in rows[0]]
    if set(header) not in allowed or len(set(header)) != len(header):
        raise ValueError(f"{what} file {str(path)!r} must have the columns {spec} (header row), got {','.join(header)}")
    if len(rows) == 1:
        raise ValueError(f"{what} file {str(path)!r} has a header but no data rows")
    cols = {h: [] for h in header}
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ValueError(f"{what} file {str(path)!r} line {i}: {len(row)} values, expected {len(header)}")
        for h, cell in zip(header, row):
            try:
                v = float(cell)
            except ValueError:
                raise ValueError(f"{what} file {str(path)!r} line {i}, column {h}: not a number: "
                                 f"{cell.strip()!r}") from None
            if not math.isfinite(v):
                raise ValueError(f"{what} file {str(path)!r} line {i}, column {h}: must be finite, "
                                 f"got {cell.strip()!r}")
            cols[h].append(v)
    return cols


def run(args) -> int:
    """``prbcas estimate``: the wrench from the observed shape, as JSON; exit code 1 if it did not converge."""
    _check_planar(args)
    cfg = load_config(args.config)
    if getattr(args, "contacts", None) is not None:
        return _run_contacts(args, cfg)
    if getattr(args, "tip", None) is not None:
        raise UsageError("--tip describes the tip with --contacts K: give --contacts too")
    model = read_model(args.model) if args.model else None
    method = "prb" if model is not None else "continuum"
    mesh = None if model is not None else cfg.mesh
    if args.points:
        c = read_csv_columns(args.points, _POINT_COLUMNS, "points")
        pts = list(zip(c["x"], c["y"]))
        est = estimate_wrench_from_shape(cfg.beam, pts, c.get("s"), args.sigma, method=method, model=model, mesh=mesh)
    else:
        c = read_csv_columns(args.curvatures, _CURVATURE_COLUMNS, "curvatures")
        est = estimate_wrench_from_shape(cfg.beam, curvatures=c["kappa"], curvature_s=c["s"],
                                         sigma_curvature=args.sigma, method=method, model=model, mesh=mesh)
    out = est.to_dict()
    out["units"] = {"wrench": ["N", "N", "N*mm"], "residual": "weighted RMS (1 = residual at the noise level)"}
    sys.stdout.write(dumps(out))
    if not est.success:
        print(f"prbcas: the estimate did not converge: {est.status} ({est.message})", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _run_contacts(args, cfg) -> int:
    """``--contacts K``: contact forces at unknown arcs (the continuum model, or the chain with ``--model``)."""
    from ..estimation.contact_forces import estimate_contact_forces

    model = read_model(args.model) if args.model else None
    kw = {"contacts": args.contacts, "tip": getattr(args, "tip", None) or "unloaded",
          "method": "prb" if model is not None else "continuum", "model": model}
    if args.points:
        c = read_csv_columns(args.points, _POINT_COLUMNS, "points")
        est = estimate_contact_forces(cfg.beam, list(zip(c["x"], c["y"])), c.get("s"), args.sigma, **kw)
    else:
        c = read_csv_columns(args.curvatures, _CURVATURE_COLUMNS, "curvatures")
        est = estimate_contact_forces(cfg.beam, curvatures=c["kappa"], curvature_s=c["s"], sigma_curvature=args.sigma,
                                      **kw)
    out = est.to_dict()
    out["units"] = {"arc": "mm", "forces": ["N", "N"], "tip_wrench": ["N", "N", "N*mm"],
                    "residual": "weighted RMS (1 = residual at the noise level)"}
    sys.stdout.write(dumps(out))
    if not est.success:
        print(f"prbcas: the estimate did not converge: {est.status} ({est.message})", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _contacts(text: str):
    """--contacts: a positive integer or 'auto'."""
    if text == "auto":
        return text
    try:
        k = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer or 'auto', got {text!r}") from None
    if k < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer or 'auto', got {text!r}")
    return k


def _check_planar(args) -> None:
    """Refuse a spatial config or model file in one line: estimation from shape is planar only."""
    if is_spatial_config(args.config):
        raise UsageError(f"{args.config}: estimation from shape (prbcas estimate) is planar only, and this config "
                         'describes a spatial member ([member] kind = "spatial"); give a [beam] config')
    if args.model and is_spatial_model(args.model):
        raise UsageError(f"{args.model}: estimation from shape (prbcas estimate) is planar only, and this is a "
                         'spatial model file ("kind": "spatial-prb"); give a planar model from \'prbcas fit\'')


def add_parser(subparsers, parents=()):
    """Register ``estimate`` on the ``prbcas`` subparsers; returns its parser."""
    p = subparsers.add_parser(
        "estimate", parents=list(parents), help="tip wrench from an observed shape, with its uncertainty (JSON)",
        description="Estimate the tip wrench of CONFIG's member from observed centreline points (columns "
        "x,y[,s]; s = arc length when known) or curvatures (columns s,kappa) by weighted least squares on the "
        "continuum model, or by the PRB estimator with --model. Prints the wrench, its standard deviations "
        "and the fit residual as JSON.")
    p.add_argument("config", metavar="CONFIG", help="TOML config file")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--points", metavar="FILE.csv", help="observed points: columns x,y (mm) [,s (mm)]")
    src.add_argument("--curvatures", metavar="FILE.csv", help="observed curvatures: columns s (mm), kappa (1/mm)")
    p.add_argument("--sigma", type=positive_float, metavar="S",
                   help="noise standard deviation (mm for points, 1/mm for curvatures); default: from the residual")
    p.add_argument("--model", metavar="MODEL.json", help="a PRB model from 'prbcas fit': use the PRB estimator")
    p.add_argument("--contacts", type=_contacts, metavar="K",
                   help="estimate K point contact forces at unknown arcs instead of the tip wrench (K or 'auto')")
    p.add_argument("--tip", choices=("unloaded", "free"), default=None,
                   help="with --contacts: the tip is unloaded (default) or its wrench is estimated too")
    p.set_defaults(func=run)
    return p


#: The name :mod:`prbcas.estimation.command` (this module's old path) registered the parser under.
add_estimate_parser = add_parser
