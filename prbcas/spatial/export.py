"""Export of a spatial PRB model: CasADi ``.casadi`` files, generated C with a header, and JSON.

The spatial sibling of :mod:`prbcas.planar.export`: :data:`KIND` describes the spatial chain to the
export shared by both kinds (:mod:`prbcas.io.export`: checked all-or-nothing writes, canonical JSON).
The model's numbers (l, K, φ0, tip offset) are embedded as constants in four Functions of the joint
coordinates q = [φ_1; …; φ_n] (3n, rotation vectors, :mod:`prbcas.spatial.chain`):

``sprb_fk``                    q[3n] → [p̂ (3); vec(R̂) (9, column-major)] [12]
``sprb_jacobian``              q[3n] → J = [∂p̂/∂q; J_ω] [6×3n], dense, column-major
``sprb_equilibrium_residual``  q[3n], w[6] → K(q − q0) − J(q)ᵀw [3n]
``sprb_cartesian_compliance``  q[3n] → J K⁻¹ Jᵀ [6×6] (the springs' compliance seen at the tip)

written as ``<name>.casadi`` (``casadi.Function.load``) and as C in ``spatial_prb_model.c`` with
``spatial_prb_model.h`` (CasADi's calling convention). They are built as loops over the links
(:mod:`prbcas.spatial.chain_loops`), so the files and the C compile time grow linearly in n.
:func:`write_spatial_model` / :func:`read_spatial_model` write and read the JSON
model file (:meth:`SpatialPRBModel.to_dict`).
"""

from __future__ import annotations

import difflib
import numbers
from pathlib import Path

import casadi as ca
import numpy as np

from ..core.limits import MAX_DOF
from ..io.export import commit_functions, read_model_document, write_json
from ..io.kinds import ModelKind
from ..planar.chain.model_data import check_stiffness_range, finite_real
from .chain import SpatialPRBModel
from .chain_loops import spatial_chain_loops

#: Keys of :meth:`SpatialPRBModel.to_dict`.
DICT_KEYS = ("kind", "lengths", "stiffness", "phi0", "tip_offset", "info")
#: Keys ``prbcas fit`` writes beside the model (provenance, errors): accepted and not interpreted.
PROVENANCE_KEYS = ("config", "counts", "error_normalisers", "error_units", "errors", "errors_deg", "loads", "mesh",
                   "method", "note", "rod", "solver", "versions")

FUNCTION_NAMES = ("sprb_fk", "sprb_jacobian", "sprb_equilibrium_residual", "sprb_cartesian_compliance")
C_NAME = "spatial_prb_model"


def exported_functions(model: SpatialPRBModel) -> dict:
    """The model's CasADi Functions of q (and w) alone, parameters embedded (keys :data:`FUNCTION_NAMES`)."""
    if not isinstance(model, SpatialPRBModel):
        raise ValueError(f"model must be a SpatialPRBModel, got {type(model).__name__}")
    fns = spatial_chain_loops(model.dof)  # loops over links: C code and compile time O(n)
    par = ca.DM(model.parameters)
    q = ca.MX.sym("q", model.n_coordinates)
    w = ca.MX.sym("w", 6)
    J = fns["jacobian"](q, par)
    k_inv = ca.diag(ca.DM(1.0 / model.stiffness.ravel()))
    return {
        "sprb_fk": ca.Function("sprb_fk", [q], [ca.densify(fns["fk"](q, par))], ["q"], ["pose"]),
        "sprb_jacobian": ca.Function("sprb_jacobian", [q], [ca.densify(J)], ["q"], ["J"]),
        "sprb_equilibrium_residual": ca.Function("sprb_equilibrium_residual", [q, w],
                                                 [ca.densify(fns["residual"](q, w, par))], ["q", "w"], ["r"]),
        "sprb_cartesian_compliance": ca.Function("sprb_cartesian_compliance", [q],
                                                 [ca.densify(ca.mtimes([J, k_inv, J.T]))], ["q"], ["C"]),
    }


def c_preamble(model: SpatialPRBModel, names=FUNCTION_NAMES) -> str:
    """The comment before the generated C code: the model's joints and lengths and the four Functions."""
    return "\n".join([
        "/* prbcas spatial PRB model export: the model's numbers are embedded as constants.",
        f" *   joints n = {model.dof} (3 rotation-vector coordinates each), lengths = "
        f"{[round(float(v), 12) for v in model.lengths]} mm",
        " *   sprb_fk: q[3n] -> [p (3); vec(R) (9, column-major)]",
        " *   sprb_jacobian: q[3n] -> J[6*3n], column-major; rows: dp (3), angular velocity (3), base frame",
        " *   sprb_equilibrium_residual: q[3n], w[6] = [F; M] -> K(q - q0) - J^T w [3n]",
        " *   sprb_cartesian_compliance: q[3n] -> J K^-1 J^T [6*6], column-major",
        " * Calling convention f(arg, res, iw, w, mem); sizes from f_work.",
        " */",
    ]) + "\n"


def export_spatial_model(model: SpatialPRBModel, out_dir, extra_files: dict | None = None) -> dict:
    """Write the model's Functions as ``.casadi`` files and as C code with a header, all files or none.

    The files go through the same checked, all-or-nothing writer as the planar export
    (:func:`prbcas.io.export.commit_functions`: each ``.casadi`` file reloaded and evaluated, the C
    code checked complete, one swap into place); ``extra_files`` (MJCF/URDF texts) join that swap.

    Returns
    -------
    dict of str → Path
        ``{"sprb_fk": …/sprb_fk.casadi, …, "spatial_prb_model.c": …, "spatial_prb_model.h": …}``.
    """
    fns = exported_functions(model)
    return commit_functions(out_dir, fns, C_NAME, c_preamble(model), extra_files)


