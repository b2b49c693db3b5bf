"""The planar elastica (paper Section II, Eq. 1-3 and 9): member, transcription, solvers, solutions.

Modules, in the order data flows through them:

* :mod:`~prbcas.planar.member`: the member (length, EI(s), κ0(s)) and the paper's presets;
* :mod:`~prbcas.planar.collocation`: the mesh and the direct-collocation transcription of the
  energy Π (the operators, Π_h, ∇Π_h, ∇²Π_h, a-posteriori checks);
* :mod:`~prbcas.planar.newton`: the batch Newton engine on ∇Π_h = 0 (CasADi MX), and
  :mod:`~prbcas.planar.compiled`, its compiled form and cache;
* :mod:`~prbcas.planar.solvers`: Newton, IPOPT, the fallback policy and the acceptance test;
* :mod:`~prbcas.planar.solution`: :class:`BeamSolution` and :class:`BatchSolution`.

The entry points :func:`prbcas.solve_beam` and :func:`prbcas.solve_beams` live in
:mod:`prbcas.planar.solve`, beside the load sweep (:mod:`prbcas.planar.sweep`) they use.
"""

from .collocation import Collocation, Mesh, discretise
from .member import Beam
from .solution import BatchSolution, BeamSolution

__all__ = ["Beam", "Mesh", "Collocation", "discretise", "BeamSolution", "BatchSolution"]
