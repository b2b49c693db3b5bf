"""The spatial member's path through the ``prbcas`` command, under the names of its old module.

A config with ``[member] kind = "spatial"`` (:mod:`prbcas.spatial.config`) describes a Kirchhoff rod,
a spatial load set and the DoFs of the spatial decoupled fit (Algorithm 2 in 3D, with the 3D Eq. 10
and 14 of :mod:`prbcas.spatial.fit`); a model file with ``"kind": "spatial-prb"`` is a spatial PRB
chain. Each subcommand module dispatches on the member kind; this module gathers the spatial halves
(formerly ``prbcas.spatial.command``)::

    solve(args)    # prbcas.cli.solve.spatial:   the rod's tip pose as JSON
    fit(args)      # prbcas.cli.fit.spatial:     DIR/prb_n{N}.json per DoF and a table
    export(args)   # prbcas.cli.export.spatial:  .casadi + C, MJCF, URDF of a spatial model file

Each takes the parsed arguments of its subcommand and returns the exit codes of :mod:`prbcas.cli`:
0 on success, 1 when a solver failed or the fit has no answer; bad input raises a
:class:`prbcas.io.config.ConfigError` or ValueError that :func:`prbcas.cli.main` prints as one line
with exit code 2.
"""

from .common import EXIT_FAILED, EXIT_OK, is_spatial_config, is_spatial_model
from .export import spatial as export
from .fit import spatial as fit
from .solve import spatial as solve

__all__ = ["EXIT_OK", "EXIT_FAILED", "is_spatial_config", "is_spatial_model", "solve", "fit", "export"]
