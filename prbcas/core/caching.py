"""One cache of derived objects per member or discretisation: :class:`DerivedCache`.

A member (:class:`prbcas.Beam`, :class:`prbcas.spatial.Rod`) keeps its discretisations, and a
discretisation keeps its solvers (keyed by their options) and its unloaded solution, so each is built
once. The cache is never pickled: worker processes rebuild CasADi Functions from the plain data.
"""

from __future__ import annotations

#: Discretisations kept per member for layouts of loads along it (the newest; one per layout of arcs).
LAYOUTS_KEPT = 16


class DerivedCache:
    """Mixin: ``cached(key, build)`` returns the object stored under ``key``, built by ``build()`` once."""

    def cached(self, key, build, keep: int | None = None):
        """The object stored under ``key``, built by ``build()`` on first use and kept.

        With ``keep``, the key's group (its first element) holds at most ``keep`` objects, the oldest built
        being let go first: for families without bound, such as the discretisations of a member under
        ever new load arcs (a contact sliding along a sweep), whose every layout is a new key.
        """
        store = self.__dict__.setdefault("_derived", {})
        value = store.get(key)
        if value is None:
            if keep is not None:
                group = [k for k in store if isinstance(k, tuple) and k[:1] == key[:1]]
                for old in group[:max(0, len(group) - keep + 1)]:  # dicts keep insertion order: oldest first
                    del store[old]
            value = store[key] = build()
        return value

    def __getstate__(self):
        state = self.__dict__.copy()
        state.pop("_derived", None)  # CasADi Functions are rebuilt in the receiving process
        return state
