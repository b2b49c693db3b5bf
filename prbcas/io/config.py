"""TOML configuration files: a member, its load set and the PRB fit options.

A config file describes one flexible member (Section II), the loading conditions w^q of Eq. (8) and
the DoFs of Algorithm 2::

    [beam]
    length = 27.0                # mm
    EI = 88.78                   # N·mm²: a number, or an expression in s
    curvature = "1/27"           # 1/mm: a number, or an expression in s; 0 for straight
    name = "CTR inner tube"      # optional
    [loads]
    kind = "polar"               # "polar": f, psi, m   |   "grid": fx, fy, m
    f = [0.0, 0.0075, 11]        # N:    [start, stop, count]  (or a single number)
    psi = [0.0, "2*pi", 31]      # rad
    m = [0.0, 0.2, 20]           # N·mm
    [prb]
    dof = [3, 4, 10]             # an integer or a list of integers >= 1
    # lengths = [9.0, 9.0, 9.0]  # optional, only with a single integer dof; must sum to length
    # links = "chord"            # optional: "arc" (default, the paper's) or "chord" (see fit_prb)
    [mesh]                       # optional: collocation mesh of the continuum solve
    intervals = 16               # bounded by a memory estimate (prbcas.Mesh.memory_estimate)
    degree = 5                   # 1 to 9 (CasADi's Legendre collocation)
    [solver]                     # optional
    solver = "newton"            # "newton" | "ipopt"

The file is read with the standard library's :mod:`tomllib`. Validation is strict: unknown sections
or keys, wrong types, counts below 1, non-finite numbers and expressions outside the whitelist of
:class:`prbcas.expressions.SafeExpression` (never Python's ``eval``) are all rejected with a
:class:`ConfigError` whose one-line message names the file, the key, the bad value and what is
allowed; so are files over 1 MiB or nesting deeper than :data:`prbcas.core.limits.MAX_NESTING`, DoFs
above :data:`prbcas.core.limits.MAX_DOF`, and a curvature the mesh cannot resolve
(:meth:`prbcas.Mesh.check_member`). A load component left out of ``[loads]`` is 0. The start and
stop of a range may be a number or a constant expression string such as ``"2*pi"`` (the same whitelist, without ``s``).
"""

from __future__ import annotations

import math
import numbers
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..core.limits import MAX_DOF, MAX_NESTING, nesting_depth
from ..core.profiles.expressions import ExpressionError, SafeExpression
from ..planar import Beam, Mesh
from ..planar.fit.decoupled import LINKS
from ..planar.fit.joints import check_lengths
from ..planar.loads import LoadSet

#: Allowed keys of each section (``None``: the section is optional).
SECTIONS = {
    "beam": ("length", "EI", "curvature", "name"),
    "loads": ("kind", "f", "psi", "fx", "fy", "m"),
    "prb": ("dof", "lengths", "links"),
    "mesh": ("intervals", "degree"),
    "solver": ("solver",),
}
REQUIRED_SECTIONS = ("beam", "loads")
#: What to give for each required entry, used in the "is missing" messages.
REQUIRED_HINTS = {
    "[beam]": "a config needs a [beam] section with length and EI",
    "[loads]": 'a config needs a [loads] section with kind = "polar" (f, psi, m) or "grid" (fx, fy, m)',
    "beam.length": "give the member's arc length S, a positive number (mm)",
    "beam.EI": ('give the flexural rigidity EI (N*mm^2): a positive number or an expression in s such as '
                '"50*(1 - s/100)"'),
    "loads.kind": 'give kind = "polar" (components f, psi, m) or "grid" (components fx, fy, m)',
}
LOAD_KINDS = {"polar": ("f", "psi", "m"), "grid": ("fx", "fy", "m")}
LOAD_UNITS = {"f": "N", "psi": "rad", "fx": "N", "fy": "N", "m": "N*mm"}
SOLVERS = ("newton", "ipopt")
#: Largest number of loads accepted from a config file.
MAX_LOADS = 10_000_000
#: Largest config file read (bytes); a config is a few hundred bytes.
MAX_CONFIG_BYTES = 1 * 2**20


class ConfigError(ValueError):
    """An invalid configuration file; the message names the file, the key and what is allowed."""


