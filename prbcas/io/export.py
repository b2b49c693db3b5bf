"""Export of a fitted PRB model, of either kind: CasADi ``.casadi`` files, generated C with a header, JSON.

A PRB model earns its keep inside a controller or a force estimator running at kHz rates. Its member
kind's module says which CasADi Functions of the joint coordinates alone it freezes, with the model's
numbers embedded as constants (:mod:`prbcas.planar.export`: ``prb_fk``, ``prb_jacobian``,
``prb_equilibrium_residual``, ``prb_cartesian_stiffness``; :mod:`prbcas.spatial.export`: the ``sprb_*``
Functions), through a :class:`~prbcas.io.kinds.ModelKind`. This module writes them the same way for
every kind: as serialised ``.casadi`` files (``casadi.Function.load`` reads them back, also from C++ or
MATLAB) and as C code in one ``<c_name>.c`` with its ``<c_name>.h`` (``casadi.CodeGenerator``,
CasADi's calling convention ``f(arg, res, iw, w, mem)`` with the ``f_work`` size query).
:func:`export_model`, :func:`write_model` and :func:`read_model` dispatch on the model's type (the
file's ``"kind"`` when reading): a :class:`~prbcas.PRBModel` (the default) or a registered kind such as
:class:`~prbcas.spatial.SpatialPRBModel`.

The JSON model file (written by ``prbcas fit``, read by ``prbcas export``) is the model's dictionary
plus provenance; :func:`write_json` writes it canonically (sorted keys, no timestamps) so that repeated
fits give byte-identical files. Every file is written atomically, and an export is all files or none
(:mod:`prbcas.io.files`): the files are written into a staging folder, each ``.casadi`` file is loaded
back with ``casadi.Function.load`` and evaluated, the C code checked to be complete, and only then are
they swapped in; a failed or interrupted export leaves the previous files untouched. Model files larger
than :data:`prbcas.core.limits.MAX_MODEL_FILE_BYTES`, nested deeper than
:data:`prbcas.core.limits.MAX_NESTING` or with more than :data:`prbcas.core.limits.MAX_DOF` joints are
refused.
"""

from __future__ import annotations

import errno
import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from ..core.limits import MAX_DOF, MAX_MODEL_FILE_BYTES, MAX_NESTING, nesting_depth
from ..planar.export import (  # the planar chain's names, importable from here as before
    C_NAME,
    FUNCTION_NAMES,
    export_file_names,
    exported_functions,
    model_document,
)
from ..planar.export import KIND as PLANAR
from . import c_solve
from .files import (
    InputFileError,
    atomic_write_bytes,
    atomic_write_text,
    check_output_dir,
    commit_files,
    read_regular_file,
)
from .kinds import OTHER_KINDS, kind_of_document, kind_of_model

__all__ = ["FUNCTION_NAMES", "C_NAME", "atomic_write_bytes", "atomic_write_text", "check_writable_dir", "dumps",
           "write_json", "model_document", "write_model", "read_model", "read_model_document", "exported_functions",
           "export_model", "export_file_names", "commit_functions", "generated_c", "reload_check", "EXPORT_FORMATS",
           "ROBOT_FILES", "URDF_MODEL_COPY", "robot_model_texts", "export_file_set", "stale_export_files"]


# -- file writing (prbcas.io.files); the names stay importable from here ---------------------------
def check_writable_dir(out_dir, names=()) -> Path:
    """Check (without creating anything) that ``names`` can be written into ``out_dir``.

    See :func:`prbcas.io.files.check_output_dir`; raises ValueError naming the path.
    """
    return check_output_dir(out_dir, names)


