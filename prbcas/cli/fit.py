"""``prbcas fit CONFIG [--dof N ...] [--out DIR] [--links arc|chord] [--plot]``: Algorithm 2, a model file per DoF.

The continuum model is solved once for every load of CONFIG; an n-DoF PRB model is fitted per DoF by
the decoupled method (Algorithm 2: joint angles by the inverse kinematics of Eq. 10, stiffness by
Eq. 14) and evaluated by its errors (Eq. 16); DIR/prb_n{N}.json is written for each, all files or
none, and a table printed; with ``--plot`` also DIR/prb_n{N}.png (planar members). A planar config
uses :func:`prbcas.fit_prb` and :func:`prbcas.evaluate`, a spatial one :func:`prbcas.spatial.fit_prb`
and :func:`prbcas.spatial.evaluate` (Algorithm 2 in 3D). Exit code 1 when some loads failed (the
models are fitted and evaluated on the others) or the
fit has no answer (nothing written).
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import casadi as ca

from .. import cli  # the package: solve_beams, fit_prb and evaluate are looked up on it (tests replace them)
from ..core.limits import MAX_DOF
from ..io.config import ConfigError, load_config
from ..io.export import dumps, model_document
from ..io.files import check_output_dir
from ..planar.fit import FitError, FitWarning
from ..planar.metrics import ERROR_KEYS
from ..spatial import fit as spatial_fit
from ..spatial import metrics as spatial_metrics
from ..spatial.config import load_spatial_config
from ..spatial.export import spatial_model_document
from ..spatial.solve import solve_rods
from .common import (
    EXIT_FAILED,
    EXIT_OK,
    UsageError,
    add_solver_option,
    dof_count,
    is_spatial_config,
    one_line,
    report,
    say,
    show_progress,
    version,
    write_all,
)

#: At most this many loads are drawn by ``--plot`` (evenly spaced through the load set).
PLOT_LOADS = 12

#: The library's hint about an argument of :func:`prbcas.spatial.fit_prb` that a config has no key for.
_API_ONLY_HINT = ", or pass undetermined='continuum'"


def add_parser(subparsers, parents) -> None:
    """Register ``fit`` on the ``prbcas`` subparsers."""
    p = subparsers.add_parser("fit", parents=parents, help="fit PRB models (Algorithm 2), write prb_n{N}.json",
                              description="Solve the continuum model for every load of CONFIG once, fit an n-DoF "
                              "PRB model per DoF (Algorithm 2) and write DIR/prb_n{N}.json with its Eq. (16) errors.")
    p.add_argument("config", metavar="CONFIG", help="TOML config file")
    p.add_argument("--dof", nargs="+", type=dof_count, metavar="N",
                   help=f"DoF(s) in [1, {MAX_DOF}], overriding [prb] dof")
    p.add_argument("--out", default=".", metavar="DIR", help="output directory (default: current)")
    add_solver_option(p)
    p.add_argument("--links", choices=("arc", "chord"), help="link lengths: arc (the paper's) or unloaded chords; "
                   "overrides [prb] links")
    p.add_argument("--plot", action="store_true",
                   help=f"also write DIR/prb_n{{N}}.png per DoF: the chain at its equilibria over the continuum "
                   f"shapes (prbcas.plotting.plot_model; at most {PLOT_LOADS} loads, evenly spread in tip angle); "
                   "planar members")
    p.set_defaults(func=run)


def run(args) -> int:
    """``prbcas fit``: the planar or the spatial fit, by the member kind of CONFIG."""
    return spatial(args) if is_spatial_config(args.config) else planar(args)


def planar(args) -> int:
    """Fit, evaluate and write the planar models of a ``[beam]`` config."""
    cfg = load_config(args.config)
    dofs, names, out = _prepare(args, cfg)
    say(args, f"prbcas: solving {len(cfg.loads)} loads on {cfg.beam!r}")
    sol = cli.solve_beams(cfg.beam, cfg.loads, mesh=cfg.mesh, solver=cfg.solver, progress=show_progress(args))
    if sol.n_failed == len(sol):
        return _all_failed(sol, sorted(set(map(str, sol.status)))[0])
    if args.links:
        cfg.links = args.links
    try:
        with warnings.catch_warnings():  # a poor fit is reported below from model.info, once per model
            warnings.simplefilter("ignore", FitWarning)
            if cfg.lengths is not None:
                models = [cli.fit_prb(cfg.beam, dof=dofs[0], lengths=cfg.lengths, solution=sol, links=cfg.links)]
            else:
                models = cli.fit_prb(cfg.beam, dof=dofs, solution=sol, links=cfg.links)
    except FitError as exc:  # the fit has no answer for these loads: a failure, not a usage error
        return _fit_failed(exc)
    for model in models:
        if "fit_warning" in model.info:
            report(f"warning: {model.info['fit_warning']}")
    evaluated, notes = _evaluate_planar(args, cfg, sol, dofs, models)
    write_all(args, out, {names[n]: dumps(model_document(model, **_planar_extra(cfg, errs))).encode()
                          for n, model, errs in evaluated})
    print(_planar_table([(n, model, errs, out / names[n]) for n, model, errs in evaluated]))
    if getattr(args, "plot", False):
        _plot_planar(args, cfg, sol, evaluated, out)
    for text, dofs_warned in notes.items():
        report(f"warning ({'/'.join(map(str, dofs_warned))}-DoF): {text}")
    return _report_failures(sol, [(n, errs["n_failed_equilibrium"], len(sol) - sol.n_failed)
                                  for n, _, errs in evaluated], "DoF")


def spatial(args) -> int:
    """Fit, evaluate and write the spatial models of a ``[member] kind = "spatial"`` config."""
    if getattr(args, "links", None) == "chord":
        raise UsageError(f"--links chord applies to planar members only: {args.config} describes a spatial member, "
                         "whose PRB links are the arc lengths between its joints; drop --links")
    if getattr(args, "plot", False):
        raise UsageError(f"--plot draws planar members only: {args.config} describes a spatial member; drop --plot")
    cfg = load_spatial_config(args.config)
    dofs, names, out = _prepare(args, cfg)
    say(args, f"prbcas: solving {len(cfg.loads)} loads on {cfg.rod!r}")
    sol = solve_rods(cfg.rod, cfg.loads, mesh=cfg.mesh, solver=cfg.solver)
    if sol.n_failed == len(sol):
        return _all_failed(sol, f"{sol.status[0]}")
    try:
        models = spatial_fit.fit_prb(cfg.rod, dof=dofs if cfg.lengths is None else dofs[0], lengths=cfg.lengths,
                                     solution=sol)
    except ValueError as exc:  # FitError included: no answer for these loads (the input was checked above)
        return _fit_failed(exc)
    models = models if isinstance(models, list) else [models]
    # every model evaluated before any file is written, so a failure leaves no half-written set
    evaluated = [(n, model, spatial_metrics.evaluate(model, cfg.rod, solution=sol)) for n, model in zip(dofs, models)]
    write_all(args, out, {names[n]: dumps(spatial_model_document(model, **_spatial_extra(cfg, errs))).encode()
                          for n, model, errs in evaluated})
    print(_spatial_table([(n, model, errs, out / names[n]) for n, model, errs in evaluated]))
    return _report_failures(sol, [(n, errs["n_failed_equilibrium"], errs["n_loads"] - errs["n_failed_continuum"])
                                  for n, _, errs in evaluated], "joint")


def _plot_planar(args, cfg, sol, evaluated, out: Path) -> None:
    """DIR/prb_n{N}.png per model (``--plot``), written by :func:`prbcas.plotting.save`; paths on stderr."""
    from .. import plotting

    for n, model, _ in evaluated:
        fig, ax = plotting.figure(aspect=0.75)
        plotting.plot_model(model, ax=ax, solution=sol, max_loads=PLOT_LOADS)
        ax.set_title(f"{cfg.beam.name or 'member'}: {n}-DoF PRB model, {ax.get_title()}")
        say(args, f"prbcas: wrote {plotting.save(fig, out / f'prb_n{n}.png')}")


def _evaluate_planar(args, cfg, sol, dofs, models) -> tuple[list, dict]:
    """[(DoF, model, its Eq. 16 errors)] and the warnings raised meanwhile, text -> the DoFs that raised it."""
    iterator = zip(dofs, models)
    if show_progress(args):
        from tqdm import tqdm

        iterator = tqdm(list(iterator), desc="evaluate", unit="model", leave=False, file=sys.stderr)
    notes: dict = {}
    evaluated = []
    for n, model in iterator:
        with warnings.catch_warnings(record=True) as caught:  # shown once each, as prbcas lines, below the table
            warnings.simplefilter("always")
            errs = cli.evaluate(model, cfg.beam, solution=sol)
        for w in caught:
            notes.setdefault(str(w.message), []).append(n)
        evaluated.append((n, model, errs))
    return evaluated, notes


# -- the steps both member kinds take ----------------------------------------------------------------
def _prepare(args, cfg) -> tuple[list, dict, Path]:
    """(DoFs, their file names, the output folder), all checked before any solve; creates nothing.

    ``--dof`` overrides ``[prb] dof``; ``[prb] lengths`` fix one DoF; ``--solver`` overrides
    ``[solver] solver`` (in ``cfg``).
    """
    dofs = list(dict.fromkeys(args.dof)) if getattr(args, "dof", None) else cfg.dof
    lengths = cfg.lengths
    if lengths is not None and (len(dofs) != 1 or dofs[0] != len(lengths)):
        raise ConfigError(f"--dof {' '.join(map(str, dofs))} does not match the {len(lengths)} prb.lengths of "
                          f"{cfg.source}; drop --dof or the lengths")
    cfg.solver = getattr(args, "solver", None) or cfg.solver
    names = {n: f"prb_n{n}.json" for n in dofs}
    figures = [f"prb_n{n}.png" for n in dofs] if getattr(args, "plot", False) else []
    return dofs, names, check_output_dir(args.out, [*names.values(), *figures])


def _all_failed(sol, status: str) -> int:
    report(f"all {len(sol)} continuum solves failed ({status}: {sol.messages[0]}); nothing written")
    return EXIT_FAILED


def _fit_failed(exc: Exception) -> int:
    report(f"the fit failed: {one_line(exc).replace(_API_ONLY_HINT, '')}; nothing written")
    return EXIT_FAILED


def _report_failures(sol, failed_equilibria, chain: str) -> int:
    """One line per kind of failed load; exit code 1 if any. ``failed_equilibria``: (DoF, count, of)."""
    status = EXIT_OK
    if sol.n_failed:
        report(f"{sol.n_failed} of {len(sol)} continuum solves failed; the models were fitted and evaluated on "
               f"the other {len(sol) - sol.n_failed}")
        status = EXIT_FAILED
    for n, count, of in failed_equilibria:
        if count:
            report(f"the {n}-{chain} chain equilibrium failed for {count} of {of} loads; they are left out of its "
                   "position errors")
            status = EXIT_FAILED
    return status


def _shared_extra(cfg, errors: dict, error_keys, counts=()) -> dict:
    """The provenance and errors of a model file that both member kinds write."""
    return {
        "errors": {k: errors[k] for k in error_keys},
        "error_normalisers": errors["normalisers"],
        "counts": {k: errors[k] for k in ("n_loads", "n_used", "n_failed_continuum", "n_failed_equilibrium",
                                          *counts)},
        "mesh": {"intervals": cfg.mesh.intervals, "degree": cfg.mesh.degree},
        "solver": cfg.solver,
        "config": Path(cfg.source).name,
    }


def _planar_extra(cfg, errors: dict) -> dict:
    return {
        **_shared_extra(cfg, errors, ERROR_KEYS),
        "beam": cfg.beam.to_dict(),
        "loads": {**cfg.load_spec, "n_loads": len(cfg.loads), "max_abs": [float(v) for v in cfg.loads.max_abs]},
        "versions": {"prbcas": version(), "casadi": ca.__version__},
        "method": "decoupled (Algorithm 2): IK from the continuum shape (Eq. 10), stiffness by Eq. (14)"
                  + (", chord links" if cfg.links == "chord" else ""),
        "error_units": "percent (Eq. 16; see prbcas.planar.metrics)",
    }


def _spatial_extra(cfg, errors: dict) -> dict:
    return {
        **_shared_extra(cfg, errors, spatial_metrics.ERROR_KEYS, ("n_unstable",)),
        "errors_deg": {"e_dir_deg": errors["e_dir_deg"], "e_rot_deg": errors["e_rot_deg"]},
        "rod": cfg.rod.to_dict(),
        "loads": {**cfg.load_spec, "n_loads": len(cfg.loads)},
        "versions": {"casadi": ca.__version__},
        "method": "decoupled (Algorithm 2 in 3D): IK from the rod's shape (3D Eq. 10), stiffness by the 3D Eq. (14)",
        "error_units": "percent (prbcas.spatial.metrics)",
    }


# -- the table ----------------------------------------------------------------------------------------
def _planar_table(rows) -> str:
    """Stiffness, Eq. (16) errors and the loads each DoF's means leave out; ``rows``: (DoF, model, errors, path)."""
    head = ["DoF", "k1", "k2", "k_n", *ERROR_KEYS, "left_out", "file"]
    cells = [[str(n), f"{model.stiffness[0]:.6g}", f"{model.stiffness[1]:.6g}" if n > 1 else "-",
              f"{model.stiffness[-1]:.6g}", *(error_cell(errs[key]) for key in ERROR_KEYS),
              f"{errs['n_failed_continuum']}+{errs['n_failed_equilibrium']}", path.name]
             for n, model, errs, path in rows]
    n_loads = rows[0][2]["n_loads"] if rows else 0
    return _layout(head, cells, [
        "stiffness in N*mm/rad (1 N*m/rad = 1000 N*mm/rad); errors in percent (Eq. 16)",
        f"left_out: loads left out of the error means, continuum failures + chain-equilibrium failures, "
        f"of {n_loads} loads"])


def _spatial_table(rows) -> str:
    """The first joint's stiffness about d1, d2 and the twist, and the errors of each DoF."""
    keys = spatial_metrics.ERROR_KEYS
    head = ["DoF", "k_d1 (joint 1)", "k_d2 (joint 1)", "k_twist (joint 1)", *keys, "file"]
    cells = [[str(n), *(f"{k:.6g}" for k in model.stiffness[0]), *(error_cell(errs[key]) for key in keys), path.name]
             for n, model, errs, path in rows]
    return _layout(head, cells, ["stiffness in N*mm/rad; errors in percent (prbcas.spatial.evaluate)"])


def _layout(head: list, cells: list, notes: list) -> str:
    """Right-aligned columns under ``head`` and a rule, then the ``notes`` lines."""
    lines = [head, *cells]
    widths = [max(len(r[i]) for r in lines) for i in range(len(head))]
    text = ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in lines]
    text.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(text + notes)


def error_cell(value) -> str:
    """An error as printed: 4 decimals, or "—" for one that does not apply (evaluate gives None:
    its load component never occurs in the load set)."""
    if value is None:
        return "—"
    return value if isinstance(value, str) else f"{value:.4f}"
