"""One cache of derived objects per member or discretisation: :class:`DerivedCache`.

A member (:class:`prbcas.Beam`, :class:`prbcas.spatial.Rod`) keeps its discretisations, and a
discretisation keeps its solvers (keyed by their options) and its unloaded solution, so each is built
once. The cache is never pickled: worker processes rebuild CasADi Functions from the plain data.
"""

from __future__ import annotations


class DerivedCache:
    """Mixin: ``cached(key, build)`` returns the object stored under ``key``, built by ``build()`` once."""

    def cached(self, key, build):
        """The object stored under ``key``, built by ``build()`` on first use and kept."""
        store = self.__dict__.setdefault("_derived", {})
        value = store.get(key)
        if value is None:
            value = store[key] = build()
        return value

    def __getstate__(self):
        state = self.__dict__.copy()
        state.pop("_derived", None)  # CasADi Functions are rebuilt in the receiving process
        return state
