"""Argument checks at the public entry points, shared by both member kinds.

Each check turns what a caller passed into what the library computes with, or raises a
ValueError that says what is wrong and what is allowed, before anything is built or solved.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from .limits import MAX_LOADS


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
    kinds = {"U": "strings", "S": "bytes", "b": "booleans", "M": "dates", "m": "time spans"}
    if kind in kinds:
        raise ValueError(f"wrenches must be numbers [{cols}] {units}, got an array of {kinds[kind]}")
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


def check_wrench(wrench, names: tuple, units: str) -> np.ndarray:
    """One finite tip wrench with the components ``names`` as a float array, else ValueError.

    ``units`` completes the message, e.g. ``"(N, N, N·mm)"`` for the planar [fx, fy, m].
    """
    count = {3: "three", 6: "six"}.get(len(names), str(len(names)))
    what = f"{count} numbers [{', '.join(names)}] {units}"
    try:
        w = np.asarray(wrench, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"wrench must be {what}") from None
    if w.shape != (len(names),):
        raise ValueError(f"wrench must be {what}, got shape {w.shape}")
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
    z0 = np.asarray(guess, dtype=float).ravel()
    if z0.shape != z_unloaded.shape:
        raise ValueError(f"guess must have {z_unloaded.size} entries (the mesh's unknowns), got {z0.size}")
    return z0
