"""Reading a TOML config: the file itself, and the typed-value checks every section reader uses.

Shared by the planar config (:mod:`prbcas.planar.config`) and the spatial one
(:mod:`prbcas.spatial.config`). Every failure is a :class:`ConfigError` whose one-line message names
the file, the key, the bad value (shortened to 80 characters) and what is allowed.
:func:`read_toml` reads a regular file of at most :data:`MAX_CONFIG_BYTES`
(:func:`prbcas.io.files.read_regular_file`: a FIFO or a device is refused, never waited on)
with the standard library's :mod:`tomllib`; :class:`ConfigReader` checks numbers, integers,
profiles (a number or an expression in s, validated by
:class:`prbcas.core.profiles.expressions.SafeExpression`, never ``eval``), constants and load
ranges, and the keys of a table. The section readers both kinds share are in
:mod:`prbcas.io.config_sections`.
"""

from __future__ import annotations

import math
import numbers
import tomllib
from pathlib import Path

from ..core.profiles.expressions import ExpressionError, SafeExpression
from .files import InputFileError, read_regular_file

#: Largest config file read (bytes); a config is a few hundred bytes.
MAX_CONFIG_BYTES = 1 * 2**20


class ConfigError(ValueError):
    """An invalid configuration file; the message names the file, the key and what is allowed."""


class ConfigReader:
    """Typed-value checks of a config file; each failure is a one-line ConfigError naming the file.

    Parameters
    ----------
    source : str
        The file name used in the messages.
    hints : dict, optional
        Maps a missing required key ("section.key" or "[section]") to what to give
        (:data:`prbcas.planar.config.REQUIRED_HINTS`, :data:`prbcas.spatial.config.REQUIRED_HINTS`).
    """

    def __init__(self, source: str, hints: dict | None = None):
        self.source = source
        self.hints = {} if hints is None else hints

    def fail(self, key: str, value, allowed: str):
        shown = repr(value)
        if len(shown) > 80:
            shown = shown[:77] + "..."
        msg = f"{self.source}: {key} = {shown}: {allowed}"
        raise ConfigError(" ".join(msg.split()))  # one line, whatever the value held

    def table(self, data, key: str, allowed, required=()):
        if not isinstance(data, dict):
            self.fail(key, data, "must be a table (a [section])")
        for k in data:
            if k not in allowed:
                self.fail(f"{key}.{k}" if key else k, data[k],
                          f"unknown key; allowed {'keys' if key else 'sections'} are {', '.join(allowed)}")
        for k in required:
            if k not in data:
                what = f"{key}.{k}" if key else f"[{k}]"
                raise ConfigError(f"{self.source}: {what} is missing; {self.hints.get(what, 'it is required')}")
        return data

    def number(self, key, value, positive=False):
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            self.fail(key, value, "must be a number" + (" > 0" if positive else ""))
        v = float(value)
        if not math.isfinite(v):
            self.fail(key, value, "must be a finite number")
        if positive and v <= 0:
            self.fail(key, value, "must be a number > 0")
        return v

    def integer(self, key, value, low=1, high=None):
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(key, value, f"must be an integer >= {low}" + (f" and <= {high}" if high else ""))
        if value < low or (high is not None and value > high):
            self.fail(key, value, f"must be an integer >= {low}" + (f" and <= {high}" if high else ""))
        return int(value)

    def profile(self, key, value):
        """A number or an expression string in s (validated by SafeExpression)."""
        if isinstance(value, str):
            try:
                SafeExpression(value)
            except ExpressionError as exc:
                self.fail(key, value, str(exc))
            return value
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            self.fail(key, value, "must be a number or an expression string in s such as \"50*(1 - s/100)\"")
        return self.number(key, value)

    def constant(self, key, value):
        """A number or a constant expression string such as "2*pi" (no s)."""
        if isinstance(value, str):
            try:
                expr = SafeExpression(value)
                v = float(expr(math.nan))  # anything that uses s gives NaN
            except (ExpressionError, ZeroDivisionError, ValueError, OverflowError) as exc:
                self.fail(key, value, f"must be a number or a constant expression: {exc}")
            if not math.isfinite(v):
                self.fail(key, value, "must be a number or a constant expression (no s) with a finite value")
            return v
        return self.number(key, value)

    def load_range(self, key, value):
        """``[start, stop, count]`` or a single number; returned as a LoadSet-ready spec."""
        if isinstance(value, list):
            if len(value) != 3:
                self.fail(key, value, "must be [start, stop, count] or a single number")
            start = self.constant(f"{key}[0] (start)", value[0])
            stop = self.constant(f"{key}[1] (stop)", value[1])
            count = self.integer(f"{key}[2] (count)", value[2], low=1)
            if count == 1 and start != stop:
                self.fail(key, value, "a count of 1 needs start == stop (or give a single number)")
            return (start, stop, count)
        if isinstance(value, str) or (isinstance(value, numbers.Real) and not isinstance(value, bool)):
            return self.constant(key, value)
        self.fail(key, value, "must be [start, stop, count] or a single number")


def read_toml(path) -> dict:
    """The parsed TOML document of the file at ``path``.

    Raises
    ------
    ConfigError
        Naming the file, if it is missing, a directory, a FIFO or device, unreadable, larger than
        :data:`MAX_CONFIG_BYTES`, not UTF-8, not valid TOML or nested too deeply to parse.
    """
    path = Path(path)
    try:
        raw = read_regular_file(path, MAX_CONFIG_BYTES, "config file")
    except InputFileError as exc:
        raise ConfigError(str(exc)) from None
    try:
        return tomllib.loads(raw.decode("utf-8-sig"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{path}: the TOML nests too deeply to read; a config nests 3 levels") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: invalid TOML: not UTF-8 text") from None
