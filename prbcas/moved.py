"""Old import paths of modules that moved, kept working for one release with a DeprecationWarning.

The 0.3 layout (docs/architecture.md) puts what both member kinds use in :mod:`prbcas.core` and the
planar member kind in :mod:`prbcas.planar`, a sibling of :mod:`prbcas.spatial`. ``import
prbcas.elastica.beam`` (or ``prbcas.chain``, ``prbcas.options``, ...) still works: a meta-path finder
maps each old name in :data:`MOVED` to the module object at its new path (the same object, so
``isinstance`` checks and monkeypatching see one module) and warns once per name.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

#: Old module path -> new module path.
MOVED = {
    "prbcas.status": "prbcas.core.status",
    "prbcas.options": "prbcas.core.options",
    "prbcas.limits": "prbcas.core.limits",
    "prbcas.caching": "prbcas.core.caching",
    "prbcas.continuation": "prbcas.core.continuation",
    "prbcas.executors": "prbcas.core.executors",
    "prbcas.profiles": "prbcas.core.profiles",
    "prbcas.profiles.expressions": "prbcas.core.profiles.expressions",
    "prbcas.profiles.intervals": "prbcas.core.profiles.intervals",
    "prbcas.profiles.profile": "prbcas.core.profiles.profile",
    "prbcas.profiles.validation": "prbcas.core.profiles.validation",
    "prbcas.elastica.mesh": "prbcas.core.mesh",
    "prbcas.elastica": "prbcas.planar",
    "prbcas.elastica.beam": "prbcas.planar.member",
    "prbcas.elastica.buckling": "prbcas.planar.buckling",
    "prbcas.elastica.collocation": "prbcas.planar.collocation",
    "prbcas.elastica.newton": "prbcas.planar.newton",
    "prbcas.elastica.compiled": "prbcas.planar.compiled",
    "prbcas.elastica.solvers": "prbcas.planar.solvers",
    "prbcas.elastica.solution": "prbcas.planar.solution",
    "prbcas.loads": "prbcas.planar.loads",
    "prbcas.continuum": "prbcas.planar.solve",
    "prbcas.sweep": "prbcas.planar.sweep",
    "prbcas.mesh_choice": "prbcas.planar.mesh_choice",
    "prbcas.metrics": "prbcas.planar.metrics",
    "prbcas.chain": "prbcas.planar.chain",
    "prbcas.chain.closed_form": "prbcas.planar.chain.closed_form",
    "prbcas.chain.equilibrium": "prbcas.planar.chain.equilibrium",
    "prbcas.chain.least_squares": "prbcas.planar.chain.least_squares",
    "prbcas.chain.model": "prbcas.planar.chain.model",
    "prbcas.chain.model_data": "prbcas.planar.chain.model_data",
    "prbcas.chain.newton": "prbcas.planar.chain.newton",
    "prbcas.chain.observability": "prbcas.planar.chain.observability",
    "prbcas.chain.symbolic": "prbcas.planar.chain.symbolic",
    "prbcas.chain.tip_ik": "prbcas.planar.chain.tip_ik",
    "prbcas.fit": "prbcas.planar.fit",
    "prbcas.fit.classic": "prbcas.planar.fit.classic",
    "prbcas.fit.coupled": "prbcas.planar.fit.coupled",
    "prbcas.fit.coupled_full": "prbcas.planar.fit.coupled_full",
    "prbcas.fit.coupled_nlp": "prbcas.planar.fit.coupled_nlp",
    "prbcas.fit.coupled_terms": "prbcas.planar.fit.coupled_terms",
    "prbcas.fit.decoupled": "prbcas.planar.fit.decoupled",
    "prbcas.fit.errors": "prbcas.planar.fit.errors",
    "prbcas.fit.joints": "prbcas.planar.fit.joints",
    "prbcas.spatial.rod": "prbcas.spatial.member",
    "prbcas.spatial.results": "prbcas.spatial.solution",
    "prbcas.spatial.command": "prbcas.cli.spatial",
    "prbcas.estimation.command": "prbcas.cli.estimate",
    "prbcas.io.rigid_chain": "prbcas.planar.robot_layout",
}


class _MovedModuleFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Resolves an old module path to the module at its new path, with a DeprecationWarning."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname not in MOVED:
            return None
        new = importlib.util.find_spec(MOVED[fullname])
        # a package only if the new module is one (else the real module would get a __path__)
        package = new is not None and new.submodule_search_locations is not None
        return importlib.util.spec_from_loader(fullname, self, is_package=package)

    def create_module(self, spec):
        new = MOVED[spec.name]
        warnings.warn(f"{spec.name} moved to {new}; the old path works until the next release "
                      "(CHANGELOG.md)", DeprecationWarning, stacklevel=2)
        return importlib.import_module(new)

    def exec_module(self, module):
        """Nothing to run: the module at the new path is already imported."""


def install() -> None:
    """Put the finder first on :data:`sys.meta_path` (once)."""
    if not any(isinstance(f, _MovedModuleFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _MovedModuleFinder())


def moved_attribute(name: str):
    """``prbcas.<name>`` for an old submodule name (``prbcas.chain``), imported through the finder."""
    full = f"prbcas.{name}"
    if full in MOVED:
        return importlib.import_module(full)
    raise AttributeError(f"module 'prbcas' has no attribute {name!r}")
