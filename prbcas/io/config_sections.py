"""The config sections both member kinds read alike: [prb], [mesh], [solver], a member's name and loads.

A planar config (:mod:`prbcas.planar.config`) and a spatial one (:mod:`prbcas.spatial.config`)
differ in their member section and their load kinds; the rest is read here, by one reader each, so
that the same mistake gets the same message in both:

* :func:`read_document`: the nesting bound and the known sections;
* :func:`read_name`: a member's optional ``name`` (default: the file's stem);
* :func:`read_load_kind`, :func:`read_load_ranges`, :func:`load_spec`: the ``kind`` of ``[loads]``,
  its ``[start, stop, count]`` components (at most :data:`MAX_LOADS` loads), and the plain record
  of them;
* :func:`read_loads_along`: the loads along the member of ``[loads]`` (``gravity``, ``distributed``,
  ``point_loads``), applied to every load of the set;
* :func:`read_prb`: ``dof`` (an integer or a list of distinct integers in [1, MAX_DOF]) and the
  optional ``lengths`` of a single DoF;
* :func:`read_mesh`, :func:`read_solver`: the collocation mesh and the solver.

:class:`MemberConfig` holds what every validated config carries.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from ..core.limits import MAX_DOF, MAX_LOADS, MAX_NESTING, nesting_depth
from ..core.member_loads import weight_per_length
from ..core.mesh import Mesh
from .config_reader import ConfigError, ConfigReader

#: The continuum solvers a config may name.
SOLVERS = ("newton", "ipopt")
#: Keys of the sections read here.
MESH_KEYS = ("intervals", "degree")
SOLVER_KEYS = ("solver",)
#: Keys of ``[loads]`` for loads along the member (:func:`read_loads_along`), beside the load kind's.
ALONG_KEYS = ("gravity", "distributed", "point_loads")


@dataclass(kw_only=True)
class MemberConfig:
    """What every validated config holds besides its member.

    Attributes
    ----------
    source : str
        The file it was read from (or a label for in-memory data).
    loads : LoadSet or SpatialLoadSet
    load_spec : dict
        The ``[loads]`` section as plain data (ranges as ``[start, stop, count]``), for records of
        what was run.
    dof : list of int
        The DoFs to fit (from ``[prb] dof``; ``[3]`` when the section is absent).
    lengths : list of float or None
        Segment lengths (mm) for a single DoF, or None for equal lengths S/n.
    mesh : Mesh
    solver : str
        ``"newton"`` or ``"ipopt"``.
    """

    source: str
    loads: object
    load_spec: dict
    dof: list
    lengths: list | None = None
    mesh: Mesh = field(default_factory=Mesh)
    solver: str = "newton"

    def along_keywords(self) -> dict:
        """``point_loads=`` and ``distributed=`` of :func:`prbcas.solve_beam` / :func:`prbcas.spatial.solve_rod`
        for the config's loads along the member (the same for every load of the set; empty without any)."""
        along = self.loads.along
        out = {}
        if along.arcs.size:
            out["point_loads"] = [(float(a), *map(float, v)) for a, v in zip(along.arcs, along.values[0])]
        if along.shapes is not None:
            out["distributed"] = tuple(float(k) * sh if isinstance(sh, float) else sh
                                       for sh, k in zip(along.shapes, along.coefficients[0]))
        return out


def read_document(r: ConfigReader, data, sections, required=()) -> dict:
    """The parsed document, refused if it nests deeper than MAX_NESTING or has an unknown section."""
    if nesting_depth(data) > MAX_NESTING:
        raise ConfigError(f"{r.source}: the document nests deeper than {MAX_NESTING} levels; a config nests 3")
    return r.table(data, "", tuple(sections), required)


def read_name(r: ConfigReader, table: dict, key: str) -> str:
    """The optional ``name`` of a member section (``key`` is its "section.name"); default the file's stem."""
    name = table.get("name", Path(r.source).stem if r.source != "<config>" else "")
    if not isinstance(name, str):
        r.fail(key, name, "must be a string")
    return name


def read_load_kind(r: ConfigReader, ld: dict, kinds: dict, what: str = "component") -> str:
    """``[loads] kind``, one of ``kinds`` (kind → its keys), with no key of another kind beside it."""
    kind = ld["kind"]
    if not isinstance(kind, str) or kind not in kinds:
        r.fail("loads.kind", kind, f"must be one of {', '.join(repr(k) for k in kinds)}")
    for k in ld:
        if k != "kind" and k not in kinds[kind] and k not in ALONG_KEYS:
            r.fail(f"loads.{k}", ld[k], f"not a {what} of kind = {kind!r}; allowed are {', '.join(kinds[kind])}")
    return kind


def read_load_ranges(r: ConfigReader, ld: dict, components) -> dict:
    """Each component's range or number (a component left out is 0), at most :data:`MAX_LOADS` loads in all."""
    if not any(k in ld for k in components):
        raise ConfigError(f"{r.source}: [loads] gives none of {', '.join(components)}; give at least one")
    spec = {c: r.load_range(f"loads.{c}", ld.get(c, 0.0)) for c in components}
    count = math.prod(v[2] if isinstance(v, tuple) else 1 for v in spec.values())
    if count > MAX_LOADS:
        r.fail("loads", {c: ld.get(c) for c in components}, f"gives {count} loads; at most {MAX_LOADS} allowed")
    return spec


