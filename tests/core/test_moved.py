"""Old module paths keep working for one release, with a DeprecationWarning, as the same module objects."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from prbcas.moved import MOVED


@pytest.mark.parametrize("old", sorted(MOVED))
def test_old_module_path_warns_and_is_the_new_module(old):
    code = (f"import warnings, importlib\nwarnings.simplefilter('error', DeprecationWarning)\n"
            f"import prbcas\ntry:\n    importlib.import_module({old!r})\nexcept DeprecationWarning as w:\n"
            f"    print('warned', w)\nelse:\n    print('silent')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.startswith("warned") and " moved to prbcas." in out, out  # the first old name on the path warns
    with pytest.warns(DeprecationWarning):
        sys.modules.pop(old, None)
        module = importlib.import_module(old)
    assert module is importlib.import_module(MOVED[old])


def test_public_names_import_without_warning():
    code = ("import warnings\nwarnings.simplefilter('error')\nimport prbcas, prbcas.spatial\n"
            "for name in prbcas.__all__: getattr(prbcas, name)\n"
            "for name in prbcas.spatial.__all__: getattr(prbcas.spatial, name)\n")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_old_attribute_access_through_the_package():
    import prbcas

    with pytest.warns(DeprecationWarning):
        sys.modules.pop("prbcas.chain", None)
        chain = prbcas.__getattr__("chain")
    assert chain.PRBModel is prbcas.PRBModel
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        prbcas.__getattr__("nonexistent")
