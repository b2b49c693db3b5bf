"""``prbcas export MODEL.json --out DIR [--format casadi|mjcf|urdf|all] [--units mm|si]``.

``casadi`` (the default) writes the chain's functions as .casadi files and one C file with its
header (:mod:`prbcas.io.export` for a planar model, :mod:`prbcas.spatial.export` for a model file
with ``"kind": "spatial-prb"``); ``mjcf`` / ``urdf`` the rigid-robot files of
:func:`prbcas.to_mjcf` / :func:`prbcas.to_urdf` (URDF has no springs: the model file goes beside it);
``all`` every format. Every file is built before any is written, and they are written all or none.
The paths written are printed, one a line.
"""

from __future__ import annotations

from pathlib import Path

from ..io.export import C_NAME, EXPORT_FORMATS, FUNCTION_NAMES, export_model, read_model, robot_model_texts
from ..io.files import check_output_dir, commit_files
from ..spatial import export as spatial_export
from .common import EXIT_OK, UsageError, is_spatial_model, say


def add_parser(subparsers, parents) -> None:
    """Register ``export`` on the ``prbcas`` subparsers."""
    p = subparsers.add_parser("export", parents=parents, help="write .casadi files and C code of a fitted model",
                              description="Export MODEL.json as prb_fk, prb_jacobian, prb_equilibrium_residual and "
                              "prb_cartesian_stiffness: .casadi files and one prb_model.c with prb_model.h.")
    p.add_argument("model", metavar="MODEL.json", help="a model file written by 'prbcas fit'")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--format", choices=(*EXPORT_FORMATS, "all"), default="casadi",
                   help="casadi (default): .casadi + C; mjcf: prb_model.xml (MuJoCo); urdf: prb_model.urdf "
                   "+ prb_model.json; all: every format")
    p.add_argument("--units", choices=("mm", "si"), default="mm",
                   help="units of the MJCF/URDF files: mm (mm, N, N*mm/rad, default) or si (m, N, N*m/rad)")
    p.set_defaults(func=run)


def run(args) -> int:
    """``prbcas export``: the planar or the spatial export, by the kind of MODEL.json."""
    return spatial(args) if is_spatial_model(args.model) else planar(args)


def planar(args) -> int:
    """Export a planar PRB model file (:func:`prbcas.io.export.read_model`)."""
    model = read_model(args.model)
    formats = _formats(args)
    written = _write(args, model, formats, export_model)
    missing = [name for name in FUNCTION_NAMES if name not in written]
    note = (f"prbcas: {', '.join(missing)} not exported: a {model.dof}-DoF chain has a singular 3x3 tip "
            "compliance") if missing and "casadi" in formats else None
    return _report(args, written, formats, C_NAME, note)


def spatial(args) -> int:
    """Export a spatial PRB model file (:func:`prbcas.spatial.export.read_spatial_model`)."""
    formats = _formats(args)
    model = spatial_export.read_spatial_model(args.model)
    written = _write(args, model, formats, spatial_export.export_spatial_model)
    return _report(args, written, formats, spatial_export.C_NAME)


def _formats(args) -> tuple:
    """The formats asked for; ``--units`` only with a robot format."""
    fmt, units = getattr(args, "format", "casadi"), getattr(args, "units", "mm")
    formats = EXPORT_FORMATS if fmt == "all" else (fmt,)
    if units != "mm" and formats == ("casadi",):
        raise UsageError("--units applies to --format mjcf, urdf or all (the .casadi/C export is in mm, N, N*mm)")
    return formats


def _write(args, model, formats: tuple, export_casadi) -> dict:
    """Build every file, then write them all or none; name -> path of each file written."""
    texts = robot_model_texts(model, formats, getattr(args, "units", "mm"))
    if "urdf" in formats:  # URDF has no springs: the model file goes beside it
        texts["prb_model.json"] = Path(args.model).read_text(encoding="utf-8")
    if "casadi" in formats:  # checks the destination first; all files or none, the robot files included
        return export_casadi(model, args.out, extra_files=texts)
    check_output_dir(args.out, list(texts))
    return commit_files(args.out, {name: text.encode() for name, text in texts.items()})


def _report(args, written: dict, formats: tuple, c_name: str, note: str | None = None) -> int:
    """The paths written on stdout; with the C export, ``note`` and how to compile it on stderr."""
    for path in written.values():
        print(path)
    if "casadi" in formats:
        if note:
            say(args, note)
        say(args, f"prbcas: compile with: cc -O2 -c {Path(args.out) / (c_name + '.c')}")
    return EXIT_OK
