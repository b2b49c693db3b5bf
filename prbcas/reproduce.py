"""``prbcas reproduce``: the registry of study scripts and how they are run.

Each study is a module of the checkout's ``studies`` package (``studies/NAME.py``, also run as
``python -m studies.NAME``) with a ``main(quick=False, progress=True)`` function (paper Section
V-A … V-E, and the extensions). They are imported as ``studies.NAME`` from the checkout the
package was imported from (:func:`studies_package`), run one after the other, and a study that
crashes or returns non-zero is reported and counted without stopping the others. Studies that need
an optional extra are skipped with a notice where it is not installed.
"""

from __future__ import annotations

import importlib
import importlib.machinery
import importlib.util
import os
import sys
import traceback
from contextlib import contextmanager
from pathlib import Path

#: ``prbcas reproduce`` names → case-study scripts in ``studies/`` (paper Section V-A … V-E, then
#: the extensions; ``report-checks`` last, since it reads what the others wrote).
STUDIES = {
    "catheter": "v_a_catheter.py",
    "ctr": "v_b_ctr.py",
    "variable-curvature": "v_c_variable_curvature.py",
    "variable-stiffness": "v_d_variable_stiffness.py",
    "variable-length": "v_e_variable_length.py",
    "chord-links": "chord_links.py",
    "force-from-shape": "force_from_shape.py",
    "spatial": "spatial_ctr.py",
    "alg1-vs-alg2": "alg1_vs_alg2.py",
    "classic": "classic_baselines.py",
    "mujoco": "mujoco_example.py",
    "mujoco-spatial": "mujoco_spatial.py",
    "dynamics": "dynamics.py",
    "loads": "loads_along.py",  # loads along the member: gravity, a contact-like force (issue 26)
    "conventions": "conventions.py",  # the conventions figure of docs/guide.md
    "contact": "contact.py",  # a catheter against a vessel wall and a plaque (issue 27)
    "interaction": "interaction.py",  # contact forces located and sized from a shape (issue 28)
    "report-checks": "report_checks.py",  # the side computations studies/REPORT.md quotes
}
#: Studies that need an optional extra: skipped with a one-line notice where it is not installed.
STUDY_NEEDS = {"mujoco": ("mujoco", "pinocchio"), "mujoco-spatial": ("mujoco", "pinocchio")}


def select(folder: Path, name: str) -> tuple[list, list]:
    """(names, script paths) for ``name`` (one study or ``"all"``), checked to exist in ``folder``."""
    if not folder.is_dir():
        raise ValueError(f"no studies folder at {folder}: 'prbcas reproduce' runs the study scripts of a source "
                         "checkout, which an installed package does not contain; git clone the repository, "
                         "pip install -e . there, and run it from that checkout")
    names = list(STUDIES) if name == "all" else [name]
    paths = [folder / STUDIES[n] for n in names]
    missing = [p for p in paths if not p.is_file()]
    if missing:
        raise ValueError(f"study script {missing[0]} is missing from this checkout")
    return names, paths


#: The name the studies' folder is imported under.
PACKAGE = "studies"


def _package_folder(module) -> Path | None:
    paths = list(getattr(module, "__path__", []) or [])
    return Path(paths[0]).resolve() if paths else None