@dataclass
class Config:
    """A validated configuration.

    Attributes
    ----------
    source : str
        The file it was read from (or a label for in-memory data).
    beam : Beam
    loads : LoadSet
    load_spec : dict
        The ``[loads]`` section as plain data (ranges as ``[start, stop, count]`` floats/ints), for
        records of what was run.
    dof : list of int
        The DoFs to fit (from ``[prb] dof``; ``[3]`` when the section is absent).
    lengths : list of float or None
        Segment lengths (mm) for a single DoF, or None for equal lengths S/n.
    links : str
        Link lengths of the fit (``[prb] links``): ``"arc"`` (default) or ``"chord"`` (:func:`prbcas.fit_prb`).
    mesh : Mesh
    solver : str
        ``"newton"`` or ``"ipopt"``.
    """

    source: str
    beam: Beam
    loads: LoadSet
    load_spec: dict
    dof: list
    lengths: list | None = None
    mesh: Mesh = field(default_factory=Mesh)
    solver: str = "newton"
    links: str = "arc"

    def summary(self) -> dict:
        """Plain data describing the run (beam, loads, mesh, solver), JSON-ready."""
        return {
            "beam": self.beam.to_dict(),
            "loads": dict(self.load_spec, count=len(self.loads),
                          max_abs=[float(v) for v in self.loads.max_abs]),
            "mesh": {"intervals": int(self.mesh.intervals), "degree": int(self.mesh.degree)},
            "solver": self.solver,
        }


class ConfigReader:
    """Typed-value checks of a config file; each failure is a one-line ConfigError naming the file.

    Shared by the planar reader here and the spatial one (:mod:`prbcas.spatial.config`);
    ``hints`` maps a missing required key ("section.key" or "[section]") to what to give.
    """

    def __init__(self, source: str, hints: dict | None = None):
        self.source = source
        self.hints = REQUIRED_HINTS if hints is None else hints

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


