"""``prbcas export MODEL.json --out DIR [--format casadi|mjcf|urdf|all] [--units mm|si]``.

``casadi`` (the default) writes the chain's functions as .casadi files and one C file with its
header (:mod:`prbcas.io.export` for a planar model, :mod:`prbcas.spatial.export` for a model file
with ``"kind": "spatial-prb"``); ``mjcf`` / ``urdf`` the rigid-robot files of
:func:`prbcas.to_mjcf` / :func:`prbcas.to_urdf` (URDF has no springs: the model file goes beside it);
``all`` every format. Every file is built before any is written, and they are written all or none.
The paths written are printed, one a line.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from ..io.export import (
    C_NAME,
    EXPORT_FORMATS,
    FUNCTION_NAMES,
    ROBOT_FILES,
    export_model,
    read_model,
    robot_model_texts,
    stale_export_files,
)
from ..io.files import check_output_dir, commit_files
from ..io.mjcf import DEFAULT_RELAXATION_TIME, to_mjcf
from ..io.robot_layout import REGULARISING_TIME
from ..spatial import export as spatial_export
from .common import EXIT_OK, UsageError, finite_float, is_spatial_model, positive_float, say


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
    _add_mjcf_arguments(p)
    p.set_defaults(func=run)


#: The command's MJCF time step (s) for a massless model with the default damping (help of --timestep).
CLI_TIMESTEP = 1e-3
#: An overdamped joint's step: this fraction of its relaxation time d_i/k_i (stable below about 2·d_i/k_i).
RELAXATION_FRACTION = 0.1
#: An underdamped joint's step: this fraction of its period 2π√(I_i/k_i) (explicit springs; chains of 3 to
#: 20 joints ran stably at a tenth, and diverged at a fifth).
PERIOD_FRACTION = 1.0 / 20.0
#: The MJCF-only options and what to_mjcf calls them.
MJCF_OPTIONS = {"timestep": "--timestep", "damping": "--damping", "density": "--density", "gravity": "--gravity"}


def _non_negative(text: str) -> float:
    value = finite_float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return value


def _add_mjcf_arguments(p) -> None:
    """``--timestep``, ``--damping``, ``--density``, ``--gravity`` of the MJCF file (:func:`prbcas.to_mjcf`)."""
    p.add_argument("--timestep", type=positive_float, metavar="SECONDS",
                   help=f"MJCF <option timestep> (s). Default {CLI_TIMESTEP * 1e3:g} ms for a massless model "
                   f"with the default damping d_i = k_i*{DEFAULT_RELAXATION_TIME * 1e3:g} ms: MuJoCo's implicitfast "
                   "integrator treats damping implicitly and the springs explicitly, which is stable below "
                   f"about 2*d_i/k_i = {2 * DEFAULT_RELAXATION_TIME * 1e3:g} ms, so {CLI_TIMESTEP * 1e3:g} ms "
                   "(a tenth of the relaxation time) settles at the PRB equilibrium. With --damping or "
                   "--density, if shorter: a tenth of the shortest relaxation time d_i/k_i of an overdamped joint, "
                   f"1/{1 / PERIOD_FRACTION:g} of the period 2*pi*sqrt(I_i/k_i) of an underdamped one (the "
                   "library's own default is 0.1 ms)")
    p.add_argument("--damping", type=_non_negative, metavar="D",
                   help="MJCF joint damping, every joint (N*mm*s/rad, converted with --units). Default "
                   f"k_i*{DEFAULT_RELAXATION_TIME * 1e3:g} ms for a massless model, 0 with --density")
    p.add_argument("--density", type=positive_float, metavar="KG_PER_M",
                   help="MJCF segment mass per length (kg/m, not kg/m^3: rho*A, e.g. prbcas.Beam.tube(..., "
                   "density=rho).linear_density). Default: massless (a regularising inertia; statics exact)")
    p.add_argument("--gravity", type=finite_float, nargs=3, metavar=("GX", "GY", "GZ"),
                   help="MJCF gravity in the base frame (m/s^2); needs --density. Default: none")


def _check_mjcf_options(args, formats: tuple) -> None:
    """The MJCF options only with an MJCF file, ``--gravity`` only with ``--density``."""
    given = [flag for key, flag in MJCF_OPTIONS.items() if getattr(args, key, None) is not None]
    if given and "mjcf" not in formats:
        raise UsageError(f"{', '.join(given)}: options of the MJCF file, for --format mjcf or all")
    if getattr(args, "gravity", None) is not None and getattr(args, "density", None) is None:
        raise UsageError("--gravity needs --density (a massless PRB model has no weight)")


def _mjcf_options(args, model) -> dict:
    """Keyword arguments of :func:`prbcas.to_mjcf` from the command line, the time step defaulted."""
    density, damping = getattr(args, "density", None), getattr(args, "damping", None)
    timestep = getattr(args, "timestep", None)
    if timestep is None:
        timestep = default_timestep(model, density, damping)
    return {"timestep": timestep, "damping": damping, "linear_density": density,
            "gravity": getattr(args, "gravity", None)}


def default_timestep(model, density: float | None, damping: float | None) -> float:
    """The command's MJCF time step (s): :data:`CLI_TIMESTEP`, or less when the joints' time scales ask.

    Per joint i with stiffness k_i (a spatial joint's largest), damping d_i (``damping``, or the
    library's default: k_i·τ_d massless, 0 with ``density``) and inertia I_i (its segment alone about
    the joint, ρ l_i³/3 with ``density`` ρ, else the regularising k_i τ_r²): an overdamped joint
    (d_i² > 4 k_i I_i) relaxes in d_i/k_i and gets :data:`RELAXATION_FRACTION` of it; an underdamped
    one oscillates with period 2π√(I_i/k_i) and gets :data:`PERIOD_FRACTION` of that.
    """
    k = np.asarray(model.stiffness, dtype=float).reshape(model.dof, -1).max(axis=1) * 1e-3  # N·m/rad
    l = np.asarray(model.lengths, dtype=float) * 1e-3  # m
    if damping is not None:
        d = np.full_like(k, damping * 1e-3)  # N·mm·s/rad -> N·m·s/rad
    else:
        d = DEFAULT_RELAXATION_TIME * k if density is None else np.zeros_like(k)
    inertia = k * REGULARISING_TIME**2 if density is None else density * l**3 / 3.0  # kg·m²
    overdamped = d**2 > 4.0 * k * inertia
    steps = np.where(overdamped, RELAXATION_FRACTION * d / k, PERIOD_FRACTION * 2.0 * math.pi * np.sqrt(inertia / k))
    return min(CLI_TIMESTEP, float(np.min(steps)))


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
    """The formats asked for; ``--units`` only with a robot format, the MJCF options only with MJCF."""
    fmt, units = getattr(args, "format", "casadi"), getattr(args, "units", "mm")
    formats = EXPORT_FORMATS if fmt == "all" else (fmt,)
    if units != "mm" and formats == ("casadi",):
        raise UsageError("--units applies to --format mjcf, urdf or all (the .casadi/C export is in mm, N, N*mm)")
    _check_mjcf_options(args, formats)
    return formats


def _write(args, model, formats: tuple, export_casadi) -> dict:
    """Build every file, then write them all or none; name -> path of each file written."""
    units = getattr(args, "units", "mm")
    texts = robot_model_texts(model, [f for f in formats if f != "mjcf"], units)
    if "mjcf" in formats:  # with the command's options (timestep, damping, density, gravity)
        texts[ROBOT_FILES["mjcf"]] = to_mjcf(model, units, **_mjcf_options(args, model))
    if "urdf" in formats:  # URDF has no springs: the model file goes beside it
        texts["prb_model.json"] = Path(args.model).read_text(encoding="utf-8")
    if "casadi" in formats:  # checks the destination first; all files or none, the robot files included
        return export_casadi(model, args.out, extra_files=texts)
    check_output_dir(args.out, list(texts))
    files = {name: text.encode() for name, text in texts.items()}
    # the folder then holds this export alone: an earlier export's C code or other formats go (issue 31)
    return commit_files(args.out, files, remove=lambda out: stale_export_files(out, files))


def _report(args, written: dict, formats: tuple, c_name: str, note: str | None = None) -> int:
    """The paths written on stdout; with the C export, ``note`` and how to compile it on stderr."""
    for path in written.values():
        print(path)
    if "casadi" in formats:
        if note:
            say(args, note)
        say(args, f"prbcas: compile with: cc -O2 -c {Path(args.out) / (c_name + '.c')}")
    return EXIT_OK
