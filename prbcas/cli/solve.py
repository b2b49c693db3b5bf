"""``prbcas solve CONFIG --wrench W...``: the continuum tip pose under one tip wrench, as JSON on stdout.

A planar config (``[beam]``, :mod:`prbcas.io.config`) takes ``--wrench FX FY M`` (N, N, N*mm) and is
solved by :func:`prbcas.solve_beam`; a spatial one (``[member] kind = "spatial"``,
:mod:`prbcas.spatial.config`) takes ``--wrench FX FY FZ MX MY MZ`` (N, N*mm) and is solved by
:func:`prbcas.spatial.solve_rod`. Exit code 0 on success; 1 when the solve failed, after printing
the JSON (with its status) and one line on stderr.
"""

from __future__ import annotations

import sys

import numpy as np

from .. import cli  # the package: solve_beam is looked up on it, where a test may replace it
from ..core.status import Status
from ..io.config import ConfigError, load_config
from ..io.export import dumps
from ..planar.buckling import buckling_load_factor
from ..spatial.config import load_spatial_config
from ..spatial.solve import solve_rod
from .common import EXIT_FAILED, EXIT_OK, UsageError, add_solver_option, finite_float, is_spatial_config, report


def add_parser(subparsers, parents) -> None:
    """Register ``solve`` on the ``prbcas`` subparsers."""
    p = subparsers.add_parser("solve", parents=parents, help="continuum tip pose under one wrench (JSON)",
                              description="Solve the continuum model of CONFIG's beam under one tip wrench; "
                              "print JSON.")
    p.add_argument("config", metavar="CONFIG", help="TOML config file")
    p.add_argument("--wrench", nargs="+", type=finite_float, required=True, metavar="W",
                   help="tip wrench: FX FY M (N, N, N*mm) for a planar member, FX FY FZ MX MY MZ for a spatial one")
    add_solver_option(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """``prbcas solve``: the planar or the spatial solve, by the member kind of CONFIG."""
    return spatial(args) if is_spatial_config(args.config) else planar(args)


def planar(args) -> int:
    """The beam's tip pose [x, y, theta] (mm, mm, rad) under [FX, FY, M]."""
    if len(args.wrench) != 3:
        raise UsageError(f"--wrench takes 3 numbers FX FY M (N, N, N*mm) for a planar member, got {len(args.wrench)}")
    cfg = load_config(args.config)
    solver = args.solver or cfg.solver
    sol = cli.solve_beam(cfg.beam, args.wrench, mesh=cfg.mesh, solver=solver, **cfg.along_keywords())
    out = {
        **_outcome(sol),
        "tip": [float(v) for v in sol.tip],
        "solver_status": sol.solver_status,
        "units": {"tip": ["mm", "mm", "rad"], "wrench": ["N", "N", "N*mm"]},
    }
    hint = instability_hint(cfg, sol) if sol.status is Status.UNSTABLE else None
    if hint:
        out["hint"] = hint
    return _print(out, sol, hint)


def spatial(args) -> int:
    """``prbcas solve CONFIG --wrench FX FY FZ MX MY MZ``: the rod's tip position and rotation."""
    cfg = load_spatial_config(args.config)
    wrench = list(args.wrench or [])
    if len(wrench) != 6:
        raise ConfigError(f"a spatial member takes --wrench FX FY FZ MX MY MZ (N, N*mm): six numbers, got "
                          f"{len(wrench)}")
    sol = solve_rod(cfg.rod, wrench, mesh=cfg.mesh, solver=getattr(args, "solver", None) or cfg.solver,
                    **cfg.along_keywords())
    out = {
        **_outcome(sol),
        "tip_position": [float(v) for v in sol.tip_position],
        "tip_rotation": [[float(v) for v in row] for row in sol.tip_rotation],
        "units": {"tip_position": "mm", "tip_rotation": "columns d1 d2 d3 in the base frame",
                  "wrench": ["N", "N", "N", "N*mm", "N*mm", "N*mm"]},
    }
    if not sol.success:  # no numbers from a failed solve
        out["tip_position"] = out["tip_rotation"] = None
    return _print(out, sol)


def _outcome(sol) -> dict:
    """The entries of the JSON that a planar and a spatial solution share (the keys are written sorted)."""
    return {"success": bool(sol.success), "status": str(sol.status), "message": str(sol.message),
            "iterations": int(sol.iterations), "solver": str(sol.solver), "wrench": [float(v) for v in sol.wrench]}


def _print(out: dict, sol, hint: str | None = None) -> int:
    """The JSON on stdout; for a failed solve, its status (and the hint) on stderr and exit code 1."""
    sys.stdout.write(dumps(out))
    if sol.success:
        return EXIT_OK
    report(f"the continuum solve failed: {sol.status} ({sol.message})")
    if hint:
        report(hint)
    return EXIT_FAILED


def instability_hint(cfg, sol) -> str:
    """What a user should know when only an unstable equilibrium was found."""
    w = sol.wrench
    lam = buckling_load_factor(cfg.beam, w, cfg.mesh)
    if lam is not None and lam < 1:
        lateral = 1e-3 * float(np.abs(w).max())
        return (f"the load exceeds the buckling load of this member, {lam * np.hypot(w[0], w[1]):.4g} N "
                f"({lam:.3g} times the load given): the unloaded shape is an equilibrium under this wrench but an "
                "unstable one, and the solvers stay on it, between two symmetric buckled branches; a small lateral "
                f"force selects one, e.g. --wrench {w[0]:g} {lateral:g} {w[2]:g} (or {-lateral:g} for the other)")
    return ("the load lies beyond a stability (buckling) limit on the branch followed from the unloaded shape; a "
            "small change of the wrench, e.g. a small lateral force, may select a stable, buckled branch")