@contextmanager
def studies_package(folder: Path):
    """While the block runs, ``import studies`` is the package in ``folder``, its parent on ``sys.path``.

    A ``studies`` package already imported from ``folder`` is used as it is. One imported from
    elsewhere (another checkout) is set aside with its submodules and put back afterwards; the
    modules imported from ``folder`` in the block are then dropped again.
    """
    folder = Path(folder).resolve()
    current = sys.modules.get(PACKAGE)
    root = str(folder.parent)
    added = root not in sys.path
    if added:
        sys.path.insert(0, root)
    if current is not None and _package_folder(current) == folder:
        try:
            yield
        finally:
            if added:
                sys.path.remove(root)
        return
    saved = {k: sys.modules.pop(k) for k in list(sys.modules) if k == PACKAGE or k.startswith(PACKAGE + ".")}
    try:
        importlib.invalidate_caches()
        init = folder / "__init__.py"
        if init.is_file():
            spec = importlib.util.spec_from_file_location(PACKAGE, init, submodule_search_locations=[str(folder)])
        else:  # a folder without __init__.py: a namespace package of that folder alone
            spec = importlib.machinery.ModuleSpec(PACKAGE, None, is_package=True)
            spec.submodule_search_locations = [str(folder)]
        package = importlib.util.module_from_spec(spec)
        sys.modules[PACKAGE] = package
        if init.is_file():
            spec.loader.exec_module(package)
        yield
    finally:
        for k in [k for k in sys.modules if k == PACKAGE or k.startswith(PACKAGE + ".")]:
            del sys.modules[k]
        sys.modules.update(saved)
        if added and root in sys.path:
            sys.path.remove(root)


def load_study(path: Path):
    """The study script at ``path`` (``studies/NAME.py``) as the module ``studies.NAME``, with a callable
    ``main``; called inside :func:`studies_package` of its folder."""
    module = importlib.import_module(f"{PACKAGE}.{path.stem}")
    if not callable(getattr(module, "main", None)):
        raise ValueError(f"{path} has no main(quick=False, progress=True) function")
    return module


def run_studies(names, paths, quick: bool, progress: bool, say) -> list:
    """Run each study's ``main``; return the names of those that crashed or returned non-zero."""
    failed = []
    if not paths:
        return failed
    with studies_package(Path(paths[0]).parent):
        for name, path in zip(names, paths):
            if not _run_one(name, Path(path), quick, progress, say):
                failed.append(name)
    return failed


def _run_one(name: str, path: Path, quick: bool, progress: bool, say) -> bool:
    """Run one study (see :func:`run_studies`); False if it crashed or returned non-zero."""
    missing = [m for m in STUDY_NEEDS.get(name, ()) if importlib.util.find_spec(m) is None]
    if missing:
        print(f"prbcas: skipping {name}: it needs {', '.join(missing)} (pip install 'prbcas[robotics]')",
              file=sys.stderr)
        return True
    say(f"prbcas: reproducing {name} ({path.name}{', quick' if quick else ''})")
    module = load_study(path)
    try:
        result = module.main(quick=quick, progress=progress)
    except Exception as exc:  # a study that crashes: show where, go on with the others
        traceback.print_exc()
        print(f"prbcas: study {name} ({path.name}) failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        return False
    if isinstance(result, int) and not isinstance(result, bool) and result != 0:
        print(f"prbcas: study {name} returned {result}", file=sys.stderr)
        return False
    where = output_dirs(path.parent, quick)
    if where is not None:
        say(f"prbcas: {name}: tables in {shown(where[0])}, figures in {shown(where[1])}")
    return True


def output_dirs(folder: Path, quick: bool):
    """(tables, figures) folders the studies of ``folder`` write to: their ``_common.output_dirs``, or None
    where the folder has none."""
    if not (Path(folder) / "_common.py").is_file():
        return None
    with studies_package(folder):
        common = importlib.import_module(f"{PACKAGE}._common")
        return common.output_dirs(quick) if hasattr(common, "output_dirs") else None


def shown(path: Path) -> str:
    """``path`` relative to the working directory when inside it, else absolute; with a trailing slash."""
    path = Path(path).resolve()
    try:
        return f"{path.relative_to(Path.cwd().resolve())}/"
    except ValueError:
        return f"{path}/"


@contextmanager
def studies_output(out):
    """With ``out``, point the studies at out/results and out/figures (their PRBCAS_STUDIES_OUT)."""
    if out is None:
        yield
        return
    old = os.environ.get("PRBCAS_STUDIES_OUT")
    os.environ["PRBCAS_STUDIES_OUT"] = str(Path(out).resolve())
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("PRBCAS_STUDIES_OUT", None)
        else:
            os.environ["PRBCAS_STUDIES_OUT"] = old
