"""prbcas: pseudo-rigid-body models of highly flexible members, on CasADi and IPOPT.

The pipeline (see README.md), one subpackage or module per stage:

    member          prbcas.planar.member        Beam (length, EI(s), κ0(s)), LoadSet (prbcas.planar.loads)
    continuum       prbcas.planar             collocation (Eq. 3/9), Newton, IPOPT, solutions
    sweep           prbcas.planar.sweep, .executors    load order, chunks, serial / processes / Dask
                    prbcas.planar.solve            solve_beam, solve_beams (the entry points)
                    prbcas.planar.mesh_choice          coarsest_mesh: the cheapest mesh checked against a fine one
    PRB chain       prbcas.planar.chain                symbolic chain (Eq. 5-7), equilibrium, PRBModel
    fit             prbcas.planar.fit                  Algorithm 2 (Eq. 10-14), Algorithm 1 (Eq. 8), classic
    metrics         prbcas.planar.metrics              Eq. (16)
    dynamics        prbcas.planar.modes, .chain.inertia  continuum and chain vibration modes, link inertia
    input / output  prbcas.io                   TOML configs, export (.casadi, C, JSON, MJCF, URDF)
    command line    prbcas.cli

    spatial         prbcas.spatial              Kirchhoff rod, spatial PRB chain, 3D Algorithm 2

Shared by all: prbcas.core.profiles (profiles and expressions), prbcas.core.options (solver options),
prbcas.core.status (the Status enum), prbcas.core.continuation (the one load homotopy).
"""

import os as _os
import sys as _sys

try:  # the command's first 2 s go here: an interrupt is one line and exit 130, not a traceback (issue 31)
    from . import moved as _moved
    from . import spatial  # the spatial sibling: prbcas.spatial.Rod, solve_rod, fit_prb, ...
    from .core.executors import DaskExecutor, ProcessExecutor, SerialExecutor
    from .core.options import ChainOptions, ContinuumOptions, IpoptOptions, NewtonOptions, RodNewtonOptions, RodOptions
    from .core.status import Status
    from .estimation import estimate_wrench_from_shape, estimate_wrench_from_tip, observability
    from .estimation.contact_forces import ContactEstimate, estimate_contact_forces
    from .io.config_reader import ConfigError
    from .io.export import export_model, read_model, write_model
    from .io.mjcf import to_mjcf
    from .io.urdf import to_urdf
    from .obstacles import Circle, Cylinder, Point, Wall  # also makes prbcas.obstacles the module
    from .planar import BatchSolution, Beam, BeamSolution, Mesh
    from .planar.chain import Equilibrium, PRBModel, SingularConfigurationError, UnobservableWrenchWarning
    from .planar.config import load_config
    from .planar.contact_solve import solve_beam, solve_beams  # obstacles=: prbcas.planar.contact
    from .planar.fit import CoupledOptions, FitError, FitWarning, chen_3r, fit_prb, fit_prb_coupled, howell_1r, su_3r
    from .planar.loads import LoadSet, gravity_load
    from .planar.mesh_choice import coarsest_mesh
    from .planar.metrics import evaluate
    from .planar.modes import modes
except KeyboardInterrupt:
    if _os.path.basename(_sys.argv[0] if _sys.argv else "") in ("prbcas", "prbcas.exe"):
        print("prbcas: interrupted while starting; nothing was written", file=_sys.stderr)
        raise SystemExit(130) from None
    raise

_moved.install()  # old module paths (prbcas.chain, prbcas.elastica, ...) keep working, with a warning

__version__ = "0.1.0"

__all__ = [
    "Beam", "LoadSet", "Mesh", "BeamSolution", "BatchSolution", "solve_beam", "solve_beams",
    "PRBModel", "Equilibrium", "fit_prb", "fit_prb_coupled", "evaluate", "howell_1r", "su_3r", "chen_3r",
    "export_model", "read_model", "write_model", "ConfigError", "load_config",
    "SerialExecutor", "ProcessExecutor", "DaskExecutor", "to_mjcf", "to_urdf",
    "Status", "ContinuumOptions", "NewtonOptions", "IpoptOptions", "ChainOptions", "FitError", "FitWarning",
    "estimate_wrench_from_shape", "estimate_wrench_from_tip", "observability", "spatial",
    "SingularConfigurationError", "UnobservableWrenchWarning", "coarsest_mesh", "CoupledOptions", "RodOptions",
    "RodNewtonOptions", "modes", "gravity_load", "obstacles", "Point", "Wall", "Circle", "Cylinder",
    "estimate_contact_forces", "ContactEstimate",
]


def __getattr__(name: str):
    # prbcas.chain, prbcas.options, ...: old submodule names, through prbcas.moved (with a warning)
    return _moved.moved_attribute(name)
