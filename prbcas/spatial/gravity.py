"""The rod's own weight as a distributed load (N/mm), from its mass per length."""

from __future__ import annotations

from ..core.member_loads import STANDARD_GRAVITY, weight_per_length
from .member import Rod


def gravity_load(rod: Rod, direction=(0.0, 0.0, -1.0), g: float = STANDARD_GRAVITY) -> tuple:
    """The distributed force (qx, qy, qz) in N/mm of the rod's weight: q = ρA·g·d̂ / 1000.

    Parameters
    ----------
    rod : Rod
        A rod with a :attr:`Rod.linear_density` (kg/m), e.g. from ``Rod.tube(..., density=...)``.
    direction : 3 numbers
        Direction of gravity in the base frame (normalised here; default −z).
    g : float
        Gravitational acceleration (m/s²).

    Returns
    -------
    tuple of 3 floats
        For ``solve_rod(..., distributed=gravity_load(rod))`` or a :class:`SpatialLoadSet`'s ``distributed``.

    Raises
    ------
    ValueError
        Without a density, or for a direction that is not 3 finite numbers, not all zero.
    """
    if not isinstance(rod, Rod):
        raise ValueError(f"rod must be a prbcas.spatial.Rod, got {type(rod).__name__}")
    if rod.linear_density is None:
        raise ValueError("the rod's weight needs its mass per length: build it with Rod.tube(..., density=ρ in "
                         "kg/m³) or set rod.linear_density (kg/m)")
    q = weight_per_length(rod.linear_density, direction, g)
    if q.size != 3:
        raise ValueError(f"gravity direction of a spatial rod must be 3 numbers, got {direction!r}")
    return tuple(float(v) for v in q)
