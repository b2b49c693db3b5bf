"""TOML configuration of a spatial member, its spatial load set and the PRB fit (for the CLI).

The spatial sibling of :mod:`prbcas.planar.config`, with the same strict validation: every
:class:`~prbcas.io.config_reader.ConfigError` is one line naming the file, the key, the value and
what is allowed (the checks of :class:`prbcas.io.config_reader.ConfigReader`; ``[prb]``, ``[mesh]``
and ``[solver]`` are read as in a planar config, by :mod:`prbcas.io.config_sections`)::

    [member]
    kind = "spatial"             # required: marks a spatial config
    length = 27.0                # mm
    EI = 88.78                   # N·mm²: a number or expression in s, or [EI1, EI2]
    GJ = 66.75                   # N·mm²
    curvature = "1/27"           # planar κ0 (1/mm), or [u1, u2, u3] in the material frame
    name = "CTR inner tube"      # optional
    linear_density = 0.00127     # optional: mass per length (kg/m), for [loads] gravity
    [loads]
    kind = "spherical"           # "spherical": f, directions, m, moment_axes | "grid": fx, fy, fz, mx, my, mz
    f = [0.0, 0.0075, 4]         # N: [start, stop, count] or a number (magnitudes >= 0)
    directions = 26
    m = [0.0, 0.2, 3]            # N·mm
    # optional loads along the rod, the same for every load of the set (dead, base frame):
    gravity = true               # the rod's weight along −z (needs member.linear_density), or a direction [gx, gy, gz]
    distributed = [0.0, "1e-4*s", 0.0]            # (qx, qy, qz) in N/mm: numbers or expressions in s
    point_loads = [[13.5, 0, 0.01, 0, 0, 0, 0]]   # [s, fx, fy, fz, mx, my, mz] rows, 0 < s <= S (mm; N, N·mm)
    [prb]
    dof = [3, 4, 10, 20]         # joints n (each a 3-DoF spherical joint)
    [mesh]                       # optional
    intervals = 16
    degree = 5
    [solver]                     # optional
    solver = "newton"

:func:`is_spatial` tells a CLI which parser a parsed document needs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..io import config_sections as sections
from ..io.config_reader import ConfigError, ConfigReader, read_toml
from .config_loads import ALONG_KEYS, read_along
from .fit import check_lengths
from .loads import COLUMNS, SpatialLoadSet
from .member import Rod

SECTIONS = {
    "member": ("kind", "length", "EI", "GJ", "curvature", "name", "linear_density"),
    "loads": ("kind", "f", "directions", "m", "moment_axes", *COLUMNS, *ALONG_KEYS),
    "prb": ("dof", "lengths"),
    "mesh": sections.MESH_KEYS,
    "solver": sections.SOLVER_KEYS,
}
LOAD_KINDS = {"spherical": ("f", "directions", "m", "moment_axes"), "grid": COLUMNS}
#: What to give for a required entry, used in the "is missing" messages.
REQUIRED_HINTS = {
    "loads.kind": 'give kind = "spherical" (f, directions, m, moment_axes) or "grid" (fx, fy, fz, mx, my, mz)',
}


@dataclass(kw_only=True)
class SpatialConfig(sections.MemberConfig):
    """A validated spatial configuration: the fields of :class:`~prbcas.io.config_sections.MemberConfig`
    and ``rod``, a :class:`~prbcas.spatial.Rod`."""

    rod: Rod


def is_spatial(data: dict) -> bool:
    """True for a parsed document with ``[member] kind = "spatial"``."""
    member = data.get("member") if isinstance(data, dict) else None
    return isinstance(member, dict) and member.get("kind") == "spatial"


def _profiles(r: ConfigReader, key: str, value, sizes):
    """One profile, or a list of ``sizes`` profiles (EI1, EI2; u1, u2, u3)."""
    if isinstance(value, list):
        if len(value) not in sizes:
            r.fail(key, value, f"must be one profile or a list of {' or '.join(map(str, sizes))}")
        return [r.profile(f"{key}[{i}]", v) for i, v in enumerate(value)]
    return r.profile(key, value)


def _read_member(r: ConfigReader, data: dict) -> Rod:
    """``[member]``: kind = "spatial", length, EI (one or two), GJ, curvature (κ0 or u0) and name."""
    mb = r.table(data["member"], "member", SECTIONS["member"])
    for key in ("kind", "length", "EI", "GJ"):
        if key not in mb:
            raise ConfigError(f"{r.source}: member.{key} is missing; a spatial member needs kind = \"spatial\", "
                              "length (mm), EI and GJ (N*mm^2)")
    if mb["kind"] != "spatial":
        r.fail("member.kind", mb["kind"], 'must be "spatial" in a spatial config')
    length = r.number("member.length", mb["length"], positive=True)
    EI = _profiles(r, "member.EI", mb["EI"], (2,))
    GJ = r.profile("member.GJ", mb["GJ"])
    curvature = _profiles(r, "member.curvature", mb.get("curvature", 0.0), (3,))
    name = sections.read_name(r, mb, "member.name")
    density = r.number("member.linear_density", mb["linear_density"], positive=True) \
        if "linear_density" in mb else None
    try:
        rod = Rod(length, EI, GJ, curvature=curvature, name=name)
        rod.linear_density = density
        return rod
    except ValueError as exc:
        text = str(exc)
        key = next((f"member.{k}" for k in ("GJ", "EI", "curvature") if text.startswith(k)), "member")
        r.fail(key, mb.get(key.split(".")[-1], mb), text)


def _spherical_spec(r: ConfigReader, ld: dict) -> dict:
    """The spherical load set's magnitudes f and m (>= 0), the direction count and moment_axes."""
    if "f" not in ld or "directions" not in ld:
        raise ConfigError(f"{r.source}: kind = \"spherical\" needs f (force magnitudes, N) and directions (a count)")
    spec = {"f": r.load_range("loads.f", ld["f"]), "directions": r.integer("loads.directions", ld["directions"]),
            "m": r.load_range("loads.m", ld.get("m", 0.0))}
    axes = ld.get("moment_axes", True)
    if not isinstance(axes, bool):
        r.fail("loads.moment_axes", axes, "must be true or false")
    spec["moment_axes"] = axes
    for key in ("f", "m"):
        v = spec[key]
        if min(v[:2] if isinstance(v, tuple) else (v,)) < 0:
            r.fail(f"loads.{key}", ld.get(key), "magnitudes must be >= 0 (the directions give the sign)")
    return spec


