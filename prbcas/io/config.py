"""TOML configs: the names both member kinds share, and the planar config under its old path.

A config is read by its member kind's module: :mod:`prbcas.planar.config` (``[beam]``, the
:func:`load_config` of the command line and of :func:`prbcas.load_config`) or
:mod:`prbcas.spatial.config` (``[member] kind = "spatial"``). Both rest on
:mod:`prbcas.io.config_reader` (the file, the typed-value checks, :class:`ConfigError`) and
:mod:`prbcas.io.config_sections` (the sections they share). Every name this module had before the
split, the planar reader's included, is importable from here.
"""

from __future__ import annotations

from ..core.limits import MAX_DOF, MAX_NESTING
from ..planar.config import (
    LOAD_KINDS,
    LOAD_UNITS,
    REQUIRED_HINTS,
    REQUIRED_SECTIONS,
    SECTIONS,
    Config,
    load_config,
    parse_config,
)
from .config_reader import MAX_CONFIG_BYTES, ConfigError, ConfigReader, read_toml
from .config_sections import MAX_LOADS, SOLVERS

__all__ = ["ConfigError", "ConfigReader", "Config", "load_config", "parse_config", "read_toml", "SECTIONS",
           "REQUIRED_SECTIONS", "REQUIRED_HINTS", "LOAD_KINDS", "LOAD_UNITS", "SOLVERS", "MAX_LOADS",
           "MAX_CONFIG_BYTES", "MAX_DOF", "MAX_NESTING"]