def parse_config(data: dict, source: str = "<config>") -> Config:
    """Validate parsed TOML data and build the Beam, LoadSet and options.

    Parameters
    ----------
    data : dict
        The parsed TOML document.
    source : str
        Name used in error messages (normally the file path).

    Returns
    -------
    Config

    Raises
    ------
    ConfigError
        On any unknown key, missing required key, wrong type or out-of-range value.
    """
    r = ConfigReader(source)
    if nesting_depth(data) > MAX_NESTING:
        raise ConfigError(f"{source}: the document nests deeper than {MAX_NESTING} levels; a config nests 3")
    r.table(data, "", tuple(SECTIONS), REQUIRED_SECTIONS)

    # [beam]
    b = r.table(data["beam"], "beam", SECTIONS["beam"], ("length", "EI"))
    length = r.number("beam.length", b["length"], positive=True)
    EI = r.profile("beam.EI", b["EI"])
    curvature = r.profile("beam.curvature", b.get("curvature", 0.0))
    name = b.get("name", Path(source).stem if source != "<config>" else "")
    if not isinstance(name, str):
        r.fail("beam.name", name, "must be a string")
    try:
        beam = Beam(length, EI, curvature, name=name)
    except ValueError as exc:
        key = "beam.EI" if str(exc).startswith("EI") else "beam.curvature" if "curvature" in str(exc) else "beam"
        shown = {"beam.EI": EI, "beam.curvature": curvature}.get(key, b)
        why = str(exc)
        echo = f"{key[5:]} = {shown!r} "  # the library repeats the value the message already shows
        r.fail(key, shown, why[len(echo):] if why.startswith(echo) else why)

    # [loads]
    ld = r.table(data["loads"], "loads", SECTIONS["loads"], ("kind",))
    kind = ld["kind"]
    if not isinstance(kind, str) or kind not in LOAD_KINDS:
        r.fail("loads.kind", kind, f"must be one of {', '.join(repr(k) for k in LOAD_KINDS)}")
    components = LOAD_KINDS[kind]
    for k in ld:
        if k != "kind" and k not in components:
            r.fail(f"loads.{k}", ld[k], f"not a component of kind = {kind!r}; allowed are {', '.join(components)}")
    if not any(k in ld for k in components):
        raise ConfigError(f"{source}: [loads] gives none of {', '.join(components)}; give at least one")
    spec = {c: r.load_range(f"loads.{c}", ld.get(c, 0.0)) for c in components}
    count = math.prod(v[2] if isinstance(v, tuple) else 1 for v in spec.values())
    if count > MAX_LOADS:
        r.fail("loads", {c: ld.get(c) for c in components}, f"gives {count} loads; at most {MAX_LOADS} allowed")
    try:
        loads = LoadSet.polar(**spec) if kind == "polar" else LoadSet.grid(**spec)
    except ValueError as exc:  # e.g. a ψ range beyond 2π (degrees given for radians)
        raise ConfigError(f"{source}: [loads]: {' '.join(str(exc).split())}") from None
    loads_spec = {"kind": kind, **{c: list(v) if isinstance(v, tuple) else v for c, v in spec.items()},
                  "units": {c: LOAD_UNITS[c] for c in components}}

    # [prb]
    p = r.table(data.get("prb", {}), "prb", SECTIONS["prb"])
    dof = p.get("dof", 3)
    if isinstance(dof, list):
        if not dof:
            r.fail("prb.dof", dof, f"must be an integer in [1, {MAX_DOF}] or a non-empty list of them")
        dofs = [r.integer(f"prb.dof[{i}]", d, 1, MAX_DOF) for i, d in enumerate(dof)]
        if len(set(dofs)) != len(dofs):
            r.fail("prb.dof", dof, "must not repeat a DoF")
    else:
        dofs = [r.integer("prb.dof", dof, 1, MAX_DOF)]
    lengths = None
    if "lengths" in p:
        lv = p["lengths"]
        if len(dofs) != 1 or isinstance(dof, list):
            r.fail("prb.lengths", lv, "needs a single integer prb.dof (lengths are per DoF)")
        if not isinstance(lv, list):
            r.fail("prb.lengths", lv, f"must be a list of {dofs[0]} positive numbers (mm)")
        lengths = [r.number(f"prb.lengths[{i}]", v, positive=True) for i, v in enumerate(lv)]
        try:
            check_lengths(lengths, dofs[0], beam.length)
        except ValueError as exc:
            r.fail("prb.lengths", lv, str(exc))

    links = p.get("links", "arc")
    if links not in LINKS:
        r.fail("prb.links", links, f"must be one of {', '.join(repr(k) for k in LINKS)}")

    # [mesh], [solver]
    mesh = Mesh()
    if "mesh" in data:
        ms = r.table(data["mesh"], "mesh", SECTIONS["mesh"])
        intervals = r.integer("mesh.intervals", ms.get("intervals", mesh.intervals), 1, Mesh.MAX_INTERVALS)
        degree = r.integer("mesh.degree", ms.get("degree", mesh.degree), 1, Mesh.MAX_DEGREE)
        try:
            mesh = Mesh(intervals, degree)
        except ValueError as exc:  # the memory bound of the mesh as a whole
            r.fail("mesh", {"intervals": intervals, "degree": degree}, str(exc))
    try:  # the unloaded shape must be resolvable on this mesh (a member that coils 1e5 times is not)
        mesh.check_member(beam)
    except ValueError as exc:
        r.fail("beam.curvature", b.get("curvature", 0.0), f"{exc} ([mesh] intervals = {mesh.intervals})")
    solver = "newton"
    if "solver" in data:
        sv = r.table(data["solver"], "solver", SECTIONS["solver"])
        solver = sv.get("solver", solver)
        if not isinstance(solver, str) or solver not in SOLVERS:
            r.fail("solver.solver", solver, f"must be one of {', '.join(repr(s) for s in SOLVERS)}")
    return Config(source, beam, loads, loads_spec, dofs, lengths, mesh, solver, links)


def load_config(path) -> Config:
    """Read and validate a TOML config file.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Config

    Raises
    ------
    ConfigError
        If the file cannot be read, is not valid TOML, or fails validation (see :func:`parse_config`).
    """
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_CONFIG_BYTES + 1)
        if len(raw) > MAX_CONFIG_BYTES:
            raise ConfigError(f"{path}: the config file is larger than {MAX_CONFIG_BYTES} bytes")
        data = tomllib.loads(raw.decode("utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such config file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, expected a TOML config file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{path}: the TOML nests too deeply to read; a config nests 3 levels") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: invalid TOML: not UTF-8 text") from None
    return parse_config(data, str(path))
