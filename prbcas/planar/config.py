"""TOML configuration files of a planar member: the member, its load set and the PRB fit options.

A config file describes one flexible member (Section II), the loading conditions w^q of Eq. (8) and
the DoFs of Algorithm 2::

    [beam]
    length = 27.0                # mm
    EI = 88.78                   # N·mm²: a number, or an expression in s
    curvature = "1/27"           # 1/mm: a number, or an expression in s; 0 for straight
    name = "CTR inner tube"      # optional
    # linear_density = 0.0006    # optional: mass per length (kg/m), for [loads] gravity
    [loads]
    kind = "polar"               # "polar": f, psi, m   |   "grid": fx, fy, m
    f = [0.0, 0.0075, 11]        # N:    [start, stop, count]  (or a single number)
    psi = [0.0, "2*pi", 31]      # rad
    m = [0.0, 0.2, 20]           # N·mm
    # gravity = [0, -1]          # optional: the member's weight along this direction ([beam] linear_density)
    # distributed = [0, -1e-4]   # optional: (qx, qy) in N/mm, numbers or expressions in s
    # point_loads = [[13.5, 0, 1e-3, 0]]   # optional: [s, fx, fy, m] rows, 0 < s <= S (mm; N, N·mm)
    [prb]
    dof = [3, 4, 10]             # an integer or a list of integers >= 1
    # lengths = [9.0, 9.0, 9.0]  # optional, only with a single integer dof; must sum to length
    # links = "chord"            # optional: "arc" (default, the paper's) or "chord" (see fit_prb)
    [mesh]                       # optional: collocation mesh of the continuum solve
    intervals = 16               # bounded by a memory estimate (prbcas.Mesh.memory_estimate)
    degree = 5                   # 1 to 9 (CasADi's Legendre collocation)
    [solver]                     # optional
    solver = "newton"            # "newton" | "ipopt"

The file is read with the standard library's :mod:`tomllib` (:func:`prbcas.io.config_reader.read_toml`).
Validation is strict: unknown sections or keys, wrong types, counts below 1, non-finite numbers and
expressions outside the whitelist of :class:`prbcas.expressions.SafeExpression` (never Python's
``eval``) are all rejected with a :class:`~prbcas.io.config_reader.ConfigError` whose one-line
message names the file, the key, the bad value and what is allowed; so are files over 1 MiB or
nesting deeper than :data:`prbcas.core.limits.MAX_NESTING`, DoFs above
:data:`prbcas.core.limits.MAX_DOF`, and a curvature the mesh cannot resolve
(:meth:`prbcas.Mesh.check_member`). A load component left out of ``[loads]`` is 0. The start and
stop of a range may be a number or a constant expression string such as ``"2*pi"`` (the same
whitelist, without ``s``). The sections ``[prb]``, ``[mesh]`` and ``[solver]`` are read as in a
spatial config (:mod:`prbcas.io.config_sections`). The loads along the member (``gravity``,
``distributed``, ``point_loads``: :func:`prbcas.io.config_sections.read_loads_along`) act with
every load of the set; ``prbcas solve`` and ``fit`` carry them through the load set.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..core.limits import MAX_DOF, MAX_NESTING  # noqa: F401  (also read as prbcas.io.config.MAX_DOF, ...)
from ..core.member_loads import PLANAR
from ..io import config_sections as sections
from ..io.config_reader import MAX_CONFIG_BYTES, ConfigError, ConfigReader, read_toml  # noqa: F401
from ..io.config_sections import MAX_LOADS, SOLVERS, MemberConfig  # noqa: F401  (MAX_LOADS, SOLVERS: read here too)
from .fit.decoupled import LINKS
from .fit.joints import check_lengths
from .loads import LoadSet
from .member import Beam

#: Allowed keys of each section (``None``: the section is optional).
SECTIONS = {
    "beam": ("length", "EI", "curvature", "name", "linear_density"),
    "loads": ("kind", "f", "psi", "fx", "fy", "m", *sections.ALONG_KEYS),
    "prb": ("dof", "lengths", "links"),
    "mesh": sections.MESH_KEYS,
    "solver": sections.SOLVER_KEYS,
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
ALONG_UNITS = {"gravity": "direction", "distributed": "N/mm", "point_loads": "[mm, N, N, N*mm]"}


@dataclass(kw_only=True)
class Config(MemberConfig):
    """A validated planar configuration: the fields of :class:`~prbcas.io.config_sections.MemberConfig`
    and

    Attributes
    ----------
    beam : Beam
    links : str
        Link lengths of the fit (``[prb] links``): ``"arc"`` (default) or ``"chord"`` (:func:`prbcas.fit_prb`).
    """

    beam: Beam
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


def _read_beam(r: ConfigReader, data: dict) -> Beam:
    """``[beam]``: length, EI(s), κ0(s) and name; the Beam's own refusals as messages about their key."""
    b = r.table(data["beam"], "beam", SECTIONS["beam"], ("length", "EI"))
    length = r.number("beam.length", b["length"], positive=True)
    EI = r.profile("beam.EI", b["EI"])
    curvature = r.profile("beam.curvature", b.get("curvature", 0.0))
    name = sections.read_name(r, b, "beam.name")
    density = r.number("beam.linear_density", b["linear_density"], positive=True) if "linear_density" in b else None
    try:
        beam = Beam(length, EI, curvature, name=name)
        beam.linear_density = density
        return beam
    except ValueError as exc:
        key = "beam.EI" if str(exc).startswith("EI") else "beam.curvature" if "curvature" in str(exc) else "beam"
        shown = {"beam.EI": EI, "beam.curvature": curvature}.get(key, b)
        why = str(exc)
        echo = f"{key[5:]} = {shown!r} "  # the library repeats the value the message already shows
        r.fail(key, shown, why[len(echo):] if why.startswith(echo) else why)


