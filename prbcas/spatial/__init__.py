"""Spatial members: a Kirchhoff rod continuum model and spatial PRB models (the paper's next step).

The sibling of the planar pipeline: :class:`Rod` and :class:`SpatialLoadSet` → the continuum
(:func:`solve_rod`, :func:`solve_rods`: collocation of the equilibrium equations, IPOPT and Newton)
→ spatial PRB chains fitted by the decoupled method (:func:`fit_prb`, Algorithm 2 in 3D) → their
errors (:func:`evaluate`).
"""

from ..core.options import RodNewtonOptions, RodOptions
from .chain import SpatialEquilibrium, SpatialPRBModel, spatial_chain_functions
from .fit import fit_prb
from .gravity import gravity_load
from .loads import SpatialLoadSet, sphere_directions
from .member import Rod
from .metrics import evaluate
from .robots import register as _register_robot_writers
from .solve import RodBatchSolution, RodSolution, solve_rod, solve_rods

_register_robot_writers()

__all__ = ["Rod", "SpatialLoadSet", "sphere_directions", "RodSolution", "RodBatchSolution", "solve_rod",
           "solve_rods", "SpatialPRBModel", "SpatialEquilibrium", "spatial_chain_functions", "fit_prb",
           "evaluate", "RodOptions", "RodNewtonOptions", "gravity_load"]
