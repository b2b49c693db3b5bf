"""TOML configuration of a spatial member, its spatial load set and the PRB fit (for the CLI).

The spatial sibling of :mod:`prbcas.io.config`, with the same strict validation: every
:class:`~prbcas.io.config.ConfigError` is one line naming the file, the key, the value and what is
allowed (the checks are the planar reader's :class:`prbcas.io.config.ConfigReader`, with the
spatial hints for missing keys)::

    [member]
    kind = "spatial"             # required: marks a spatial config
    length = 27.0                # mm
    EI = 88.78                   # N·mm²: a number or expression in s, or [EI1, EI2]
    GJ = 66.75                   # N·mm²
    curvature = "1/27"           # planar κ0 (1/mm), or [u1, u2, u3] in the material frame
    name = "CTR inner tube"      # optional
    [loads]
    kind = "spherical"           # "spherical": f, directions, m, moment_axes | "grid": fx, fy, fz, mx, my, mz
    f = [0.0, 0.0075, 4]         # N: [start, stop, count] or a number (magnitudes >= 0)
    directions = 26
    m = [0.0, 0.2, 3]            # N·mm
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

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..io.config import MAX_DOF, MAX_LOADS, SOLVERS, ConfigError, ConfigReader
from ..io.config import REQUIRED_HINTS as PLANAR_HINTS
from ..planar.collocation import Mesh
from .fit import check_lengths
from .loads import COLUMNS, SpatialLoadSet
from .member import Rod

SECTIONS = {
    "member": ("kind", "length", "EI", "GJ", "curvature", "name"),
    "loads": ("kind", "f", "directions", "m", "moment_axes", *COLUMNS),
    "prb": ("dof", "lengths"),
    "mesh": ("intervals", "degree"),
    "solver": ("solver",),
}
LOAD_KINDS = {"spherical": ("f", "directions", "m", "moment_axes"), "grid": COLUMNS}
#: What to give for a required entry, used in the "is missing" messages.
REQUIRED_HINTS = {
    "loads.kind": 'give kind = "spherical" (f, directions, m, moment_axes) or "grid" (fx, fy, fz, mx, my, mz)',
}


@dataclass
class SpatialConfig:
    """A validated spatial configuration (fields as :class:`prbcas.config.Config`, with a Rod)."""

    source: str
    rod: Rod
    loads: SpatialLoadSet
    load_spec: dict
    dof: list
    lengths: list | None = None
    mesh: Mesh = field(default_factory=Mesh)
    solver: str = "newton"


def is_spatial(data: dict) -> bool:
    """True for a parsed document with ``[member] kind = "spatial"``."""
    member = data.get("member") if isinstance(data, dict) else None
    return isinstance(member, dict) and member.get("kind") == "spatial"


def parse_spatial_config(data: dict, source: str = "<config>") -> SpatialConfig:
    """Validate parsed TOML data and build the Rod, SpatialLoadSet and options.

    Raises
    ------
    ConfigError
        On any unknown key, missing key, wrong type or out-of-range value.
    """
    r = ConfigReader(source, hints={**PLANAR_HINTS, **REQUIRED_HINTS})
    r.table(data, "", tuple(SECTIONS))
    for sec in ("member", "loads"):
        if sec not in data:
            raise ConfigError(f"{source}: [{sec}] is missing; a spatial config needs [member] (kind = \"spatial\", "
                              "length, EI, GJ) and [loads]")
    mb = r.table(data["member"], "member", SECTIONS["member"])
    for key in ("kind", "length", "EI", "GJ"):
        if key not in mb:
            raise ConfigError(f"{source}: member.{key} is missing; a spatial member needs kind = \"spatial\", "
                              "length (mm), EI and GJ (N*mm^2)")
    if mb["kind"] != "spatial":
        r.fail("member.kind", mb["kind"], 'must be "spatial" in a spatial config')

    def profiles(key, value, sizes):
        if isinstance(value, list):
            if len(value) not in sizes:
                r.fail(key, value, f"must be one profile or a list of {' or '.join(map(str, sizes))}")
            return [r.profile(f"{key}[{i}]", v) for i, v in enumerate(value)]
        return r.profile(key, value)

    length = r.number("member.length", mb["length"], positive=True)
    EI = profiles("member.EI", mb["EI"], (2,))
    GJ = r.profile("member.GJ", mb["GJ"])
    curvature = profiles("member.curvature", mb.get("curvature", 0.0), (3,))
    name = mb.get("name", Path(source).stem if source != "<config>" else "")
    if not isinstance(name, str):
        r.fail("member.name", name, "must be a string")
    try:
        rod = Rod(length, EI, GJ, curvature=curvature, name=name)
    except ValueError as exc:
        text = str(exc)
        key = next((f"member.{k}" for k in ("GJ", "EI", "curvature") if text.startswith(k)), "member")
        r.fail(key, mb.get(key.split(".")[-1], mb), text)

    ld = r.table(data["loads"], "loads", SECTIONS["loads"], ("kind",))
    kind = ld["kind"]
    if kind not in LOAD_KINDS:
        r.fail("loads.kind", kind, f"must be one of {', '.join(repr(k) for k in LOAD_KINDS)}")
    for k in ld:
        if k != "kind" and k not in LOAD_KINDS[kind]:
            r.fail(f"loads.{k}", ld[k], f"not a key of kind = {kind!r}; allowed are {', '.join(LOAD_KINDS[kind])}")
    if kind == "spherical":
        if "f" not in ld or "directions" not in ld:
            raise ConfigError(f"{source}: kind = \"spherical\" needs f (force magnitudes, N) and directions (a count)")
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
        build = SpatialLoadSet.spherical
    else:
        if not any(k in ld for k in COLUMNS):
            raise ConfigError(f"{source}: [loads] gives none of {', '.join(COLUMNS)}; give at least one")
        spec = {c: r.load_range(f"loads.{c}", ld.get(c, 0.0)) for c in COLUMNS}
        count = math.prod(v[2] if isinstance(v, tuple) else 1 for v in spec.values())
        if count > MAX_LOADS:
            r.fail("loads", {c: ld.get(c) for c in COLUMNS}, f"gives {count} loads; at most {MAX_LOADS} allowed")
        build = SpatialLoadSet.grid
    try:
        loads = build(**spec)
    except ValueError as exc:
        r.fail("loads", ld, str(exc))
    load_spec = {"kind": kind, **{k: list(v) if isinstance(v, tuple) else v for k, v in spec.items()}}

    p = r.table(data.get("prb", {}), "prb", SECTIONS["prb"])
    dof = p.get("dof", 3)
    dofs = ([r.integer(f"prb.dof[{i}]", d, 1, MAX_DOF) for i, d in enumerate(dof)] if isinstance(dof, list)
            else [r.integer("prb.dof", dof, 1, MAX_DOF)])
    if not dofs or len(set(dofs)) != len(dofs):
        r.fail("prb.dof", dof, f"must be an integer in [1, {MAX_DOF}] or a non-empty list of distinct ones")
    lengths = None
    if "lengths" in p:
        lv = p["lengths"]
        if isinstance(dof, list) or not isinstance(lv, list):
            r.fail("prb.lengths", lv, "needs a single integer prb.dof and a list of that many lengths (mm)")
        lengths = [r.number(f"prb.lengths[{i}]", v, positive=True) for i, v in enumerate(lv)]
        try:
            check_lengths(lengths, dofs[0], rod.length)
        except ValueError as exc:
            r.fail("prb.lengths", lv, str(exc))

    mesh = Mesh()
    if "mesh" in data:
        ms = r.table(data["mesh"], "mesh", SECTIONS["mesh"])
        mesh = Mesh(r.integer("mesh.intervals", ms.get("intervals", mesh.intervals), 1, 100000),
                    r.integer("mesh.degree", ms.get("degree", mesh.degree), 1, 12))
    solver = "newton"
    if "solver" in data:
        solver = r.table(data["solver"], "solver", SECTIONS["solver"]).get("solver", solver)
        if solver not in SOLVERS:
            r.fail("solver.solver", solver, f"must be one of {', '.join(repr(s) for s in SOLVERS)}")
    return SpatialConfig(source, rod, loads, load_spec, dofs, lengths, mesh, solver)


def load_spatial_config(path) -> SpatialConfig:
    """Read and validate a spatial TOML config file (:func:`parse_spatial_config`)."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such config file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: invalid TOML: {exc}") from None
    return parse_spatial_config(data, str(path))