def _read_loads(r: ConfigReader, data: dict, beam: Beam) -> tuple[LoadSet, dict]:
    """``[loads]``: a polar (f, ψ, m) or grid (fx, fy, m) load set with its loads along the member, and
    its plain record with units."""
    ld = r.table(data["loads"], "loads", SECTIONS["loads"], ("kind",))
    kind = sections.read_load_kind(r, ld, LOAD_KINDS)
    components = LOAD_KINDS[kind]
    spec = sections.read_load_ranges(r, ld, components)
    try:
        loads = LoadSet.polar(**spec) if kind == "polar" else LoadSet.grid(**spec)
    except ValueError as exc:  # e.g. a ψ range beyond 2π (degrees given for radians)
        raise ConfigError(f"{r.source}: [loads]: {' '.join(str(exc).split())}") from None
    points, dist, along = sections.read_loads_along(r, ld, PLANAR, beam.length, beam.linear_density)
    if points is not None or dist is not None:
        try:
            loads = LoadSet(loads.wrenches, point_loads=points, distributed=dist)
            loads.along.layout(beam.length)  # profiles finite on [0, S]
        except ValueError as exc:
            key = "loads.point_loads" if points is not None and "point" in str(exc) else "loads.distributed"
            r.fail(key, ld.get(key[6:], ld.get("gravity")), str(exc))
    units = {c: LOAD_UNITS[c] for c in components}
    units.update({k: ALONG_UNITS[k] for k in along})
    return loads, {**sections.load_spec(kind, spec), **along, "units": units}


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
    r = ConfigReader(source, REQUIRED_HINTS)
    sections.read_document(r, data, SECTIONS, REQUIRED_SECTIONS)
    beam = _read_beam(r, data)
    loads, spec = _read_loads(r, data, beam)
    p, dofs, lengths = sections.read_prb(r, data, SECTIONS["prb"], check_lengths, beam.length)
    links = p.get("links", "arc")
    if links not in LINKS:
        r.fail("prb.links", links, f"must be one of {', '.join(repr(k) for k in LINKS)}")
    mesh = sections.read_mesh(r, data)
    try:  # the unloaded shape must be resolvable on this mesh (a member that coils 1e5 times is not)
        mesh.check_member(beam)
    except ValueError as exc:
        r.fail("beam.curvature", data["beam"].get("curvature", 0.0), f"{exc} ([mesh] intervals = {mesh.intervals})")
    return Config(source=source, beam=beam, loads=loads, load_spec=spec, dof=dofs, lengths=lengths, mesh=mesh,
                  solver=sections.read_solver(r, data), links=links)


def load_config(path) -> Config:
    """Read and validate a planar TOML config file.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Config
        Its ``source`` the path, its member named after the file unless ``[beam] name`` is given.

    Raises
    ------
    ConfigError
        If the file cannot be read, is not valid TOML (:func:`prbcas.io.config_reader.read_toml`), or
        fails validation (see :func:`parse_config`).
    """
    path = Path(path)
    return parse_config(read_toml(path), str(path))
