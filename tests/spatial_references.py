"""Independent reference for the spatial rod: SciPy shooting on the Cosserat ODEs.

The one copy lives in ``studies/benchmarks/_shooting.py`` (the benchmarks use it too); it uses
nothing of prbcas's discretisation (rotation matrices, not quaternions; an adaptive Runge-Kutta
integrator, not collocation).
"""

from studies.benchmarks._shooting import shoot  # noqa: F401  (tests import it from here)
