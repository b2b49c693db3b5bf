"""The ``prbcas`` command: solve, fit, export and reproduce from the shell.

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
half-written. Every error is one line on stderr, never a traceback. Progress bars go to stderr and
are off with ``--quiet`` or when stderr is not a terminal.
"""

from __future__ import annotations

import argparse
import re
import signal
import sys
import threading
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

from . import reproduce
from .core.limits import MAX_DOF
from .core.status import Status
from .estimation.command import add_estimate_parser
from .io.config import ConfigError, load_config
from .io.export import (
    C_NAME,
    EXPORT_FORMATS,
    FUNCTION_NAMES,
    check_writable_dir,
    dumps,
    export_model,
    model_document,
    read_model,
    robot_model_texts,
)
from .io.files import check_output_dir, commit_files
from .planar.buckling import buckling_load_factor
from .planar.fit import FitError, FitWarning, fit_prb
from .planar.metrics import ERROR_KEYS, evaluate
from .planar.solve import solve_beam, solve_beams
from .reproduce import STUDIES, STUDY_NEEDS  # noqa: F401  (the registry, also read as cli.STUDIES)
from .spatial import command as spatial_command

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_WRITE, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


class UsageError(Exception):
    """An input error reported as one line with exit code 2."""


class Interrupted(KeyboardInterrupt):
    """Ctrl-C was pressed (possibly swallowed by CasADi on the way): stop before writing anything."""


#: What argparse must read as a (negative) number rather than an option.
NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2) instead of the usage block.

    Any number, also in exponent notation (``-1e-3``) or ``-inf``/``-nan``, is read as a value, not as
    an option: argparse's own test only knows ``-1`` and ``-0.001``.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message):
        raise UsageError(f"{message} (see '{self.prog} --help')")


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("prbcas")
    except Exception:  # not installed (running from a bare checkout)
        return "unknown"


def studies_dir() -> Path:
    """The ``studies/`` folder of the checkout the package was imported from."""
    import prbcas

    return Path(prbcas.__file__).resolve().parent.parent / "studies"


def _show_progress(args) -> bool:
    return not args.quiet and sys.stderr.isatty()


def _say(args, text: str) -> None:
    if not args.quiet:
        print(text, file=sys.stderr)


# -- solve ----------------------------------------------------------------------------------------
def _cmd_solve(args) -> int:
    if spatial_command.is_spatial_config(args.config):  # [member] kind = "spatial": the rod (prbcas.spatial)
        return spatial_command.solve(args)
    if len(args.wrench) != 3:
        raise UsageError(f"--wrench takes 3 numbers FX FY M (N, N, N*mm) for a planar member, got {len(args.wrench)}")
    cfg = load_config(args.config)
    solver = args.solver or cfg.solver
    sol = solve_beam(cfg.beam, args.wrench, mesh=cfg.mesh, solver=solver)
    out = {
        "tip": [float(v) for v in sol.tip],
        "success": bool(sol.success),
        "status": str(sol.status),
        "solver_status": sol.solver_status,
        "message": str(sol.message),
        "iterations": int(sol.iterations),
        "solver": str(sol.solver),
        "wrench": [float(v) for v in sol.wrench],
        "units": {"tip": ["mm", "mm", "rad"], "wrench": ["N", "N", "N*mm"]},
    }
    hint = _instability_hint(cfg, sol) if sol.status is Status.UNSTABLE else None
    if hint:
        out["hint"] = hint
    sys.stdout.write(dumps(out))
    if not sol.success:
        print(f"prbcas: the continuum solve failed: {sol.status} ({sol.message})", file=sys.stderr)
        if hint:
            print(f"prbcas: {hint}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _instability_hint(cfg, sol) -> str:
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


# -- fit ------------------------------------------------------------------------------------------
def _fit_document_extra(cfg, sol, errors: dict) -> dict:
    counts = {k: errors[k] for k in ("n_loads", "n_used", "n_failed_continuum", "n_failed_equilibrium")}
    return {
        "errors": {k: errors[k] for k in ERROR_KEYS},
        "error_normalisers": errors["normalisers"],
        "counts": counts,
        "beam": cfg.beam.to_dict(),
        "loads": {**cfg.load_spec, "n_loads": len(cfg.loads),
                  "max_abs": [float(v) for v in cfg.loads.max_abs]},
        "mesh": {"intervals": cfg.mesh.intervals, "degree": cfg.mesh.degree},
        "solver": cfg.solver,
        "config": Path(cfg.source).name,
        "versions": {"prbcas": _version(), "casadi": ca.__version__},
        "method": "decoupled (Algorithm 2): IK from the continuum shape (Eq. 10), stiffness by Eq. (14)"
                  + (", chord links" if cfg.links == "chord" else ""),
        "error_units": "percent (Eq. 16; see prbcas.planar.metrics)",
    }


def _table(rows) -> str:
    """The table ``prbcas fit`` prints: stiffness, Eq. (16) errors and the loads each DoF's means leave out."""
    head = ["DoF", "k1", "k2", "k_n", "e_x", "e_y", "e_theta", "e_fx", "e_fy", "e_m", "left_out", "file"]
    lines = [head]
    for n, model, errs, path in rows:
        k = model.stiffness
        lines.append([str(n), f"{k[0]:.6g}", f"{k[1]:.6g}" if n > 1 else "-", f"{k[-1]:.6g}"]
                     + [_error_cell(errs[key]) for key in ERROR_KEYS]
                     + [f"{errs['n_failed_continuum']}+{errs['n_failed_equilibrium']}", path.name])
    widths = [max(len(r[i]) for r in lines) for i in range(len(head))]
    text = ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in lines]
    text.insert(1, "  ".join("-" * w for w in widths))
    text.append("stiffness in N*mm/rad (1 N*m/rad = 1000 N*mm/rad); errors in percent (Eq. 16)")
    n_loads = rows[0][2]["n_loads"] if rows else 0
    text.append(f"left_out: loads left out of the error means, continuum failures + chain-equilibrium failures, "
                f"of {n_loads} loads")
    return "\n".join(text)


