"""The plain-data form of a PRB model (the JSON model file): its keys, units and strict checks.

:meth:`prbcas.PRBModel.from_dict` reads a model through :func:`check_model_data`, which refuses
wrong types, unknown keys (naming them, with a did-you-mean suggestion), other units, more joints
than :data:`prbcas.core.limits.MAX_DOF` and a stiffness outside :func:`check_stiffness_range`.
"""

from __future__ import annotations

import difflib
import numbers

import numpy as np

from ...core.limits import MAX_DOF, MAX_STIFFNESS_RATIO, STIFFNESS_RANGE

#: Keys of :meth:`prbcas.PRBModel.to_dict`.
DICT_KEYS = ("dof", "lengths", "stiffness", "phi0", "tip_offset", "base_length", "units", "info")
#: Keys of a model with inertia (:meth:`prbcas.PRBModel.with_inertia`), and their units.
INERTIA_KEYS = ("masses", "centres", "inertias")
INERTIA_UNITS = {"masses": "kg", "centres": "mm", "inertias": "kg*mm^2"}
#: Keys a model file carries beside the model (written by ``prbcas fit``; see
#: :func:`prbcas.write_model`): accepted by :func:`check_model_data` and not interpreted.
PROVENANCE_KEYS = ("beam", "config", "counts", "error_normalisers", "error_units", "errors", "loads", "mesh",
                   "method", "note", "solver", "versions")
#: The units of a model's entries; a file giving others is refused rather than misread.
UNITS = {"lengths": "mm", "stiffness": "N*mm/rad", "phi0": "rad", "tip_offset": "rad", "base_length": "mm"}


def finite_real(value, name) -> float:
    """A finite real number (not a bool, string or sequence), else ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not np.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def check_stiffness_range(stiffness) -> None:
    """Refuse joint stiffness outside :data:`prbcas.core.limits.STIFFNESS_RANGE` or spread by more than
    :data:`prbcas.core.limits.MAX_STIFFNESS_RATIO` (max/min), where the tip compliance J K⁻¹ Jᵀ and
    its inverse lose their significant digits (the exported Cartesian stiffness became NaN)."""
    k = np.asarray(stiffness, dtype=float)
    lo, hi = STIFFNESS_RANGE
    if k.size and (k.min() < lo or k.max() > hi):
        bad = float(k[(k < lo) | (k > hi)][0])
        raise ValueError(f"stiffness must lie in [{lo:g}, {hi:g}] N*mm/rad, got {bad!r}")
    if k.size and k.max() > MAX_STIFFNESS_RATIO * k.min():
        raise ValueError(f"stiffness spans a ratio max/min = {k.max() / k.min():.3g}; at most "
                         f"{MAX_STIFFNESS_RATIO:g} is accepted (the tip compliance would lose all its digits)")


def check_model_data(data) -> None:
    """Raise ValueError, naming the key, unless ``data`` is a valid model mapping (see the module notes)."""
    if not isinstance(data, dict):
        raise ValueError("a PRB model must be a mapping with keys lengths, stiffness, phi0, tip_offset")
    allowed = DICT_KEYS + INERTIA_KEYS + PROVENANCE_KEYS
    for key in data:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(f"unknown key {str(key)[:60]!r}{hint}; a model has {', '.join(DICT_KEYS)}")
    missing = [k for k in ("lengths", "stiffness", "phi0") if k not in data]
    if missing:
        raise ValueError(f"PRB model data lacks {', '.join(missing)}")
    for key in ("lengths", "stiffness", "phi0"):
        values = data[key]
        if not isinstance(values, (list, tuple)) and not (isinstance(values, np.ndarray) and values.ndim == 1):
            raise ValueError(f"{key} must be a list of numbers, got {type(values).__name__}")
        if len(values) > MAX_DOF:
            raise ValueError(f"{key} has {len(values)} entries; a model has at most {MAX_DOF} joints "
                             "(prbcas.core.limits.MAX_DOF)")
        for i, v in enumerate(values):
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
                raise ValueError(f"{key}[{i}] must be a number, got {v!r}")
    for key in ("tip_offset", "base_length"):
        if key in data:
            finite_real(data[key], key)
    expected = UNITS | INERTIA_UNITS if any(k in data for k in INERTIA_KEYS) else UNITS
    if "units" in data and data["units"] != expected:
        units = data["units"]
        wrong = ([k for k in expected if units.get(k) != expected[k]] or sorted(set(units) - set(expected))
                 if isinstance(units, dict) else ["units"])
        raise ValueError(f"units.{wrong[0]} must be {expected.get(wrong[0], 'absent')!r}; prbcas models use "
                         + ", ".join(f"{k} in {u}" for k, u in expected.items()))
    check_stiffness_range([float(v) for v in data["stiffness"]])
