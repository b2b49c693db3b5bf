"""The loads along the rod of a spatial config's ``[loads]``: gravity, a distributed force and point wrenches.

Keys (all optional, applied to every load of the set)::

    gravity = true                 # the rod's weight along −z; or a direction [gx, gy, gz]; needs
                                   # [member] linear_density (kg/m)
    distributed = [qx, qy, qz]     # N/mm: numbers or expression strings in s, finite on [0, S]
    point_loads = [[s, fx, fy, fz, mx, my, mz], ...]   # 0 < s <= S (mm), wrench in N and N·mm

Gravity adds to the distributed force. Every error is one line naming the file and the key.
"""

from __future__ import annotations

from ..core.member_loads import SPATIAL, LoadLayout
from ..io.config_reader import ConfigReader
from .gravity import gravity_load
from .member import Rod

ALONG_KEYS = ("gravity", "distributed", "point_loads")


def _point_loads(r: ConfigReader, value, S: float) -> dict:
    """{s: (6,) wrench} from the rows [s, fx, fy, fz, mx, my, mz] (repeated arcs add up)."""
    if not isinstance(value, list) or not value:
        r.fail("loads.point_loads", value, "must be a non-empty list of [s, fx, fy, fz, mx, my, mz] rows")
    out: dict = {}
    for i, row in enumerate(value):
        key = f"loads.point_loads[{i}]"
        if not isinstance(row, list) or len(row) != 7:
            r.fail(key, row, "must be [s, fx, fy, fz, mx, my, mz]: 7 numbers (s in mm, N, N*mm)")
        s = r.number(f"{key}[0] (s)", row[0])
        if not 0.0 < s <= S:
            r.fail(f"{key}[0] (s)", row[0], f"the arc position must be in (0, S] = (0, {S:g}] mm")
        wrench = [r.number(f"{key}[{j}]", v) for j, v in enumerate(row[1:], start=1)]
        out[s] = [a + b for a, b in zip(out.get(s, [0.0] * 6), wrench)]
    return out


def _distributed(r: ConfigReader, value, S: float) -> list:
    if not isinstance(value, list) or len(value) != 3:
        r.fail("loads.distributed", value, "must be [qx, qy, qz] (N/mm): numbers or expression strings in s")
    comps = [r.profile(f"loads.distributed[{i}]", v) for i, v in enumerate(value)]
    try:
        LoadLayout(S, SPATIAL, (), comps)
    except ValueError as exc:
        r.fail("loads.distributed", value, str(exc))
    return comps


def _gravity(r: ConfigReader, value, rod: Rod):
    """The weight per length (3,) or None (gravity = false)."""
    if value is False:
        return None
    direction = (0.0, 0.0, -1.0)
    if isinstance(value, list):
        if len(value) != 3:
            r.fail("loads.gravity", value, "must be true, false or a direction [gx, gy, gz]")
        direction = tuple(r.number(f"loads.gravity[{i}]", v) for i, v in enumerate(value))
    elif value is not True:
        r.fail("loads.gravity", value, "must be true, false or a direction [gx, gy, gz]")
    if rod.linear_density is None:
        r.fail("loads.gravity", value, "needs the rod's mass per length: give [member] linear_density (kg/m)")
    try:
        return gravity_load(rod, direction)
    except ValueError as exc:
        r.fail("loads.gravity", value, str(exc))


def read_along(r: ConfigReader, along: dict, rod: Rod) -> tuple:
    """(point_loads mapping or None, distributed (qx, qy, qz) or None) of the ``[loads]`` keys in ``along``."""
    S = rod.length
    points = _point_loads(r, along["point_loads"], S) if "point_loads" in along else None
    dist = _distributed(r, along["distributed"], S) if "distributed" in along else None
    weight = _gravity(r, along["gravity"], rod) if "gravity" in along else None
    if weight is not None:
        dist = [0.0, 0.0, 0.0] if dist is None else dist
        dist = [d + g if not isinstance(d, str) else (f"({d}) + {g!r}" if g else d) for d, g in zip(dist, weight)]
    return points, (tuple(dist) if dist is not None else None)
