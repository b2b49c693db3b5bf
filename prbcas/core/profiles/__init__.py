"""Properties along a member as functions of arc length: numbers, callables, safe expressions.

* :mod:`~prbcas.core.profiles.expressions`: the safe expression language of configs and profiles;
* :mod:`~prbcas.core.profiles.validation`: checks of a function over a whole interval;
* :mod:`~prbcas.core.profiles.profile`: coercion, evaluation and validation of a profile, shared by every
  member model.
"""
