"""What the io dispatch needs to know of a kind of PRB model, and the registry of the kinds.

Each member kind describes its chain in a :class:`ModelKind` (:data:`prbcas.planar.export.KIND`,
:data:`prbcas.spatial.export.KIND`): the CasADi Functions its export writes, the C file's name and
comment, its JSON model document and how to read one back. :func:`prbcas.io.export.export_model`,
:func:`~prbcas.io.export.write_model` and :func:`~prbcas.io.export.read_model` do the rest (checked
all-or-nothing writes, canonical JSON, size and nesting bounds) the same way for every kind. The
planar kind is the default; others are registered by their package (:mod:`prbcas.spatial.robots`),
so that this package imports none of them. :func:`builder_for` picks a writer the same way for
:func:`prbcas.io.mjcf.to_mjcf` and :func:`prbcas.io.urdf.to_urdf`, whose own registries
(``OTHER_WRITERS``) hold the MJCF and URDF writers.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class ModelKind:
    """One kind of PRB model, as the exports and model files see it.

    Attributes
    ----------
    model_type : type
        The model class (``PRBModel``, ``SpatialPRBModel``).
    document_kind : str or None
        The ``"kind"`` entry of its JSON model file (``"spatial-prb"``); None for files without one
        (the planar chain's).
    function_names : tuple of str
        Every Function an export may write, in order (one missing from an export is removed from
        the folder as a stale file of an earlier export).
    exported_functions : callable
        ``model → {name: casadi.Function}``, the model's numbers embedded.
    c_name : str
        Base name of the generated C source and header.
    c_preamble : callable
        ``(model, names) → str``, the comment put before the generated C code.
    document : callable
        ``(model, **extra) → dict``, the JSON model document with provenance ``extra``.
    from_document : callable
        ``dict → model``; raises ValueError or TypeError saying what is wrong.
    c_solve : callable or None
        ``model → prbcas.io.c_solve.CSolve``: the header's size macros and the C Newton solve of the
        equilibrium (``<prefix>_equilibrium_solve``); None for a kind whose C code has neither.
    """

    model_type: type
    document_kind: str | None
    function_names: tuple
    exported_functions: Callable
    c_name: str
    c_preamble: Callable
    document: Callable
    from_document: Callable
    c_solve: Callable | None = None


#: The registered kinds other than the planar default, by model type.
OTHER_KINDS: dict = {}


def register_kind(kind: ModelKind) -> None:
    """Let the io dispatch export, write and read ``kind.model_type`` models (idempotent)."""
    OTHER_KINDS[kind.model_type] = kind


def kind_of_model(model, default: ModelKind) -> ModelKind:
    """The registered kind of ``model``'s type, else ``default`` (which refuses what it cannot handle)."""
    return OTHER_KINDS.get(type(model), default)


def kind_of_document(data, default: ModelKind) -> ModelKind:
    """The registered kind whose ``document_kind`` is ``data["kind"]``, else ``default``."""
    if isinstance(data, dict):
        for kind in OTHER_KINDS.values():
            if kind.document_kind is not None and data.get("kind") == kind.document_kind:
                return kind
    return default


def builder_for(model, default_type: type, default, others: dict, function: str):
    """``default`` for a ``default_type`` model, else the builder ``others`` registered for its type.

    Raises
    ------
    ValueError
        Saying which model types ``function`` (the public name, for the message) accepts.
    """
    build = default if isinstance(model, default_type) else others.get(type(model))
    if build is None:
        raise ValueError(f"{function} needs a prbcas PRBModel or a registered model type "
                         f"({', '.join(t.__name__ for t in others) or 'none'}), got {type(model).__name__}")
    return build
