"""Argument checks at the public entry points, shared by both member kinds.

Each check turns what a caller passed into what the library computes with, or raises a
ValueError that says what is wrong and what is allowed, before anything is built or solved.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from .limits import MAX_LOADS

#: dtype kinds that are not plain real numbers, and how a message names them.
NOT_REAL = {"U": "strings", "S": "bytes", "b": "booleans", "c": "complex numbers", "M": "dates",
            "m": "time spans", "O": "objects that are not numbers", "V": "raw bytes"}


def value_range(spec, name: str) -> np.ndarray:
    """A ``(start, stop, count)`` triple (inclusive, like ``numpy.linspace``) or a single number.

    Shared by the planar and the spatial load sets; ValueError names ``name`` and what is allowed.
    """
    if isinstance(spec, numbers.Real) and not isinstance(spec, bool):
        value = float(spec)
        if not np.isfinite(value):
            raise ValueError(f"{name} must be finite, got {spec!r}")
        return np.array([value])
    try:
        start, stop, count = spec
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be a number or a (start, stop, count) triple, got {spec!r}"
        ) from None
    for label, v in (("start", start), ("stop", stop)):
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not np.isfinite(v):
            raise ValueError(f"{name} {label} must be a finite number, got {v!r}")
    if isinstance(count, bool) or not isinstance(count, numbers.Integral) or count < 1:
        raise ValueError(f"{name} count must be an integer >= 1, got {count!r}")
    if count == 1 and start != stop:
        raise ValueError(f"{name}: a count of 1 needs start == stop, got {start!r} and {stop!r}")
    if count > MAX_LOADS:
        raise ValueError(f"{name} count must be at most {MAX_LOADS}, got {count!r}")
    if not math.isfinite(float(stop) - float(start)):
        raise ValueError(f"{name} range [{start!r}, {stop!r}] is too wide: stop - start overflows")
    return np.linspace(float(start), float(stop), int(count))


def check_load_count(name: str, *ranges: np.ndarray) -> None:
    """Refuse a product of ranges with more than :data:`MAX_LOADS` loads (ValueError naming ``name``)."""
    total = math.prod(r.size for r in ranges)
    if total > MAX_LOADS:
        counts = " x ".join(str(r.size) for r in ranges)
        raise ValueError(f"{name} would make {counts} = {total} loads; at most {MAX_LOADS} allowed")


def wrench_rows(wrenches, names: tuple, units: str) -> np.ndarray:
    """Wrenches as a read-only N×len(names) float array, N >= 1, finite; else ValueError saying what is wrong.

    Shared by the planar :class:`LoadSet` and :class:`prbcas.spatial.SpatialLoadSet`; ``names`` are
    the components (``("fx", "fy", "m")``), ``units`` their units for the messages.
    """
    m, cols = len(names), ", ".join(names)
    if isinstance(wrenches, (str, bytes)):
        raise ValueError(f"wrenches must be an N×{m} array of numbers [{cols}], got the string {wrenches!r}")
    try:
        kind = np.asarray(wrenches).dtype.kind
    except (TypeError, ValueError):  # ragged nesting: reported below
        kind = "O"
    if kind in NOT_REAL and kind != "O":  # ragged or mixed lists ("O") are read below
        raise ValueError(f"wrenches must be numbers [{cols}] {units}, got an array of {NOT_REAL[kind]}")
    for bad in _first_non_real(wrenches) if isinstance(wrenches, (list, tuple)) else []:
        raise ValueError(f"wrenches must be numbers [{cols}] {units}, got {type(bad).__name__} {bad!r}")
    try:
        w = np.array(wrenches, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"wrenches must be an N×{m} array of numbers [{cols}]") from None
    if w.ndim == 1 and w.shape[0] == m:
        w = w[None, :]
    if w.ndim != 2 or w.shape[1] != m or w.shape[0] < 1:
        raise ValueError(f"wrenches must be an N×{m} array [{cols}] with N >= 1, got shape {w.shape}")
    if not np.isfinite(w).all():
        q = int(np.flatnonzero(~np.isfinite(w).all(axis=1))[0])
        raise ValueError(f"wrenches must be finite; row {q} is {w[q].tolist()} (NaN or infinity)")
    w.setflags(write=False)
    return w


def _first_non_real(value) -> list:
    """``[x]`` with the first scalar x of a nested list/tuple that is not a real number (bools,
    complex, strings, None, others), else ``[]``: NumPy would silently turn ``[True, 0, 0]`` into
    integers and ``None`` into NaN."""
    stack = [value]
    while stack:
        item = stack.pop()
        if isinstance(item, (list, tuple)):
            stack.extend(reversed(item))
        elif isinstance(item, np.ndarray):
            if item.dtype.kind in NOT_REAL:
                return [item.flat[0] if item.size else item]
        elif isinstance(item, (bool, np.bool_, complex, np.complexfloating, str, bytes)) or not isinstance(
                item, (numbers.Real, np.number)):
            return [item]
    return []


def real_array(value, what: str) -> np.ndarray:
    """``value`` as a float array if it holds only real numbers (ints and floats), else ValueError.

    Refuses strings, booleans, complex numbers and other objects instead of letting NumPy coerce
    them (``[False, True, False]`` would otherwise be the wrench [0, 1, 0]); ``what`` names the
    argument and what it must be, e.g. ``"wrench must be three numbers [fx, fy, m] (N, N, N·mm)"``.
    """
    if isinstance(value, (str, bytes)):
        raise ValueError(f"{what}, got the string {value!r}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raise ValueError(what) from None
    kind = raw.dtype.kind
    if kind in NOT_REAL and kind != "O":
        raise ValueError(f"{what}, got {NOT_REAL[kind]}")
    if isinstance(value, (list, tuple)) or kind == "O":
        for bad in _first_non_real(value if isinstance(value, (list, tuple)) else raw.ravel().tolist()):
            raise ValueError(f"{what}, got {type(bad).__name__} {bad!r}")
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(what) from None


def check_wrench(wrench, names: tuple, units: str) -> np.ndarray:
    """One finite tip wrench with the components ``names`` as a float array, else ValueError.

    ``units`` completes the message, e.g. ``"(N, N, N·mm)"`` for the planar [fx, fy, m]. Booleans,
    strings and complex numbers are refused (:func:`real_array`).
    """
    count = {3: "three", 6: "six"}.get(len(names), str(len(names)))
    what = f"wrench must be {count} numbers [{', '.join(names)}] {units}"
    w = real_array(wrench, what)
    if w.shape != (len(names),):
        raise ValueError(f"{what}, got shape {w.shape}")
    if not np.isfinite(w).all():
        raise ValueError(f"wrench must be finite, got {w.tolist()}")
    return w


def check_options(options, cls, shown: str):
    """``options`` if it is a ``cls`` (``cls()`` for None), else ValueError naming ``shown``."""
    if options is None:
        return cls()
    if not isinstance(options, cls):
        raise ValueError(f"options must be a {shown}, got {type(options).__name__}")
    return options


def check_chunk_size(chunk_size) -> int:
    """Loads per chunk: an integer >= 1, else ValueError."""
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) or chunk_size < 1:
        raise ValueError(f"chunk_size must be an integer >= 1 (loads per chunk), got {chunk_size!r}")
    return int(chunk_size)


def check_guess(guess, z_unloaded: np.ndarray) -> np.ndarray:
    """A start for the solver: ``z_unloaded`` for None, else ``guess`` as a flat float array of the
    same size (ValueError otherwise)."""
    if guess is None:
        return z_unloaded
    z0 = real_array(guess, "guess must be an array of numbers (the collocation unknowns)").ravel()
    if z0.shape != z_unloaded.shape:
        raise ValueError(f"guess must have {z_unloaded.size} entries (the mesh's unknowns), got {z0.size}")
    return z0