def spatial_model_document(model: SpatialPRBModel, **extra) -> dict:
    """The JSON document of a model file: the model's own keys (wall-clock entries of ``info`` dropped)
    and ``extra`` keys (provenance, errors) beside them, which may not replace the model's own."""
    doc = model.to_dict()
    doc["info"] = {k: v for k, v in doc["info"].items() if not k.endswith("_time")}
    clash = sorted(set(extra) & set(doc))
    if clash:
        raise ValueError(f"extra keys {', '.join(clash)} would replace the model's own")
    return {**doc, **extra}


def write_spatial_model(model: SpatialPRBModel, path, **extra) -> Path:
    """Write the JSON model file (:func:`spatial_model_document`) atomically."""
    return write_json(path, spatial_model_document(model, **extra))


def _shown(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _numbers(data, key: str, rows: int | None, width: int | None) -> None:
    """``data[key]`` is a list of ``rows`` numbers (``width`` None) or of ``rows`` lists of ``width`` numbers."""
    values = data[key]
    if not isinstance(values, list):
        raise ValueError(f"{key} must be a list, got {type(values).__name__}")
    if len(values) > MAX_DOF:
        raise ValueError(f"{key} has {len(values)} entries; a model has at most {MAX_DOF} joints "
                         "(prbcas.core.limits.MAX_DOF)")
    if rows is not None and len(values) != rows:
        raise ValueError(f"{key} has {len(values)} entries, expected {rows} (one per joint)")
    for i, v in enumerate(values):
        items = [(f"{key}[{i}]", v)] if width is None else None
        if width is not None:
            if not isinstance(v, list) or len(v) != width:
                raise ValueError(f"{key}[{i}] must be a list of {width} numbers, got {_shown(v)}")
            items = [(f"{key}[{i}][{j}]", x) for j, x in enumerate(v)]
        for name, x in items:
            if isinstance(x, (bool, np.bool_)) or not isinstance(x, numbers.Real):
                raise ValueError(f"{name} must be a number, got {_shown(x)}")
            finite_real(x, name)


def check_spatial_model_data(data) -> None:
    """Raise ValueError, naming the key, unless ``data`` is a valid spatial model mapping.

    The checks of the planar reader (:func:`prbcas.planar.chain.model_data.check_model_data`) for the
    spatial chain: only :data:`DICT_KEYS` and :data:`PROVENANCE_KEYS` (an unknown key is named, with a
    did-you-mean suggestion); ``lengths`` a flat list of at most :data:`prbcas.core.limits.MAX_DOF`
    numbers, ``stiffness`` and ``phi0`` one list of 3 numbers per joint, ``tip_offset`` 3 numbers (no
    strings, booleans or deeper lists); the stiffness within
    :func:`~prbcas.planar.chain.model_data.check_stiffness_range`.
    """
    if not isinstance(data, dict) or data.get("kind") != "spatial-prb":
        raise ValueError("not a spatial PRB model: expected a mapping with kind = 'spatial-prb'")
    allowed = DICT_KEYS + PROVENANCE_KEYS
    for key in data:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(f"unknown key {str(key)[:60]!r}{hint}; a spatial model has {', '.join(DICT_KEYS)}")
    missing = [k for k in ("lengths", "stiffness", "phi0", "tip_offset") if k not in data]
    if missing:
        raise ValueError(f"spatial PRB model data lacks {', '.join(missing)}")
    _numbers(data, "lengths", None, None)
    n = len(data["lengths"])
    _numbers(data, "stiffness", n, 3)
    _numbers(data, "phi0", n, 3)
    if not isinstance(data["tip_offset"], list) or len(data["tip_offset"]) != 3:
        raise ValueError(f"tip_offset must be a list of 3 numbers, got {_shown(data['tip_offset'])}")
    _numbers({"tip_offset": [data["tip_offset"]]}, "tip_offset", 1, 3)
    if "info" in data and not isinstance(data["info"], dict):
        raise ValueError(f"info must be a mapping, got {type(data['info']).__name__}")
    check_stiffness_range([float(x) for row in data["stiffness"] for x in row])


def spatial_model_from_document(data) -> SpatialPRBModel:
    """A SpatialPRBModel from a model file's parsed JSON, checked strictly (:func:`check_spatial_model_data`)."""
    check_spatial_model_data(data)
    return SpatialPRBModel.from_dict({k: data[k] for k in DICT_KEYS if k in data})


def read_spatial_model(path) -> SpatialPRBModel:
    """Read a JSON spatial model file; a ValueError names the file and what is wrong.

    Read as the planar model files are (:func:`prbcas.io.export.read_model_document`: a regular file of
    at most :data:`prbcas.core.limits.MAX_MODEL_FILE_BYTES`, bounded nesting), then checked strictly
    (:func:`check_spatial_model_data`).
    """
    data = read_model_document(path)
    try:
        return spatial_model_from_document(data)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{Path(path)}: {exc}") from None


#: The spatial chain as the io dispatch sees it (registered by :mod:`prbcas.spatial.robots`).
KIND = ModelKind(SpatialPRBModel, "spatial-prb", FUNCTION_NAMES, exported_functions, C_NAME, c_preamble,
                 spatial_model_document, spatial_model_from_document)