def _error_cell(value) -> str:
    """An Eq. (16) error as printed: 4 decimals, or "—" for one that does not apply (evaluate gives None:
    its load component never occurs in the load set)."""
    if value is None:
        return "—"
    return value if isinstance(value, str) else f"{value:.4f}"


def _cmd_fit(args) -> int:
    if spatial_command.is_spatial_config(args.config):
        return spatial_command.fit(args)
    cfg = load_config(args.config)
    dofs = list(dict.fromkeys(args.dof)) if args.dof else cfg.dof
    lengths = cfg.lengths
    if lengths is not None and (len(dofs) != 1 or dofs[0] != len(lengths)):
        raise UsageError(f"--dof {' '.join(map(str, dofs))} does not match the {len(lengths)} prb.lengths "
                         f"of {cfg.source}; drop --dof or the lengths")
    solver = args.solver or cfg.solver
    cfg.solver = solver
    names = {n: f"prb_n{n}.json" for n in dofs}
    out = check_output_dir(args.out, names.values())  # before any solve; creates nothing
    _say(args, f"prbcas: solving {len(cfg.loads)} loads on {cfg.beam!r}")
    sol = solve_beams(cfg.beam, cfg.loads, mesh=cfg.mesh, solver=solver, progress=_show_progress(args))
    if sol.n_failed == len(sol):
        print(f"prbcas: all {len(sol)} continuum solves failed ({sorted(set(map(str, sol.status)))[0]}: "
              f"{sol.messages[0]}); "
              "nothing written", file=sys.stderr)
        return EXIT_FAILED
    if args.links:
        cfg.links = args.links
    try:
        with warnings.catch_warnings():  # a poor fit is reported below from model.info, once per model
            warnings.simplefilter("ignore", FitWarning)
            if lengths is not None:
                models = [fit_prb(cfg.beam, dof=dofs[0], lengths=lengths, solution=sol, links=cfg.links)]
            else:
                models = fit_prb(cfg.beam, dof=dofs, solution=sol, links=cfg.links)
    except FitError as exc:  # the fit has no answer for these loads: a failure, not a usage error
        print(f"prbcas: the fit failed: {' '.join(str(exc).split())}; nothing written", file=sys.stderr)
        return EXIT_FAILED
    for model in models:
        if "fit_warning" in model.info:
            print(f"prbcas: warning: {model.info['fit_warning']}", file=sys.stderr)
    rows = []
    failed_eq = []
    iterator = zip(dofs, models)
    if _show_progress(args):
        from tqdm import tqdm

        iterator = tqdm(list(iterator), desc="evaluate", unit="model", leave=False, file=sys.stderr)
    notes: dict = {}
    documents = {}
    for n, model in iterator:
        with warnings.catch_warnings(record=True) as caught:  # shown once each, as prbcas lines, below the table
            warnings.simplefilter("always")
            errs = evaluate(model, cfg.beam, solution=sol)
        for w in caught:
            notes.setdefault(str(w.message), []).append(n)
        documents[names[n]] = dumps(model_document(model, **_fit_document_extra(cfg, sol, errs))).encode()
        rows.append((n, model, errs, out / names[n]))
        if errs["n_failed_equilibrium"]:
            failed_eq.append((n, errs["n_failed_equilibrium"]))
    _write_all(args, out, documents)
    print(_table(rows))
    for text, dofs_warned in notes.items():
        print(f"prbcas: warning ({'/'.join(map(str, dofs_warned))}-DoF): {text}", file=sys.stderr)
    status = EXIT_OK
    if sol.n_failed:
        print(f"prbcas: {sol.n_failed} of {len(sol)} continuum solves failed; the models were fitted and "
              f"evaluated on the other {len(sol) - sol.n_failed}", file=sys.stderr)
        status = EXIT_FAILED
    for n, count in failed_eq:
        print(f"prbcas: the {n}-DoF chain equilibrium failed for {count} of {len(sol) - sol.n_failed} loads; "
              "they are left out of its position errors", file=sys.stderr)
        status = EXIT_FAILED
    return status