def _read_loads(r: ConfigReader, data: dict, rod: Rod) -> tuple[SpatialLoadSet, dict]:
    """``[loads]``: a spherical or grid (fx … mz) spatial load set with its loads along the rod
    (:func:`prbcas.spatial.config_loads.read_along`), and its plain record."""
    ld = r.table(data["loads"], "loads", SECTIONS["loads"], ("kind",))
    along = {k: ld[k] for k in ALONG_KEYS if k in ld}
    ld = {k: v for k, v in ld.items() if k not in ALONG_KEYS}
    kind = sections.read_load_kind(r, ld, LOAD_KINDS, what="key")
    if kind == "spherical":
        spec, build = _spherical_spec(r, ld), SpatialLoadSet.spherical
    else:
        spec, build = sections.read_load_ranges(r, ld, COLUMNS), SpatialLoadSet.grid
    try:
        loads = build(**spec)
    except ValueError as exc:
        r.fail("loads", ld, str(exc))
    record = sections.load_spec(kind, spec)
    if not along:
        return loads, record
    point_loads, distributed = read_along(r, along, rod)
    record.update(along)
    return SpatialLoadSet(loads.wrenches, point_loads=point_loads, distributed=distributed), record


def parse_spatial_config(data: dict, source: str = "<config>") -> SpatialConfig:
    """Validate parsed TOML data and build the Rod, SpatialLoadSet and options.

    Raises
    ------
    ConfigError
        On any unknown key, missing key, wrong type or out-of-range value.
    """
    r = ConfigReader(source, REQUIRED_HINTS)
    sections.read_document(r, data, SECTIONS)
    for sec in ("member", "loads"):
        if sec not in data:
            raise ConfigError(f"{source}: [{sec}] is missing; a spatial config needs [member] (kind = \"spatial\", "
                              "length, EI, GJ) and [loads]")
    rod = _read_member(r, data)
    loads, spec = _read_loads(r, data, rod)
    _, dofs, lengths = sections.read_prb(r, data, SECTIONS["prb"], check_lengths, rod.length)
    return SpatialConfig(source=source, rod=rod, loads=loads, load_spec=spec, dof=dofs, lengths=lengths,
                         mesh=sections.read_mesh(r, data), solver=sections.read_solver(r, data))


def load_spatial_config(path) -> SpatialConfig:
    """Read and validate a spatial TOML config file (:func:`prbcas.io.config_reader.read_toml`,
    :func:`parse_spatial_config`)."""
    path = Path(path)
    return parse_spatial_config(read_toml(path), str(path))
