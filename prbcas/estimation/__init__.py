"""Force estimation from an observed shape, with its uncertainty (the paper's stated future work).

* :func:`estimate_wrench_from_shape`: tip wrench from centreline points (s known or not) and/or
  curvatures, by weighted least squares on the continuum model (:mod:`.shape`) or by the fast
  two-stage PRB estimator (:mod:`.prb`, markers placed on the chain's links by :mod:`.prb_chain`,
  exportable to C by :func:`export_estimator`);
* :func:`estimate_wrench_from_tip`: from a measured tip pose with its covariance (:mod:`.tip`);
* :func:`observability`: the Cramér-Rao covariance of a sensor layout, before buying the sensor
  (:mod:`.observability`).

Every estimator estimates all three components and follows the rule of :mod:`.prior`: maximum
likelihood when the data resolve every component within the load range (``load_range=``), otherwise
a MAP estimate with an explicit Gaussian prior over it and the posterior covariance (``.prior``).
"""

from .contact_export import export_contact_estimator
from .contact_forces import ContactEstimate, estimate_contact_forces
from .observability import Observability, SensorLayout, observability, plot_std_against_count
from .prb import PRBEstimator, export_estimator
from .prior import GaussianPrior
from .result import WrenchEstimate
from .shape import ContinuumEstimator, estimate_wrench_from_shape
from .tip import estimate_wrench_from_tip

__all__ = [
    "estimate_wrench_from_shape", "estimate_wrench_from_tip", "observability", "SensorLayout", "Observability",
    "WrenchEstimate", "ContinuumEstimator", "PRBEstimator", "export_estimator", "plot_std_against_count",
    "GaussianPrior", "estimate_contact_forces", "ContactEstimate", "export_contact_estimator",
]