# -- export ---------------------------------------------------------------------------------------
def _cmd_export(args) -> int:
    if spatial_command.is_spatial_model(args.model):  # a model file of prbcas.spatial ("kind": "spatial-prb")
        return spatial_command.export(args)
    model = read_model(args.model)
    formats = EXPORT_FORMATS if args.format == "all" else (args.format,)
    if args.units != "mm" and formats == ("casadi",):
        raise UsageError("--units applies to --format mjcf, urdf or all (the .casadi/C export is in mm, N, N*mm)")
    texts = robot_model_texts(model, formats, args.units)  # every file built before any is written
    if "urdf" in formats:  # URDF has no springs: the model file goes beside it
        texts["prb_model.json"] = Path(args.model).read_text(encoding="utf-8")
    if "casadi" in formats:  # checks the destination first; all files or none, the robot files included
        written = export_model(model, args.out, extra_files=texts)
    else:
        check_output_dir(args.out, list(texts))
        written = commit_files(args.out, {name: text.encode() for name, text in texts.items()})
    missing = [name for name in FUNCTION_NAMES if name not in written] if "casadi" in formats else []
    for path in written.values():
        print(path)
    if "casadi" not in formats:
        return EXIT_OK
    if missing:
        _say(args, f"prbcas: {', '.join(missing)} not exported: a {model.dof}-DoF chain has a singular "
                   "3x3 tip compliance")
    _say(args, f"prbcas: compile with: cc -O2 -c {Path(args.out) / (C_NAME + '.c')}")
    return EXIT_OK


