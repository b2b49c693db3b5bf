"""Fitting PRB models to a member: the decoupled method, the coupled baseline, the classic models.

* :mod:`~prbcas.planar.fit.joints`: joint positions, DoF and lengths, the inverse kinematics of Eq. (10);
* :mod:`~prbcas.planar.fit.decoupled`: Algorithm 2 (joints on the deformed shape, stiffness by Eq. 14);
* :mod:`~prbcas.planar.fit.coupled`: Algorithm 1 (the coupled NLP of Eq. 8, IPOPT), the paper's baseline, with its
  objectives (:mod:`~prbcas.planar.fit.coupled_terms`), the reduced NLP (:mod:`~prbcas.planar.fit.coupled_nlp`) and
  the paper's full form (:mod:`~prbcas.planar.fit.coupled_full`), set by a
  :class:`~prbcas.planar.fit.coupled_options.CoupledOptions`;
* :mod:`~prbcas.planar.fit.classic`: published PRB models (Howell 1R, Su 3R, Chen 3R) as further baselines.
"""

from .classic import chen_3r, howell_1r, su_3r
from .coupled import fit_prb_coupled
from .coupled_options import CoupledOptions
from .decoupled import fit_prb
from .errors import FitError, FitWarning

__all__ = ["fit_prb", "fit_prb_coupled", "CoupledOptions", "howell_1r", "su_3r", "chen_3r", "FitError", "FitWarning"]
