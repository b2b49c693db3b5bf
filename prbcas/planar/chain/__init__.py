"""The pseudo-rigid-body chain (paper Section III): symbols, equilibrium, and the model object.

* :mod:`~prbcas.planar.chain.symbolic`: the CasADi Functions of an n-joint chain (Eq. 5-7), exact Jacobian;
* :mod:`~prbcas.planar.chain.equilibrium`: K(φ − φ0) = J(φ)ᵀw with continuation and stability;
* :mod:`~prbcas.planar.chain.model`: :class:`PRBModel`, the fitted model users hold;
* :mod:`~prbcas.planar.chain.observability`: where the tip cannot move (singular stiffness, unobservable wrench).
"""

from .equilibrium import Equilibrium
from .model import PRBModel
from .observability import SingularConfigurationError, UnobservableWrenchWarning
from .symbolic import chain_functions

__all__ = ["PRBModel", "Equilibrium", "chain_functions", "SingularConfigurationError", "UnobservableWrenchWarning"]