# -- reproduce ------------------------------------------------------------------------------------
def _cmd_reproduce(args) -> int:
    folder = studies_dir()
    names, paths = reproduce.select(folder, args.name)  # ValueError (exit 2) for a missing folder or script
    if args.out is not None:
        check_writable_dir(args.out)
    with reproduce.studies_output(args.out):
        failed = reproduce.run_studies(names, paths, args.quick, _show_progress(args), lambda t: _say(args, t))
    if failed:
        print(f"prbcas: {len(failed)} of {len(names)} studies failed: {', '.join(failed)}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


# -- parser ---------------------------------------------------------------------------------------
def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {value}")
    return value


def _dof(text: str) -> int:
    value = _positive_int(text)
    if value > MAX_DOF:
        raise argparse.ArgumentTypeError(f"must be an integer in [1, {MAX_DOF}] (prbcas.core.limits.MAX_DOF), "
                                         f"got {value}")
    return value


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not np.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of the ``prbcas`` command."""
    common = _Parser(add_help=False)
    common.add_argument("-q", "--quiet", action="store_true", help="no progress bars or notes on stderr")
    parser = _Parser(prog="prbcas", description="Pseudo-rigid-body models of highly flexible members "
                     "(Molaei, Aghdam, Dargahi: A Versatile Pseudo-Rigid Body Modeling Method).")
    parser.add_argument("--version", action="version", version=f"prbcas {_version()} (casadi {ca.__version__})")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser("solve", parents=[common], help="continuum tip pose under one wrench (JSON)",
                       description="Solve the continuum model of CONFIG's beam under one tip wrench; print JSON.")
    p.add_argument("config", metavar="CONFIG", help="TOML config file")
    p.add_argument("--wrench", nargs="+", type=_finite_float, required=True, metavar="W",
                   help="tip wrench: FX FY M (N, N, N*mm) for a planar member, FX FY FZ MX MY MZ for a spatial one")
    p.add_argument("--solver", choices=("newton", "ipopt"), help="override [solver] solver")
    p.set_defaults(func=_cmd_solve)

    p = sub.add_parser("fit", parents=[common], help="fit PRB models (Algorithm 2), write prb_n{N}.json",
                       description="Solve the continuum model for every load of CONFIG once, fit an n-DoF PRB "
                       "model per DoF (Algorithm 2) and write DIR/prb_n{N}.json with its Eq. (16) errors.")
    p.add_argument("config", metavar="CONFIG", help="TOML config file")
    p.add_argument("--dof", nargs="+", type=_dof, metavar="N",
                   help=f"DoF(s) in [1, {MAX_DOF}], overriding [prb] dof")
    p.add_argument("--out", default=".", metavar="DIR", help="output directory (default: current)")
    p.add_argument("--solver", choices=("newton", "ipopt"), help="override [solver] solver")
    p.add_argument("--links", choices=("arc", "chord"), help="link lengths: arc (the paper's) or unloaded chords; "
                   "overrides [prb] links")
    p.set_defaults(func=_cmd_fit)

    p = sub.add_parser("export", parents=[common], help="write .casadi files and C code of a fitted model",
                       description="Export MODEL.json as prb_fk, prb_jacobian, prb_equilibrium_residual and "
                       "prb_cartesian_stiffness: .casadi files and one prb_model.c with prb_model.h.")
    p.add_argument("model", metavar="MODEL.json", help="a model file written by 'prbcas fit'")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--format", choices=(*EXPORT_FORMATS, "all"), default="casadi",
                   help="casadi (default): .casadi + C; mjcf: prb_model.xml (MuJoCo); urdf: prb_model.urdf "
                   "+ prb_model.json; all: every format")
    p.add_argument("--units", choices=("mm", "si"), default="mm",
                   help="units of the MJCF/URDF files: mm (mm, N, N*mm/rad, default) or si (m, N, N*m/rad)")
    p.set_defaults(func=_cmd_export)

    add_estimate_parser(sub, parents=[common])

    p = sub.add_parser("reproduce", parents=[common], help="run the paper's case studies (studies/*.py)",
                       description="Run the case-study scripts of the checkout's studies/ folder.")
    p.add_argument("name", nargs="?", default="all", choices=[*STUDIES, "all"], metavar="NAME",
                   help="one of " + ", ".join([*STUDIES, "all"]) + " (default: all)")
    p.add_argument("--quick", action="store_true", help="reduced load sets and DoFs (a smoke run)")
    p.add_argument("--out", metavar="DIR", help="write tables to DIR/results and figures to DIR/figures "
                   "(default: studies/results/ and figures/; with --quick studies/results/quick/)")
    p.set_defaults(func=_cmd_reproduce)
    return parser


def _write_all(args, out, files: dict) -> None:
    """Write the output files all together (or none), unless Ctrl-C was pressed meanwhile."""
    if args.interrupted:  # an interrupt that CasADi turned into a failed solve: write nothing
        raise Interrupted()
    commit_files(out, files)


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _write_error(exc: OSError) -> str:
    what = exc.strerror or _one_line(exc)  # (the file name would be a staging file, already removed)
    return f"could not write the output: {what}; nothing was written and any previous files are unchanged"


def _handle_interrupts(flag: list):
    """Install a SIGINT handler that records the interrupt; returns the previous handler (or None).

    The first Ctrl-C raises KeyboardInterrupt and is recorded, so that whatever exception CasADi
    turns it into on the way (a failed solve, a RuntimeError, a None result) still ends as an
    interrupt; later ones are ignored so the clean-up (removing staged files) can finish.
    """
    if threading.current_thread() is not threading.main_thread():
        return None

    def on_interrupt(signum, frame):
        if flag:
            return
        flag.append(signum)
        raise Interrupted()

    return signal.signal(signal.SIGINT, on_interrupt)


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
        if interrupted or isinstance(exc, KeyboardInterrupt):
            print("prbcas: interrupted; nothing was written", file=sys.stderr)
            return EXIT_INTERRUPTED
        if isinstance(exc, (UsageError, ConfigError, ValueError)):
            # input validated by the library (a config, a model file, a wrench, lengths, a path, ...)
            print(f"prbcas: error: {_one_line(exc)}", file=sys.stderr)
            return EXIT_USAGE
        if isinstance(exc, OSError):
            print(f"prbcas: error: {_write_error(exc)}", file=sys.stderr)
            return EXIT_WRITE
        if isinstance(exc, (RecursionError, MemoryError)):
            print(f"prbcas: error: the input is too large or too deeply nested to process ({type(exc).__name__})",
                  file=sys.stderr)
            return EXIT_USAGE
        raise
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


if __name__ == "__main__":
    sys.exit(main())