def read_loads_along(r: ConfigReader, ld: dict, kind, length: float, linear_density=None) -> tuple:
    """``[loads]`` ``gravity``, ``distributed`` and ``point_loads``, for every load of the set.

    * ``gravity = [dx, dy]`` (or 3 components): the member's weight along that direction, from
      ``linear_density`` (kg/m, the member section's), :func:`prbcas.core.member_loads.weight_per_length`;
    * ``distributed = [qx, qy]`` (N/mm): numbers or expression strings in s (added to the weight);
    * ``point_loads = [[s, fx, fy, m], ...]``: point wrenches at 0 < s <= S (mm; N, N·mm).

    ``kind`` is the member kind's :class:`prbcas.core.member_loads.LoadKind`. Returns
    ``(point_loads mapping or None, distributed tuple or None, plain record)``.
    """
    nf, c, record = kind.forces, kind.size, {}
    dist = None
    if "distributed" in ld:
        v = ld["distributed"]
        if not isinstance(v, list) or len(v) != nf:
            r.fail("loads.distributed", v, f"must be [{', '.join(kind.distributed)}]: {nf} numbers (N/mm) or "
                   "expressions in s")
        dist = [r.profile(f"loads.distributed[{i}]", x) for i, x in enumerate(v)]
        record["distributed"] = list(dist)
    if "gravity" in ld:
        d = ld["gravity"]
        if not isinstance(d, list) or len(d) != nf:
            r.fail("loads.gravity", d, f"must be the direction of gravity: {nf} numbers, not all zero")
        d = [r.number(f"loads.gravity[{i}]", x) for i, x in enumerate(d)]
        if linear_density is None:
            r.fail("loads.gravity", ld["gravity"], "needs the member's mass per length: give linear_density (kg/m) "
                   "in the member's section")
        try:
            q = weight_per_length(linear_density, d)
        except ValueError as exc:
            r.fail("loads.gravity", ld["gravity"], str(exc))
        record["gravity"] = d
        dist = [float(g) for g in q] if dist is None else [
            x + float(g) if not isinstance(x, str) else f"({x}) + ({float(g)!r})" for x, g in zip(dist, q)]
    points = None
    if "point_loads" in ld:
        rows = ld["point_loads"]
        names = ", ".join(kind.wrench)
        if not isinstance(rows, list) or not rows:
            r.fail("loads.point_loads", rows, f"must be a list of [s, {names}] rows")
        points = {}
        for i, row in enumerate(rows):
            key = f"loads.point_loads[{i}]"
            if not isinstance(row, list) or len(row) != c + 1:
                r.fail(key, row, f"must be [s, {names}]: {c + 1} numbers (s in mm)")
            vals = [r.number(f"{key}[{k}]", x) for k, x in enumerate(row)]
            if not 0.0 < vals[0] <= length:
                r.fail(f"{key}[0]", row[0], f"a point load's arc position must be in (0, S] = (0, {length:g}] mm")
            points[vals[0]] = [a + b for a, b in zip(points.get(vals[0], [0.0] * c), vals[1:])]
        record["point_loads"] = [list(map(float, row)) for row in rows]
    return points, (tuple(dist) if dist is not None else None), record


def load_spec(kind: str, spec: dict) -> dict:
    """The plain record of a load section: its kind and each entry, ranges as lists."""
    return {"kind": kind, **{k: list(v) if isinstance(v, tuple) else v for k, v in spec.items()}}


def read_prb(r: ConfigReader, data: dict, keys, check_lengths, member_length: float):
    """``[prb]``: the table, the DoFs and the segment lengths (checked by ``check_lengths(l, n, S)``)."""
    p = r.table(data.get("prb", {}), "prb", keys)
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
            check_lengths(lengths, dofs[0], member_length)
        except ValueError as exc:
            r.fail("prb.lengths", lv, str(exc))
    return p, dofs, lengths


def read_mesh(r: ConfigReader, data: dict) -> Mesh:
    """``[mesh]`` (optional): intervals and degree within :class:`Mesh`'s bounds, memory included."""
    mesh = Mesh()
    if "mesh" in data:
        ms = r.table(data["mesh"], "mesh", MESH_KEYS)
        intervals = r.integer("mesh.intervals", ms.get("intervals", mesh.intervals), 1, Mesh.MAX_INTERVALS)
        degree = r.integer("mesh.degree", ms.get("degree", mesh.degree), 1, Mesh.MAX_DEGREE)
        try:
            mesh = Mesh(intervals, degree)
        except ValueError as exc:  # the memory bound of the mesh as a whole
            r.fail("mesh", {"intervals": intervals, "degree": degree}, str(exc))
    return mesh


def read_solver(r: ConfigReader, data: dict) -> str:
    """``[solver] solver`` (optional), one of :data:`SOLVERS`; default ``"newton"``."""
    solver = "newton"
    if "solver" in data:
        sv = r.table(data["solver"], "solver", SOLVER_KEYS)
        solver = sv.get("solver", solver)
        if not isinstance(solver, str) or solver not in SOLVERS:
            r.fail("solver.solver", solver, f"must be one of {', '.join(repr(s) for s in SOLVERS)}")
    return solver