# -- JSON model files ------------------------------------------------------------------------------
def _plain(value):
    """JSON-ready copy: NumPy scalars/arrays to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


def dumps(document: dict) -> str:
    """Canonical JSON text: sorted keys, two-space indent, trailing newline, strict (no NaN)."""
    return json.dumps(_plain(document), indent=2, sort_keys=True, allow_nan=False, ensure_ascii=False) + "\n"


def write_json(path, document: dict) -> Path:
    """Write ``document`` as canonical JSON (:func:`dumps`) atomically."""
    return atomic_write_text(path, dumps(document))


def write_model(model, path, **extra) -> Path:
    """Write a model (and ``extra`` provenance) as a JSON model file, atomically.

    The document is its kind's (:func:`prbcas.planar.export.model_document` for a PRBModel,
    :func:`prbcas.spatial.export.spatial_model_document` for a SpatialPRBModel).
    """
    return write_json(path, kind_of_model(model, PLANAR).document(model, **extra))


def read_model_document(path):
    """The parsed JSON of a model file, refused if unreadable, too large, not JSON or nested too deeply.

    Raises
    ------
    ValueError
        Naming the file, if it cannot be read, is not a regular file (a FIFO or a device: refused
        before reading, :func:`prbcas.io.files.read_regular_file`), is larger than
        :data:`~prbcas.core.limits.MAX_MODEL_FILE_BYTES`, is not JSON or nests deeper than
        :data:`~prbcas.core.limits.MAX_NESTING`.
    """
    path = Path(path)
    try:
        raw = read_regular_file(path, MAX_MODEL_FILE_BYTES, "model file")
    except InputFileError as exc:
        if exc.missing:
            raise ValueError(f"{path}: cannot read the model file: No such file or directory") from None
        if "larger than" in str(exc):
            raise ValueError(f"{exc}; a model file of {MAX_DOF} joints is a few tens of kB") from None
        raise
    try:
        data = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not valid JSON (not UTF-8 text)") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    except RecursionError:
        raise ValueError(f"{path}: the JSON nests deeper than {MAX_NESTING} levels (too deep to read)") from None
    if nesting_depth(data) > MAX_NESTING:
        raise ValueError(f"{path}: the JSON nests deeper than {MAX_NESTING} levels; a model file nests 3")
    return data


def read_model(path):
    """Read a JSON model file (as written by ``prbcas fit`` or :func:`write_model`).

    A file with ``"kind": "spatial-prb"`` gives a SpatialPRBModel (once :mod:`prbcas.spatial` is
    imported, as ``import prbcas`` does); any other a PRBModel.

    Raises
    ------
    ValueError
        Naming the file, if it cannot be read, is larger than
        :data:`~prbcas.core.limits.MAX_MODEL_FILE_BYTES`, is not JSON, nests deeper than
        :data:`~prbcas.core.limits.MAX_NESTING`, or does not describe a PRB model
        (:meth:`PRBModel.from_dict`: unknown keys, wrong types, more than
        :data:`~prbcas.core.limits.MAX_DOF` joints, stiffness out of range).
    """
    data = read_model_document(path)
    try:
        return kind_of_document(data, PLANAR).from_document(data)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{Path(path)}: {exc}") from None


# -- CasADi Functions as .casadi files and C code ----------------------------------------------------
def generated_c(fns: dict, c_name: str, preamble: str, solve=None) -> tuple[bytes, bytes]:
    """``{c_name}.c`` (after ``preamble``) and ``{c_name}.h`` of Functions ``fns``, checked to be complete.

    CasADi does not report a failed write, so the files are checked to contain the whole generated
    body and CasADi's closing lines. With ``solve`` (a :class:`prbcas.io.c_solve.CSolve`) the header
    starts with the model's size macros (``PRB_MODEL_DOF``, ``PRB_MODEL_N_WRENCH``, ...) and the C
    file has the Newton solve of the equilibrium and the Jacobian it needs
    (:mod:`prbcas.io.c_solve`). Parameters CasADi's functions leave unused are marked ``(void)`` so
    that the file compiles with ``gcc -Wall -Wextra`` without a warning
    (:func:`~prbcas.io.c_solve.mark_unused_parameters`).
    """
    fns = dict(fns)
    if solve is not None:
        fns.update(c_solve.solve_functions(solve, fns))
    cg = ca.CodeGenerator(f"{c_name}.c", {"with_header": True})
    for f in fns.values():
        cg.add(f)
    body = cg.dump()
    trailer = '} /* extern "C" */\n#endif\n'
    # CasADi refuses a prefix that contains "prb_model.c", which a directory name may: generate in a
    # fresh system temporary directory.
    tmpdir = tempfile.mkdtemp(prefix="prbcas-codegen-")
    try:
        cg.generate(tmpdir + os.sep)
        c_text = (Path(tmpdir) / f"{c_name}.c").read_text()
        h_text = (Path(tmpdir) / f"{c_name}.h").read_text()
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)
    if body not in c_text or not c_text.endswith(trailer) or not h_text.endswith(trailer):
        raise OSError(errno.EIO, f"the C code generated in {tempfile.gettempdir()} is incomplete (disk full or "
                                 "file-size limit?)")
    c_text = c_solve.mark_unused_parameters(c_text)
    if solve is not None:
        close = "#ifdef __cplusplus\n" + trailer
        macros = c_solve.header_macros(solve, fns)  # in both files: the C file does not include the header
        c_text = macros + c_text[: -len(close)] + c_solve.solve_source(solve, fns) + "\n" + close
        h_text = macros + h_text[: -len(close)] + c_solve.header_declaration(solve) + "\n" + close
    return (preamble + c_text).encode(), h_text.encode()


def reload_check(fns: dict):
    """``verify(name, path)`` for :func:`commit_files`: a ``.casadi`` file must load and agree."""
    def verify(name, path):
        stem = name[: -len(".casadi")] if name.endswith(".casadi") else None
        if stem not in fns:
            return
        f = fns[stem]
        g = ca.Function.load(str(path))
        args = [np.linspace(0.1, 0.7, f.size1_in(i) * f.size2_in(i)) for i in range(f.n_in())]
        for a, b in zip(f.call(args), g.call(args)):
            if not np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True):
                raise ValueError(f"{name} loads but evaluates differently from the model")
    return verify


def export_model(model, out_dir, extra_files: dict | None = None) -> dict:
    """Write the model's exported Functions as ``.casadi`` files and as C code with a header.

    All files or none: they are written into a staging folder inside ``out_dir``, each ``.casadi``
    file is reloaded with ``casadi.Function.load`` and evaluated against the model, the C code is
    checked to be complete, and only then are they moved into place (:func:`prbcas.io.files.commit_files`).
    A failed export leaves ``out_dir`` as it was.

    Parameters
    ----------
    model : PRBModel or SpatialPRBModel
        At most :data:`prbcas.core.limits.MAX_DOF` joints, stiffness within
        :meth:`PRBModel.check_stiffness_range`. The Functions are its kind's
        (:func:`prbcas.planar.export.exported_functions`, :func:`prbcas.spatial.export.exported_functions`).
    out_dir : str or Path
        Destination directory (created if needed). Existing files of the same names are replaced,
        and every other file of an earlier export (:func:`stale_export_files`: a
        ``prb_cartesian_stiffness.casadi`` when the model has fewer than 3 joints, the MJCF/URDF of
        an earlier ``--format all``, the other kind's files) is removed in the same swap, so the
        folder never mixes two models.
    extra_files : dict of str → str or bytes, optional
        Further files written in the same all-or-nothing swap (``prbcas export --format all`` puts
        the MJCF and URDF texts of :func:`robot_model_texts` here).

    Returns
    -------
    dict of str → Path
        ``{"prb_fk": .../prb_fk.casadi, ..., "prb_model.c": ..., "prb_model.h": ...}``. For a model
        with fewer than 3 joints ``prb_cartesian_stiffness`` is left out (see
        :func:`prbcas.planar.export.exported_functions`).

    Raises
    ------
    ValueError
        For a model that cannot be exported or a destination that cannot be used (nothing written).
    OSError
        If writing failed (disk full, file-size limit); the previous files are unchanged.

    Notes
    -----
    The ``.casadi`` files are versioned by CasADi and load with the same minor version. The C file
    needs only ``<math.h>``: compile it with ``cc -O2 -c prb_model.c`` (link with ``-lm``); it
    compiles without a warning under ``gcc -Wall -Wextra``. Its header has the model's sizes as
    macros (``PRB_MODEL_DOF``, ``PRB_MODEL_N_WRENCH``, ...) and ``prb_equilibrium_solve``, the
    forward statics w → φ in C (:mod:`prbcas.io.c_solve`)::

        casadi_real w[PRB_MODEL_N_WRENCH] = {fx, fy, m}, phi[PRB_MODEL_DOF] = PRB_MODEL_Q0;
        casadi_real work[PRB_MODEL_SOLVE_SZ_W];
        int iterations, status = prb_equilibrium_solve(w, phi, work, &iterations);  /* 0: converged */
    """
    kind = kind_of_model(model, PLANAR)
    fns = kind.exported_functions(model)
    solve = kind.c_solve(model) if kind.c_solve is not None else None
    return commit_functions(out_dir, fns, kind.c_name, kind.c_preamble(model, list(fns)), extra_files, solve=solve)


def commit_functions(out_dir, fns: dict, c_name: str, preamble: str, extra_files: dict | None = None,
                     remove=(), solve=None) -> dict:
    """Export CasADi Functions as ``.casadi`` files and one C file with header, all files or none.

    The common writer of every model export (:func:`export_model`): the destination is checked first,
    the C code is generated and checked complete (:func:`generated_c`), then every file goes through
    one :func:`prbcas.io.files.commit_files` swap in which each ``.casadi`` file is reloaded and
    evaluated (:func:`reload_check`). ``extra_files`` (name → text or bytes) join the same swap.
    Every file of an earlier export that this one does not write (:func:`stale_export_files`), and
    ``remove``, are deleted in it: the folder then holds this export's files alone. ``solve`` (a
    :class:`prbcas.io.c_solve.CSolve`) adds the size macros and the C equilibrium solve
    (:func:`generated_c`).

    Returns
    -------
    dict of str → Path
        Function name (without ``.casadi``) or file name → its final path.
    """
    names = [f"{name}.casadi" for name in fns] + [f"{c_name}.c", f"{c_name}.h"] + list(extra_files or {})
    check_output_dir(out_dir, names)
    c_bytes, h_bytes = generated_c(fns, c_name, preamble, solve)
    files = {f"{name}.casadi": f.save for name, f in fns.items()}
    files[f"{c_name}.c"], files[f"{c_name}.h"] = c_bytes, h_bytes
    for name, text in (extra_files or {}).items():  # e.g. MJCF/URDF texts
        if name in files:
            raise ValueError(f"extra file {name!r} would replace an exported file")
        files[name] = text.encode() if isinstance(text, str) else bytes(text)
    def stale(out):  # listed while the folder is locked (prbcas.io.files.folder_lock)
        return [*stale_export_files(out, files), *remove]

    paths = commit_files(out_dir, files, verify=reload_check(fns), remove=stale)
    return {(name[: -len(".casadi")] if name.endswith(".casadi") else name): path for name, path in paths.items()}


# -- rigid-robot formats (MJCF, URDF) ---------------------------------------------------------------
#: ``prbcas export --format`` name → file written in the output directory.
ROBOT_FILES = {"mjcf": "prb_model.xml", "urdf": "prb_model.urdf"}
#: The model file ``prbcas export --format urdf`` copies beside the URDF (which has no springs).
URDF_MODEL_COPY = "prb_model.json"


def export_file_set() -> list:
    """Every file name an export of any kind may write: the set ``prbcas export`` owns in a folder.

    Each registered kind's ``<function>.casadi`` files and its C file with header, the rigid-robot
    files (:data:`ROBOT_FILES`) and the model copy beside a URDF (:data:`URDF_MODEL_COPY`).
    """
    names = []
    for kind in (PLANAR, *OTHER_KINDS.values()):
        names += [f"{n}.casadi" for n in kind.function_names] + [f"{kind.c_name}.c", f"{kind.c_name}.h"]
    return [*dict.fromkeys(names), *ROBOT_FILES.values(), URDF_MODEL_COPY]


def stale_export_files(out_dir, written) -> list:
    """The files of an earlier export in ``out_dir`` that an export writing ``written`` leaves out.

    An export replaces the whole set it owns (:func:`export_file_set`), so that a folder never holds
    a 3-DoF MJCF beside 10-DoF C code, or planar ``prb_*.casadi`` beside spatial ``sprb_*`` ones.
    :data:`URDF_MODEL_COPY` is an earlier export's only beside that export's URDF: a
    ``prb_model.json`` without a ``prb_model.urdf`` is the user's own model file and is kept.
    """
    out = Path(out_dir)
    written = set(written)
    stale = [n for n in export_file_set() if n not in written and (out / n).is_file()]
    if URDF_MODEL_COPY in stale and ROBOT_FILES["urdf"] not in stale:
        stale.remove(URDF_MODEL_COPY)
    return stale
#: Formats of ``prbcas export --format`` (``all`` is every one of them).
EXPORT_FORMATS = ("casadi", *ROBOT_FILES)


def robot_model_texts(model, formats, units: str = "mm") -> dict:
    """File name → text of the model in each requested rigid-robot format (MJCF, URDF), in memory.

    Built before anything is written, so that an export that cannot be built writes nothing.
    See :func:`prbcas.io.mjcf.to_mjcf` and :func:`prbcas.io.urdf.to_urdf` for the contents and ``units``.
    """
    from . import mjcf, urdf  # the writers are imported only when asked for

    writers = {"mjcf": mjcf.to_mjcf, "urdf": urdf.to_urdf}
    return {ROBOT_FILES[f]: writers[f](model, units) for f in formats if f in ROBOT_FILES}
